"""Figures, RESULTS.md and summary.json for the SDM experiment (reads results/ of run.py)."""

from __future__ import annotations

import glob
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from jsph import reference_data, summary  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
RES = os.path.join(HERE, "results")
H = 8.0
LONG_RUN = 50.0  # runs to at least this t G aim at the centreline; shorter ones are diagnostics

# what the runs side by side showed (measured 2026-12-20; the numbers are in results/ except the
# explicit rerun's, which was made in a separate checkout so as not to overwrite res4_L16)
NOTES = (
    "The implicit viscous step slows the migration; the box length hardly changes it. At t G = "
    "20 the disc is at y/H = 0.3511 with the paper's explicit step in the 2H box (Feng et al.: "
    "0.3500), at 0.3294 with the implicit step (dt = 0.0208 / G) in the same box and at 0.3317 "
    "with it in the 5H box (the box adds 0.0023 H). The explicit 2H run, rerun on 2026-12-20 "
    "with the code of that day (d338683) to t G = 10.7 (2600 steps, dt = 0.0041 / G), is within "
    "0.001 H of the committed run of 2026-12-17 (0.2979 against 0.2980 at t G = 10), so the lag "
    "is the implicit step's, not a change in the code. It is a time-step error that shrinks "
    "with the step (two step sizes only, so no order is claimed): with half the step (gamma "
    "= 0.125, dt = 0.0104 / G) the disc is at 0.3386, which "
    "recovers 0.0092 of the 0.0217 H lag; backward Euler (theta = 1) at the full step lags more"
    " (0.3212). So the implicit step at its advective time step is not accurate enough for this"
    " slow, inertia-driven migration (its lateral speed is about 0.01-0.04 G r), although it "
    "gave the SDR rotation rate within 0.5 % at Rep 1. The 5H implicit run was stopped at t G"
    " = 67.5, 0.048 H from the centreline. The 5H box with the paper's explicit step (6398 "
    "particles, 24391 steps to t G = 100 in two segments: 9768 steps to t G = 40 in 2040 s on "
    "the otherwise idle 2 cores, then the rest with the cores shared and paused for 27 min, so "
    "its 8812 s are not a speed figure) stays within 0.0046 H of Feng et al. over t G = 0-100, "
    "comes within 2 % of H of the centreline at t G = 72.1 (2H box: 71.8) and ends 0.0075 H "
    "from it; it is within 0.0058 H of the 2H explicit run over their common t G = 0-85 "
    "(largest at t G = 41; 0.0001 H apart at 85), so at r/dp 4 the box length changes the path "
    "by about the digitisation's own accuracy.")


def describe(info):
    """The scheme, viscous step, resolution and box of a run, in words."""
    visc = ""
    if info.get("viscous_time") == "implicit":
        visc = ", implicit viscous step"
        if info.get("viscous_theta", 0.5) != 0.5:
            visc += f" (theta = {info['viscous_theta']:g})"
    if info.get("gamma", 0.25) != 0.25:
        visc += f", gamma = {info['gamma']:g}"
    return (f"the {info.get('scheme', 'paper')} scheme{visc} at r/dp {info['resolution']:g} in a "
            f"box {info['length'] / H:g}H long")


def load_runs():
    rs = [(json.load(open(p)), np.loadtxt(p[:-5] + ".csv", delimiter=",", skiprows=1, ndmin=2))
          for p in sorted(glob.glob(os.path.join(RES, "res*_L*.json")))]
    return sorted(rs, key=lambda r: (r[0].get("viscous_time", "explicit") != "explicit",
                                     r[0]["length"], r[0].get("viscous_theta", 0.5),
                                     -r[0].get("gamma", 0.25)))


def headline(rs):
    """The run the summary's criteria report: the paper's explicit step if run long enough, else
    the longest run."""
    return max(rs, key=lambda r: (r[0].get("viscous_time", "explicit") == "explicit",
                                  r[0]["t_end"] >= LONG_RUN, r[0]["length"], r[0]["t_end"]))


