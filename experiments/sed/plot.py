"""Figures, RESULTS.md and summary.json for the SED experiment (reads results/ written by run.py)."""

from __future__ import annotations

import glob
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from run import RIGID_FIX, TABLE4, code_label  # noqa: E402
from xia import section_and_metrics as xia_section  # noqa: E402

from jsph import summary  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
RES = os.path.join(HERE, "results")
FIX_NOTE = " ".join([
    f"'code' names the commit that made a run; 'before {RIGID_FIX}' marks a run made before the",
    "rigid-body fix of that commit (eqs 9-10 taken about the carried reference point instead of",
    "the centre of the current weights 1/psi, which added M_s (c - ref) x u_t to the body's",
    "angular momentum every step; README, 'Centre of the rigid reduction'). The D = 1.1 runs",
    "of the default scheme at 34 and 50 across were repeated with the fix from the same start:",
    "Re_t moved by -0.4 % and +0.1 % (13.960 to 13.910, 13.398 to 13.412), but the late path",
    "changed, from 0.49 and 0.32 A off the centreline (angles -0.145 and +0.071 rad) to 0.08",
    "and 0.07 A off it (angles -0.017 and -0.042 rad), where Xia et al. are centred; their",
    "velocity changed by 0.09 % and 0.15 % over the last 15 % of the run (0.48 % and 0.22 %",
    "before). The 70-across run was made with the fix only. D = 1.01 at 34 across, default",
    "scheme, rerun with the fix: Re_t 2.468 to 2.355, still not terminal (0.62 % change over",
    "the last 15 % of t = 300, 2.70 % before). The paper-scheme runs predate the fix.",
])


def resolution_study(rs):
    """RESULTS.md lines and metrics of the D = 1.1 runs made with the default scheme after the
    rigid-body fix, one per resolution: Re_t, the final lateral offset (x - W/2) / A and angle,
    and (with three resolutions) the observed order and the Richardson-extrapolated value of
    each (``jsph.summary.richardson`` on the spacing A / a_dp = 1 / (a/dp); None where the three
    values are not monotone)."""
    runs = sorted([i for i, _ in rs if i["D"] == 1.1 and i["scheme"] == "midpoint"
                   and i.get("jsph_commit")], key=lambda i: i["resolution"])
    if not runs:
        return [], []
    W, A = 4 * np.sqrt(2.0), np.sqrt(2.0)
    quantities = {"Re_t": lambda i: i["Re_t"],
                  "final offset (x - W/2) / A": lambda i: (i["x_final"] - W / 2) / A,
                  "final theta (rad)": lambda i: i["theta_final"]}
    lines = ["", "## Resolution study with the rigid-body fix (D = 1.1, default scheme)", "",
             "| particles across W | a/dp | particles | " + " | ".join(quantities) + " | t_end |"
             " wall s |", "|---" * (5 + len(quantities)) + "|"]
    for i in runs:
        lines.append(f"| {i['resolution']:g} | {i['a_over_dp']:.1f} | {i['n_particles']} | "
                     + " | ".join(f"{q(i):.4f}" for q in quantities.values())
                     + f" | {i['t_end']:.0f} | {i['wall_seconds']:.0f} |")
    metrics = []
    notes = ["", " ".join([
        "The final offset and angle are the values at t_end, after the late oscillation of the",
        "path has decayed (the velocity changes by less than 0.2 % over the last 15 %); an order",
        "far from the scheme's (one to two) says the three values are not in the asymptotic",
        "range, so its extrapolation is not a converged value."])]
    if len(runs) < 3:
        lines += ["", f"{len(runs)} resolution(s) so far: no observed order yet."]
        return lines, metrics
    last = runs[-3:]
    h = [1.0 / i["a_over_dp"] for i in last]
    common = dict(resolution={"a_over_dp_finest": last[-1]["a_over_dp"],
                              "particles_across_W_finest": last[-1]["resolution"]},
                  n_particles=last[-1]["n_particles"], D=1.1, scheme="midpoint",
                  a_over_dp_all=[i["a_over_dp"] for i in last],
                  n_particles_all=[i["n_particles"] for i in last])
    lines.append("")
    for name, q in quantities.items():
        vals = [q(i) for i in last]
        fit = summary.richardson(h, vals)
        if fit is None:
            why = ("no order in [0.1, 8] fits their differences" if summary.monotone(vals)
                   else "not monotone over the three resolutions")
            lines.append(f"- {name}: {', '.join(f'{v:.4f}' for v in vals)}, {why}: no order, "
                         "no extrapolation.")
            continue
        lines.append(f"- {name}: observed order {fit['order']:.2f}, Richardson-extrapolated "
                     f"{fit['extrapolated']:.4f}.")
        metrics.append(summary.own_value(f"observed order of {name}, D = 1.1, default scheme",
                                         fit["order"], "self-convergence", **common))
        metrics.append(summary.own_value(
            f"Richardson-extrapolated {name}, D = 1.1, default scheme", fit["extrapolated"],
            "self-convergence", **common))
        if name == "Re_t":
            for who in ("paper", "Xia et al. 2009"):
                metrics.append(summary.relative_error(
                    f"extrapolated Re_t (D = 1.1, default scheme) against {who}",
                    fit["extrapolated"], TABLE4[1.1][who], f"{who} (paper Table 4)", **common))
    return lines + notes, metrics


