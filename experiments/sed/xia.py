"""SED against Xia et al. (2009): the path x(y), the angle theta(y) and the fall speed of our
D = 1.1 runs beside the digitised curves of ``jsph.reference_data`` (XIA2009_*), as functions of
the distance fallen from the release point. Called by plot.py (a RESULTS.md section, summary
metrics, ``sed_xia.png``); ``python experiments/sed/xia.py`` prints the section alone.

Their case is ours at D = 1.1 (aspect ratio 2, W = 4 A with A the full major axis, Re_t about
12.9, released on the centreline at 45 degrees); they release it 24 A above the bottom and we at
0.85 of our 32 A-high box (27.2 A), so the paths are compared against the distance fallen,
s = (y_0 - y) / A, while the bottom is more than 5 A away. Lateral offset = (x - W/2) / A. Our
units l_c = sqrt(a b) = A / sqrt(2), u_c = sqrt(g l_c); their speed in cm/s with A = 0.1 cm,
g = 981 cm/s^2 becomes v / sqrt(g A / sqrt(2)), their time t / sqrt(A / (sqrt(2) g)).
"""

from __future__ import annotations

import glob
import json
import os

import numpy as np
from run import code_label

from jsph import reference_data as ref
from jsph import summary

HERE = os.path.dirname(os.path.abspath(__file__))
RES = os.path.join(HERE, "results")
A = np.sqrt(2.0)  # full major axis in l_c
W = 4.0 * A
A_CM, G_CMS2 = 0.1, 981.0
L_C_CM = A_CM / np.sqrt(2.0)
# a run "ends centred" when its lateral offset at our largest distance fallen is within this
# many A of the centreline (theirs stays within 0.07 A of it from s = 10 A on)
CENTRED = 0.1


def xia_curves():
    """Their offset(s), theta/pi(s) and v(t) in our units: {"x": (s, dx / A), "theta": (s,
    theta / pi), "v": (t, v)}; s = 24 - y / A (released 24 A above their bottom)."""
    path, th, sp = ref.XIA2009_PATH, ref.XIA2009_THETA, ref.XIA2009_SPEED
    order = np.argsort(24.0 - path[:, 0])
    o2 = np.argsort(24.0 - th[:, 0])
    u_c, t_c = np.sqrt(G_CMS2 * L_C_CM), np.sqrt(L_C_CM / G_CMS2)
    return {"x": ((24.0 - path[:, 0])[order], (path[:, 1] - 2.0)[order]),
            "theta": ((24.0 - th[:, 0])[o2], th[o2, 1]),
            "v": (sp[:, 0] / t_c, sp[:, 1] / u_c)}


def our_runs():
    """(info, data) of every D = 1.1 run in results/ (columns t, x, y, u_y, theta)."""
    rs = []
    for p in sorted(glob.glob(os.path.join(RES, "D1.1_res*.json"))):
        info = json.load(open(p))
        info.setdefault("scheme", "paper")
        rs.append((info, np.loadtxt(p[:-5] + ".csv", delimiter=",", skiprows=1, ndmin=2)))
    return rs


def our_curves(d):
    """Our run as :func:`xia_curves` (s from our release height)."""
    s = (d[0, 2] - d[:, 2]) / A
    return {"x": (s, (d[:, 1] - W / 2) / A), "theta": (s, d[:, 4] / np.pi), "v": (d[:, 0], d[:, 3])}


def first_extremum(s, f, s_max, sign):
    """(s, f) where sign * f is largest for s < s_max: the first lateral excursion (sign -1, to
    the left) or the first angle undershoot (sign -1)."""
    keep = s < s_max
    k = int(np.argmax(sign * f[keep]))
    return float(s[keep][k]), float(f[keep][k])


def compare(ours, theirs):
    """Metrics of the first excursion, the first undershoot of the angle (both within the first
    4 A of fall), and the lateral offset at our largest distance fallen."""
    m = {}
    for key in ("x", "theta"):
        m[f"{key}_first_min"] = first_extremum(*theirs[key], 4.0, -1.0)
        m[f"{key}_first_min_ours"] = first_extremum(*ours[key], 4.0, -1.0)
    s_end = float(ours["x"][0][-1])
    m["s_end"] = s_end
    m["offset_at_s_end"] = float(np.interp(s_end, *theirs["x"]))
    m["offset_at_s_end_ours"] = float(ours["x"][1][-1])
    return m