def against_feng(d):
    """(t G, y/H ours, ours - Feng) at Feng et al.'s digitised times within the run."""
    ok = reference_data.FENG1994_GT <= d[-1, 0] + 1e-9
    gt = reference_data.FENG1994_GT[ok]
    ours = np.interp(gt, d[:, 0], d[:, 2]) / H
    return gt, ours, ours - reference_data.FENG1994_Y_OVER_H[ok]


def status_line(info, d):
    dist = np.abs(d[:, 2] - H / 2) / H
    inside = np.nonzero(dist < 0.02)[0]
    late = d[:, 0] >= d[-1, 0] - 10.0
    if info["distance_over_H_end"] < 0.02:
        return (f"Target met with {describe(info)}: the disc first comes within 2 % of H of the "
                f"centreline at t G = {d[inside[0], 0]:.1f} and ends at "
                f"{info['distance_over_H_end']:.4f} H (t G = {info['t_end']:.1f}); over the last"
                f" 10 shear times its mean offset is {np.mean(d[late, 2] - H / 2):+.3f} r (std "
                f"{np.std(d[late, 2]):.3f} r) and mean v {np.mean(d[late, 3]):+.2e} G r.")
    return (f"Target missed with {describe(info)}: at t G = {info['t_end']:.1f} the disc is still "
            f"{info['distance_over_H_end']:.4f} H from the centreline, moving towards it (mean v "
            f"over the last 20 % {info['mean_v_late']:+.2e} G r).")


def feng_table(rs):
    gts = reference_data.FENG1994_GT
    out = ["| run | " + " | ".join(f"{t:g}" for t in gts) + " | largest abs(ours - Feng) |",
           "|---|" + "---|" * (len(gts) + 1),
           "| Feng et al. 1994 | " + " | ".join(
               f"{v:.4f}" for v in reference_data.FENG1994_Y_OVER_H) + " | - |"]
    for info, d in rs:
        gt, ours, dev = against_feng(d)
        cells = [f"{v:.4f}" for v in ours] + ["-"] * (len(gts) - len(gt))
        out.append(f"| {describe(info)} | " + " | ".join(cells) + f" | {np.max(np.abs(dev)):.4f}"
                   f" (t G <= {gt[-1]:g}) |")
    return out


def write_figure(rs):
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for info, d in rs:
        lab = describe(info).replace("the ", "", 1)
        ax[0].plot(d[:, 0], d[:, 2] - H / 2, label=lab)
        ax[1].plot(d[:, 2] - H / 2, d[:, 3], label=lab)
    ax[0].plot(reference_data.FENG1994_GT, (reference_data.FENG1994_Y_OVER_H - 0.5) * H,
               "ko", ms=4, label="Feng, Hu & Joseph 1994 (digitised)")
    ax[0].axhline(0, color="k", lw=1, ls="--", label="centreline")
    ax[0].set(xlabel="t G", ylabel="(y - H/2) / r")
    ax[1].set(xlabel="(y - H/2) / r", ylabel="v / (G r)")
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "sdm_migration.png"), dpi=110)
    plt.close(fig)


def write_summary(rs):
    info = headline(rs)[0]
    common = dict(resolution={"r_over_dp": info["resolution"]}, n_particles=info["n_particles"],
                  box_length_over_r=info["length"], t_end=info["t_end"],
                  scheme=describe(info))
    metrics = [
        summary.criterion(
            "distance from the centreline / H at t_end",
            "below 0.02 (issue target; the disc ends on the centreline: Feng, Hu & Joseph "
            "1994, paper Fig. 10)", info["distance_over_H_end"],
            bool(info["distance_over_H_end"] < 0.02), **common),
        summary.criterion(
            "mean v / (G r) over the last 20 % of the run",
            "below 1e-3 in magnitude (at rest on the centreline; a disc still moving has not "
            "reached its final position)", info["mean_v_late"],
            bool(abs(info["mean_v_late"]) < 1e-3), **common),
    ]
    for finfo, d in rs:
        gt, _, dev = against_feng(d)
        metrics.append(summary.absolute_deviation(
            f"y/H against Feng et al. 1994 over t G = 0-{gt[-1]:g}, {describe(finfo)}",
            float(np.max(np.abs(dev))), "H", reference_data.FENG1994_SOURCE,
            resolution={"r_over_dp": finfo["resolution"]}, n_particles=finfo["n_particles"],
            box_length_over_r=finfo["length"], scheme=describe(finfo)))
    summary.write_summary(os.path.join(HERE, "summary.json"), "sdm", metrics,
                          precision="float64", device="cpu (2 cores)",
                          wall_seconds=info.get("wall_seconds_total", info["wall_seconds"]))