def main():
    rs = []
    for p in sorted(glob.glob(os.path.join(RES, "D*_res*.json"))):
        info = json.load(open(p))
        info.setdefault("scheme", "paper")  # runs without the field predate the midpoint default
        rs.append((info, np.loadtxt(p[:-5] + ".csv", delimiter=",", skiprows=1, ndmin=2)))
    lines = ["# SED: an elliptic disc settling in a channel (paper section 3.5, Table 4)", "",
             "Units l_c = sqrt(a b), u_c = sqrt(g l_c); Rep = 58.8, a/b = 2, W/a = 4, channel "
             "5.66 x 45.25, released at x = W/2, y = 0.85 H (guess) inclined at pi/4; V = 100, WHM, "
             "scheme per row: paper = `jsph.config.paper_numerics()` (the defaults before 2026-12-17), "
             "midpoint = `Numerics()` (midpoint step, extrapolated walls; `run.py --scheme`); "
             "float64 on the 2-core CPU. Re_t = Rep |u_t| a with a = sqrt(2) "
             "(full major axis), u_t the mean over the last 15 % of the run. Reproduce: "
             "`python experiments/sed/run.py --res 34` then `python experiments/sed/plot.py`.", "",
             "| scheme | code | D | particles across W | a/dp | particles | Re_t ours | paper "
             "| Xia et al. 2009 | Suzuki & Inamuro | diff vs paper | diff vs Xia | final x / W | final theta (rad) "
             "| u_late_change | t_end | wall s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    metrics = []
    for info, _ in rs:
        ref = TABLE4[info["D"]]
        diff = (info["Re_t"] - ref["paper"]) / ref["paper"]
        W = 4 * np.sqrt(2.0)
        dx = (info["Re_t"] - ref["Xia et al. 2009"]) / ref["Xia et al. 2009"]
        lines.append(f"| {info['scheme']} | {code_label(info)} | {info['D']:g} | "
                     f"{info['resolution']:g} | "
                     f"{info['a_over_dp']:.1f} | "
                     f"{info['n_particles']} | {info['Re_t']:.3f} | {ref['paper']} | "
                     f"{ref['Xia et al. 2009']} | {ref['Suzuki & Inamuro']} | {100 * diff:+.1f} % | "
                     f"{100 * dx:+.1f} % | {info['x_final'] / W:.3f} | {info['theta_final']:.3f} | "
                     f"{100 * info['u_late_change']:.2f} % | "
                     f"{info['t_end']:.0f} | {info['wall_seconds']:.0f} |")
        common = dict(resolution={"a_over_dp": info["a_over_dp"],
                                  "particles_across_W": info["resolution"]},
                      n_particles=info["n_particles"], D=info["D"], t_end=info["t_end"],
                      scheme=info["scheme"], code=code_label(info),
                      u_late_change=info["u_late_change"])
        tag = (f"D={info['D']:g}, {info['scheme']}, {info['resolution']:g} across, "
               f"{code_label(info)}")
        metrics.append(summary.relative_error(f"Re_t ({tag}) against the paper",
                                              info["Re_t"], ref["paper"], "paper Table 4",
                                              **common))
        metrics.append(summary.relative_error(
            f"Re_t ({tag}) against Xia et al. 2009", info["Re_t"],
            ref["Xia et al. 2009"], "Xia et al. 2009 as quoted in the paper's Table 4", **common))
        metrics.append(summary.criterion(
            f"terminal state reached ({tag})",
            "|u_y(end) - u_y(0.85 t_end)| / |mean u_y| over the last 15 % of the run below 0.2 % "
            "(a terminal velocity)",
            info["u_late_change"], bool(info["u_late_change"] < 2e-3), **common))
    lines += ["", "The velocity is still changing at the end of a run by the fraction given as "
              "`u_late_change` in results/*.json.", "", FIX_NOTE, "",
              "Figures: `sed_paths.png` (x(y), theta(y), u_y(t))."]
    study_lines, study_metrics = resolution_study(rs)
    lines += study_lines
    metrics += study_metrics
    xia_lines, xia_metrics = xia_section()
    lines += xia_lines
    metrics += xia_metrics
    if rs:
        fig, ax = plt.subplots(1, 3, figsize=(13, 4.5))
        for info, d in rs:
            lab = (f"D = {info['D']:g}, {info['scheme']}, {info['resolution']:g} across, "
                   f"{code_label(info)}")
            ax[0].plot(d[:, 1], d[:, 2], label=lab)
            ax[1].plot(d[:, 4], d[:, 2], label=lab)
            ax[2].plot(d[:, 0], d[:, 3], label=lab)
            ut = -TABLE4[info["D"]]["paper"] / (58.8 * np.sqrt(2.0))
            ax[2].axhline(ut, ls="--", lw=1, color=ax[2].lines[-1].get_color(),
                          label=f"paper Re_t -> u_t, {lab}")
        ax[0].set(xlabel="x", ylabel="y", xlim=(0, 4 * np.sqrt(2.0)))
        ax[1].set(xlabel="theta (rad)", ylabel="y")
        ax[2].set(xlabel="t", ylabel="u_y")
        for a in ax:
            a.grid(alpha=0.3)
            a.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(HERE, "sed_paths.png"), dpi=110)
        plt.close(fig)
        summary.write_summary(os.path.join(HERE, "summary.json"), "sed", metrics,
                              precision="float64", device="cpu (2 cores)",
                              wall_seconds=float(sum(i["wall_seconds"] for i, _ in rs)))
    with open(os.path.join(HERE, "RESULTS.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