def section_and_metrics():
    """(RESULTS.md lines, summary metrics) of the comparison; draws ``sed_xia.png``."""
    rs = our_runs()
    if not rs:
        return [], []
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xia = xia_curves()
    lines = ["", "## Path and angle against Xia et al. (2009), D = 1.1", "",
             " ".join([
                 "Their curves:", ref.XIA2009_SOURCE + ",",
                 "against the distance fallen s = (y_0 - y) / A (A the full major axis; they",
                 "release 24 A above their bottom, we 27.2 A above ours); lateral offset",
                 "(x - W/2) / A, negative to the left (the side both first glide to). Their first",
                 "excursion and undershoot are taken in s < 4 A; 'end' is our largest s.",
             ]), "",
             "| run | particles | a/dp | first lateral excursion s, offset (Xia) | first angle "
             "undershoot s, theta/pi (Xia) | offset at the end s, ours (Xia) |",
             "|---|---|---|---|---|---|"]
    metrics, ends, firsts = [], [], []
    for info, d in rs:
        m = compare(our_curves(d), xia)
        ends.append(m["offset_at_s_end_ours"])
        firsts.append(m)
        (sx, fx), (sxo, fxo) = m["x_first_min"], m["x_first_min_ours"]
        (st, ft), (sto, fto) = m["theta_first_min"], m["theta_first_min_ours"]
        lines.append(f"| {info['scheme']}, {info['resolution']:g} across, {code_label(info)} | "
                     f"{info['n_particles']} |"
                     f" {info['a_over_dp']:.1f} | {sxo:.2f}, {fxo:+.3f} ({sx:.2f}, {fx:+.3f}) | "
                     f"{sto:.2f}, {fto:+.3f} ({st:.2f}, {ft:+.3f}) | {m['s_end']:.1f}, "
                     f"{m['offset_at_s_end_ours']:+.3f} ({m['offset_at_s_end']:+.3f}) |")
        common = dict(resolution={"a_over_dp": info["a_over_dp"],
                                  "particles_across_W": info["resolution"]},
                      n_particles=info["n_particles"], D=info["D"], scheme=info["scheme"],
                      code=code_label(info))
        tag = f"D=1.1, {info['scheme']}, {info['resolution']:g} across, {code_label(info)}"
        metrics.append(summary.relative_error(
            f"first lateral excursion / A ({tag}) against Xia et al. 2009", fxo, fx,
            ref.XIA2009_SOURCE, **common))
        metrics.append(summary.relative_error(
            f"first angle undershoot theta/pi ({tag}) against Xia et al. 2009", fto, ft,
            ref.XIA2009_SOURCE, **common))
        metrics.append(summary.absolute_deviation(
            f"lateral offset at s = {m['s_end']:.1f} A ({tag}) from Xia et al. 2009",
            abs(m["offset_at_s_end_ours"] - m["offset_at_s_end"]), "A (full major axis)",
            ref.XIA2009_SOURCE, **common))
    late = np.abs(xia["x"][1][xia["x"][0] >= 10.0])
    centred = [(e, i) for e, (i, _) in zip(ends, rs) if abs(e) <= CENTRED]
    off = [(e, i) for e, (i, _) in zip(ends, rs) if abs(e) > CENTRED]

    def listing(items):
        return ", ".join(f"{e:+.2f} A at a/dp {i['a_over_dp']:.1f} ({i['scheme']}, "
                         f"{code_label(i)})" for e, i in items)

    finest = max(i["a_over_dp"] for i, _ in rs)
    lines += ["", " ".join([
        "The first glide to the left and the angle's first undershoot come within",
        f"{max(abs(f['x_first_min_ours'][0] - f['x_first_min'][0]) for f in firsts):.1f} and",
        f"{max(abs(f['theta_first_min_ours'][0] - f['theta_first_min'][0]) for f in firsts):.1f}",
        "A of the distance fallen at which Xia et al. have them, with amplitudes",
        f"{min(-f['x_first_min_ours'][1] for f in firsts):.2f}-"
        f"{max(-f['x_first_min_ours'][1] for f in firsts):.2f} A (theirs",
        f"{-firsts[0]['x_first_min'][1]:.2f}) and",
        f"{min(f['theta_first_min_ours'][1] for f in firsts):+.3f} to",
        f"{max(f['theta_first_min_ours'][1] for f in firsts):+.3f} pi (theirs",
        f"{firsts[0]['theta_first_min'][1]:+.3f}). Theirs then returns to the centreline",
        f"(within {late.max():.2f} A of it from s = 10 A on, angle towards 0).",
        (f"Ours end within {CENTRED} A of it, centred like theirs, at {listing(centred)}."
         if centred else ""),
        (f"{'The others' if centred else 'Ours'} stay off it, at {listing(off)} at the end, on "
         "either side." if off else ""),
        f"The finest run (a/dp {finest:.1f}) is at {finest / 25:.0%} of the paper's a/dp 25.",
    ]).replace("  ", " ")]
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.2))
    ax[0].plot(*xia["x"], "ko", ms=3.5, mfc="none", label="Xia et al. 2009")
    ax[1].plot(*xia["theta"], "ko", ms=3.5, mfc="none", label="Xia et al. 2009")
    ax[2].plot(*xia["v"], "ko", ms=3.5, mfc="none", label="Xia et al. 2009")
    for info, d in rs:
        ours = our_curves(d)
        lab = f"jsph {info['scheme']}, {info['resolution']:g} across, {code_label(info)}"
        for k, key in enumerate(("x", "theta", "v")):
            ax[k].plot(*ours[key], lw=1.2, label=lab)
    ax[0].set(xlabel="distance fallen s / A", ylabel="(x - W/2) / A")
    ax[1].set(xlabel="distance fallen s / A", ylabel="theta / pi")
    ax[2].set(xlabel="t / sqrt(l_c / g)", ylabel="u_y / sqrt(g l_c)", xlim=(0, 60))
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.suptitle("SED, D = 1.1: jsph against Xia et al. 2009")
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "sed_xia.png"), dpi=110)
    plt.close(fig)
    lines += ["", "Figure: `sed_xia.png`."]
    return lines, metrics


if __name__ == "__main__":
    print("\n".join(section_and_metrics()[0]))