def main():
    rs = load_runs()
    lines = [
        "# SDM: migration of a disc across Couette flow (paper section 3.4)", "",
        "Rep = 0.625, Reb = 40 (H/r = 8), released 2r below the centreline, walls at -/+ G H/2,"
        " periodic in x; V = 100, WHM; float64 on the 2-core CPU. Scheme per row: paper = "
        "`jsph.config.paper_numerics()` (the defaults when the first run was made); implicit = "
        "`viscous_time='implicit'` (beyond the paper; the step then follows the advective limit"
        " of eq 18 only, theta = 0.5 Crank-Nicolson unless stated). Reference: the disc settles"
        " on the centreline (Feng, Hu & Joseph 1994; the paper, Fig. 10). Reproduce: `python "
        "experiments/sdm/run.py [--length 40] [--viscous-time implicit] [--theta 1] [--gamma "
        "0.125] --scheme paper --t-end T` then `python experiments/sdm/plot.py`.", "",
        "| run | particles | t_end (1/G) | steps | y_end - H/2 | distance / H at the end | "
        "mean v (last 20 %) | wall s |", "|---|---|---|---|---|---|---|---|"]
    for info, _ in rs:
        lines.append(f"| {describe(info)} | {info['n_particles']} | {info['t_end']:.1f} | "
                     f"{info['steps']} | {info['y_end_from_centre']:+.3f} | "
                     f"{info['distance_over_H_end']:.4f} | {info['mean_v_late']:+.2e} | "
                     f"{info.get('wall_seconds_total', info['wall_seconds']):.0f} |")
    lines += ["", f"Runs shorter than t G = {LONG_RUN:g} are diagnostics (time step, box) and "
              "are not judged against the centreline target. Wall times were taken with the 2 "
              "cores shared by other jobs, so they are not speed figures; -1: analysed from the "
              "run's output after it was stopped (runs of 2026-12-20: 537 / 683 / 758 / 4012 s "
              "in the stepping loop for the 2H implicit, theta = 1, gamma = 0.125 and 5H runs, "
              "sums of output.h5's step_seconds with 2-4 jobs on the cores)."]
    for info, d in rs:
        if info["t_end"] >= LONG_RUN:
            lines += ["", status_line(info, d)]
    lines += ["", "## Against Feng, Hu & Joseph 1994", "",
              f"Source: {reference_data.FENG1994_SOURCE}; their set-up is this one (H = 8 r, Re "
              "40, Rep 0.625, start at y/H = 0.25, box 5H). y/H at t G below; y = distance of "
              "the centre from the lower wall. The digitised curve itself is good to about 1-2 %"
              " of its axis range (0.003-0.005 H).", ""] + feng_table(rs)
    lines += ["", NOTES]
    lines += ["", "The disc moves towards the centreline throughout (v > 0, as in Feng et al.); "
              "the lateral speed falls from about 0.04 G r at 2 r off-centre to 0.01 G r near "
              "the centreline. The 2H explicit run was made in resumed segments (t G 0-10, "
              "10-70, 70-85; wall s is their sum). Limitations: r/dp = 4 is coarse (the paper has"
              " 9 concentric circles inside the disc). The explicit step's viscous limit of eq 18"
              " sets dt = 4e-3 / G (17 000 steps to t G = 70 in the 2H box, 2558 particles), "
              "which is why the 5H box (6398 particles) was first tried with the implicit step "
              "(dt about 0.02 / G) before it was run with the explicit one (to t G = 100).", "",
              "Figure: `sdm_migration.png` (y(t) and v against y)."]
    if rs:
        write_figure(rs)
        write_summary(rs)
    with open(os.path.join(HERE, "RESULTS.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
