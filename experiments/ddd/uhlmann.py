"""DKT against Uhlmann (2005) and Koblitz et al. (2017): our runs of ``run.py uhlmann`` (DDD2's
box, density ratio and Rep, with Uhlmann's start: discs at y = 18 and 20) beside their digitised
trajectories (``jsph.reference_data``). Called by plot.py: a RESULTS.md section, summary metrics
and ``uhlmann_comparison.png``; ``python experiments/ddd/uhlmann.py`` prints the section alone.

Units: ours d and sqrt(g d) (t_c = sqrt(d / g) = 0.015964 s, u_c = 15.66 cm/s with d = 0.25 cm,
g = 981 cm/s^2). Their fall positions (cm below the top wall) become y = 24 - cm / 0.25, their
fall speeds (cm/s down) v = -cm/s / u_c, Koblitz's t / t_ref becomes t_ref / t_c times it and his
v / u_ref times u_ref / u_c = sqrt(pi / 4). Leading disc = our lower disc (body 0), trailing =
upper (body 1). Which side the pair tumbles to depends on how the symmetry is broken, so the
lateral comparison is of |x - 4| (both references and our runs go to the same side, x > 4, where
they do).
"""

from __future__ import annotations

import glob
import json
import math
import os

import numpy as np

from jsph import provenance, summary
from jsph import reference_data as ref

HERE = os.path.dirname(os.path.abspath(__file__))
RES = os.path.join(HERE, "results")
D_CM, G_CMS2 = 0.25, 981.0
T_C = np.sqrt(D_CM / G_CMS2)  # s
U_C = np.sqrt(G_CMS2 * D_CM)  # cm/s
HEIGHT = 24.0
DISCS = {"leading": 0, "trailing": 1}  # our body index of each
COLUMNS = {0: (1, 2, 4), 1: (5, 6, 8)}  # (x, y, v) columns of run.py's CSV per body
T_END_REF = float(ref.UHLMANN2005_FALL_CM["trailing"][-1, 0] / T_C)  # 18.74: his figures end
# the rigid-body fix of 665a1e1: eqs (9)-(10) about the centre of the current weights, not the
# carried reference point; runs whose JSON names no jsph_commit were made before it
RIGID_FIX = provenance.RIGID_FIX


FIX_NOTE = " ".join([
    "Runs marked 'before 665a1e1' were made before the rigid-body fix of that commit (eqs 9-10",
    "taken about the carried reference point instead of the centre of the current weights",
    "1/psi, which added M_s (c - ref) x u_t to a body's angular momentum every step). The d/dp",
    "18 run made then (results at 90fc494) was the odd one: its trailing disc spun up (theta",
    "-2.4 rad by t = 5.6), left the leading disc's wake sideways at t = 5.6, slowed to 0.27 and",
    "never kissed (smallest gap 0.97 d at t = 4.98; drafting peak 0.715). The mirrored start",
    "(offset -0.008 d, to t = 4.6) gave its mirror image (lateral positions and velocities within",
    "2 %), and with the fix the same",
    "mirrored start gives omega = -0.0041 at t = 3.2 against +0.438 before: the spin came from",
    "the reduction, not from the lattice or the offset. The runs without that mark were made",
    "with the fix (their JSON's jsph_commit). The no-offset run at d/dp 6 and the paper-scheme",
    "runs predate it.",
])


def first_contact_time(info, d):
    """Our kiss: the first time the surface gap falls below 2 dp (run.py's kissing criterion);
    None when it never does."""
    below = np.nonzero(d[:, -1] < 2.0 / float(info["resolution"]))[0]
    return float(d[below[0], 0]) if len(below) else None


def before_fix(info) -> bool:
    """Whether the run predates the rigid-body fix (no ``jsph_commit`` recorded)."""
    return not info.get("jsph_commit")


def uhlmann_curves():
    """Uhlmann's Figs. 6a, 6b, 7a in our units:
    {disc: {"y": (t, y), "v": (t, v), "x": (t, |x - 4|)}}."""
    out = {}
    for disc in DISCS:
        fall, speed, lat = (ref.UHLMANN2005_FALL_CM[disc], ref.UHLMANN2005_FALL_SPEED_CMS[disc],
                            ref.UHLMANN2005_LATERAL_CM[disc])
        out[disc] = {"y": (fall[:, 0] / T_C, HEIGHT - fall[:, 1] / D_CM),
                     "v": (speed[:, 0] / T_C, -speed[:, 1] / U_C),
                     "x": (lat[:, 0] / T_C, np.abs(lat[:, 1]) / D_CM)}
    return out


def koblitz_curves():
    """Koblitz et al.'s Figs. 10a, 10c, 10d in our units (as :func:`uhlmann_curves`)."""
    s = ref.KOBLITZ2017_T_REF / T_C
    u_ref_over_uc = np.sqrt(np.pi / 4.0)  # u_ref = sqrt(pi d / 2 (rho - 1) g), rho - 1 = 0.5
    out = {}
    for disc in DISCS:
        y, v, x = (ref.KOBLITZ2017_Y_FROM_TOP_OVER_D[disc], ref.KOBLITZ2017_V_OVER_UREF[disc],
                   ref.KOBLITZ2017_X_OVER_D[disc])
        out[disc] = {"y": (y[:, 0] * s, HEIGHT + y[:, 1]),
                     "v": (v[:, 0] * s, v[:, 1] * u_ref_over_uc),
                     "x": (x[:, 0] * s, np.abs(x[:, 1] - 4.0))}
    return out


def finest_sentence(preset) -> str:
    """What the finest default-scheme run says: whether its trailing disc kissed the leading one
    as the coarser runs and the references do."""
    info, d = preset[-1]
    res = f"{float(info['resolution']):g}"
    if info.get("kissing", True) or len(preset) < 2:
        return (f"Our finest run is at d/dp {res}, below the paper's for its DDD2 (about 20), so "
                "the post-kiss difference is not yet a statement about the method.")
    return (f"At d/dp {res}, however, the trailing disc never kisses the leading one (smallest "
            f"gap {float(info['min_gap_over_d']):.2f} d at t = {float(info['t_min_gap']):.2f}); "
            "no coarser run and neither reference does this, so we take the run as suspect and "
            "claim no convergence from it.")


def approach_sentence(preset, t_ref: float) -> str:
    """How our first-contact times (:func:`first_contact_time`) approach the reference kiss
    ``t_ref`` with resolution: their distances to it and the local orders
    log(e_k / e_k+1) / log(res_k+1 / res_k) between successive resolutions (a fitted order needs
    them to agree, which we test, not assume)."""
    err = [abs(first_contact_time(i, d) - t_ref) for i, d in preset
           if first_contact_time(i, d) is not None]
    res = [float(i["resolution"]) for i, d in preset if first_contact_time(i, d) is not None]
    text = ("distances to Uhlmann's kiss " + " / ".join(f"{e:.2f}" for e in err))
    shrinking = all(b < a for a, b in zip(err, err[1:]))
    if len(err) < 3 or not shrinking or min(err) == 0.0:
        return text + (", shrinking with resolution." if shrinking else ", not monotone.")
    orders = [math.log(err[k] / err[k + 1]) / math.log(res[k + 1] / res[k])
              for k in range(len(err) - 1)]
    agree = max(orders) - min(orders) < 0.5
    return (text + ", shrinking with resolution at local orders "
            + " / ".join(f"{q:.1f}" for q in orders)
            + (" (consistent)." if agree else " (not one order, so none is fitted)."))


def fmt_time(t):
    return "-" if t is None else f"{t:.2f}"


def kiss_time(cur):
    """The kiss in a reference: the middle of the leading disc's steepest rise in fall speed (the
    trailing disc hits it), from the forward differences of its digitised speed."""
    t, v = cur["leading"]["v"]
    rate = -np.diff(v) / np.maximum(np.diff(t), 1e-9)
    k = int(np.argmax(rate))
    return float(0.5 * (t[k] + t[k + 1]))


def early_speed_deviation(ours, theirs, t_max=6.0):
    """Largest |v_ours - v_theirs| over both discs at their sample times t < ``t_max``."""
    out = 0.0
    for disc in DISCS:
        t, v = theirs[disc]["v"]
        keep = t < t_max
        out = max(out, float(np.max(np.abs(np.interp(t[keep], *ours[disc]["v"]) - v[keep]))))
    return out


def crossing_time(t_a, y_a, t_b, y_b):
    """First time the trailing disc (a) is below the leading one (b): the end of the tumble
    (linear interpolation of y_a - y_b on a's times); None if it never is."""
    diff = y_a - np.interp(t_a, t_b, y_b)
    k = np.nonzero(diff < 0.0)[0]
    if len(k) == 0 or k[0] == 0:
        return None
    i = k[0]
    return float(t_a[i - 1] + (t_a[i] - t_a[i - 1]) * diff[i - 1] / (diff[i - 1] - diff[i]))


def our_runs():
    """(info, data) of every ``uhlmann_res*`` run in results/, by resolution."""
    rs = []
    for p in sorted(glob.glob(os.path.join(RES, "uhlmann_res*_cr*.json"))):
        info = json.load(open(p))
        rs.append((info, np.loadtxt(p[:-5] + ".csv", delimiter=",", skiprows=1)))
    return sorted(rs, key=lambda r: (r[0]["resolution"], r[0].get("x_offset", 0.008) != 0.008,
                                     r[0].get("scheme", "midpoint") != "midpoint"))


def run_label(info):
    """'d/dp R', with the upper disc's offset when it is not Uhlmann's 0.008 d, and 'before
    665a1e1' for a run made before the rigid-body fix."""
    off = info.get("x_offset", 0.008)
    return (f"d/dp {info['resolution']:g}" + ("" if off == 0.008 else f", offset {off:g} d")
            + (f", before {RIGID_FIX}" if before_fix(info) else ""))


def our_curves(d):
    """Our run's curves as :func:`uhlmann_curves` (x as |x - 4|)."""
    out = {}
    for disc, b in DISCS.items():
        cx, cy, cv = COLUMNS[b]
        out[disc] = {"y": (d[:, 0], d[:, cy]), "v": (d[:, 0], d[:, cv]),
                     "x": (d[:, 0], np.abs(d[:, cx] - 4.0))}
    return out


def compare(ours, theirs, t_max, t_contact=None):
    """Largest and RMS |ours - theirs| of y per disc at their sample times up to ``t_max``
    (ours interpolated), the trailing disc's drafting peak (its largest fall speed up to the
    kiss: theirs up to :func:`kiss_time`, ours up to our first contact ``t_contact``, or
    ``t_max`` if none), the crossing time and both lateral distances at ``t_max``."""
    m = {}
    for disc in DISCS:
        t, y = theirs[disc]["y"]
        keep = t <= t_max
        dev = np.interp(t[keep], *ours[disc]["y"]) - y[keep]
        m[f"{disc}_y_max_dev"] = float(np.max(np.abs(dev)))
        m[f"{disc}_y_rms_dev"] = float(np.sqrt(np.mean(dev ** 2)))
        tx, x = theirs[disc]["x"]
        m[f"{disc}_lateral_at_end"] = float(np.interp(t_max, tx, x))
        m[f"{disc}_lateral_at_end_ours"] = float(np.interp(t_max, *ours[disc]["x"]))
    tv, v = theirs["trailing"]["v"]
    m["trailing_peak_speed"] = float(np.max(-v[tv <= min(t_max, kiss_time(theirs))]))
    ot, ov = ours["trailing"]["v"]
    end = t_max if t_contact is None else min(t_max, t_contact)
    m["trailing_peak_speed_ours"] = float(np.max(-ov[ot <= end]))
    m["crossing_time"] = crossing_time(*theirs["trailing"]["y"], *theirs["leading"]["y"])
    m["crossing_time_ours"] = crossing_time(*ours["trailing"]["y"], *ours["leading"]["y"])
    return m


def section_and_metrics():
    """(RESULTS.md lines, summary metrics, wall seconds) of the comparison; draws the figure.
    Empty when no run is in results/."""
    rs = our_runs()
    if not rs:
        return [], [], 0.0
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    refs = {"Uhlmann 2005": uhlmann_curves(), "Koblitz et al. 2017": koblitz_curves()}
    lines = ["", "## DKT against Uhlmann (2005) and Koblitz et al. (2017)", "",
             " ".join([
                 "`python experiments/ddd/run.py uhlmann --res R --cr 64`: DDD2's box (8 x 24),",
                 "density ratio 1.5 and Rep (391.3; theirs sqrt(g d^3) / nu = 391.5) with",
                 "Uhlmann's start, the leading disc at y = 18 and the trailing one at y = 20 (1.5",
                 "and 1.0 cm below the top wall of his 2 x 6 cm channel, d = 0.25 cm), the",
                 "trailing disc 0.008 d to the right (his +/- 0.001 cm), c_r = 64 (the DDD2",
                 "preset), the default scheme; float64. Their curves:",
                 ref.UHLMANN2005_SOURCE + ";", ref.KOBLITZ2017_SOURCE, "(both digitised by a",
                 "third party, good to about 1-2 % of each axis; converted to our units as",
                 "`experiments/ddd/uhlmann.py` says). Deviations of y are taken at their sample",
                 f"times up to t = {T_END_REF:.2f} (0.30 s, the end of Uhlmann's figures) and",
                 "are in d; fall speeds in sqrt(g d); lateral = |x - 4| at that time; crossing =",
                 "the time the trailing disc passes below the leading one (the tumble completed).",
                 "Wall s as recorded: the runs of 2026-12-21 shared the 2 cores with one or two",
                 "other runs, so they are upper bounds.",
             ]), "",
             "| run | particles | steps | wall s | vs | y dev leading max / rms | y dev trailing "
             "max / rms | trailing peak fall speed (theirs) | first contact t (their kiss) | "
             "crossing t (theirs) | lateral leading / trailing at the end (theirs) |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    metrics, wall = [], 0.0
    for info, d in rs:
        ours = our_curves(d)
        t_max = min(T_END_REF, float(d[-1, 0]))
        wall += max(0.0, info["wall_seconds"])
        common = dict(resolution={"d_over_dp": info["resolution"]},
                      n_particles=info["n_particles"], scheme=info["scheme"],
                      repulsion_c_r=info["repulsion"])
        stop = (f" (stopped at t = {info['t_end']:.2f}, compared up to then: "
                f"{info['stopped'].split(';')[0]})"
                if info.get("stopped") else "")
        for who, cur in refs.items():
            m = compare(ours, cur, t_max, first_contact_time(info, d))
            ct = m["crossing_time"]
            cto = m["crossing_time_ours"]
            lines.append(
                f"| {run_label(info)}, {info['scheme']}{stop} | {info['n_particles']} | "
                f"{info['steps']} | {info['wall_seconds']:.0f} | {who} | "
                f"{m['leading_y_max_dev']:.3f} / {m['leading_y_rms_dev']:.3f} | "
                f"{m['trailing_y_max_dev']:.3f} / {m['trailing_y_rms_dev']:.3f} | "
                f"{m['trailing_peak_speed_ours']:.3f} ({m['trailing_peak_speed']:.3f}) | "
                f"{fmt_time(first_contact_time(info, d))} ({kiss_time(cur):.2f}) | "
                f"{'-' if cto is None else f'{cto:.2f}'} ({'-' if ct is None else f'{ct:.2f}'}) | "
                f"{m['leading_lateral_at_end_ours']:.2f} / {m['trailing_lateral_at_end_ours']:.2f} "
                f"({m['leading_lateral_at_end']:.2f} / {m['trailing_lateral_at_end']:.2f}) |")
            src = ref.UHLMANN2005_SOURCE if who.startswith("Uhlmann") else ref.KOBLITZ2017_SOURCE
            at = f"{run_label(info)}, {info['scheme']} scheme"
            for disc in DISCS:
                metrics.append(summary.absolute_deviation(
                    f"dkt {disc} disc y(t), largest deviation from {who} (t <= {t_max:.2f}, {at})",
                    m[f"{disc}_y_max_dev"], "d", src, **common))
            metrics.append(summary.relative_error(
                f"dkt trailing disc peak fall speed vs {who} ({at})", m["trailing_peak_speed_ours"],
                m["trailing_peak_speed"], src, **common))
            if first_contact_time(info, d) is not None:
                metrics.append(summary.relative_error(
                    f"dkt time of first contact (gap < 2 dp) vs {who}'s kiss ({at})",
                    first_contact_time(info, d), kiss_time(cur), src, **common))
            if ct is not None and cto is not None:
                metrics.append(summary.relative_error(
                    f"dkt crossing time (trailing below leading) vs {who} ({at})", cto, ct, src,
                    **common))
    preset = [(i, d) for i, d in rs if i.get("x_offset", 0.008) == 0.008
              and i.get("scheme", "midpoint") == "midpoint" and not before_fix(i)]
    uh, ko = refs["Uhlmann 2005"], refs["Koblitz et al. 2017"]
    if preset:
        res = " / ".join(f"{i['resolution']:g}" for i, _ in preset)
        cmp = [compare(our_curves(d), uh, T_END_REF, first_contact_time(i, d)) for i, d in preset]
        peaks = " / ".join(f"{c['trailing_peak_speed_ours']:.3f}" for c in cmp)
        kisses = " / ".join(fmt_time(first_contact_time(i, d)) for i, d in preset)
        cu = compare(our_curves(preset[0][1]), uh, T_END_REF)
        ck = compare(our_curves(preset[0][1]), ko, T_END_REF)
        crossings = " / ".join("none by the end" if c["crossing_time_ours"] is None
                               else f"{c['crossing_time_ours']:.1f}" for c in cmp)
        laterals = " / ".join(f"{c['leading_lateral_at_end_ours']:.2f}" for c in cmp)
        spread = early_speed_deviation(ko, uh)
        early = " / ".join(f"{early_speed_deviation(our_curves(d), uh):.3f}" for _, d in preset)
        lines += ["", " ".join([
            "With the default scheme: up to t = 6 (before the trailing disc enters the near wake)",
            "the fall speeds of both",
            f"discs lie within {early} of Uhlmann's at d/dp {res} (largest over both discs; his",
            f"and Koblitz's curves differ by up to {spread:.3f} there).",
            f"The trailing disc's drafting peak, its largest fall speed, is {peaks} against",
            f"Uhlmann's {cu['trailing_peak_speed']:.3f} and Koblitz's",
            f"{ck['trailing_peak_speed']:.3f}",
            "(the two references differ by "
            f"{100 * abs(ck['trailing_peak_speed'] / cu['trailing_peak_speed'] - 1):.0f} % here);",
            f"the first contact (gap below 2 dp) comes at t = {kisses} against their kisses at",
            f"{kiss_time(uh):.2f} and {kiss_time(ko):.2f} (the leading disc's steepest speed-up),",
            approach_sentence(preset, kiss_time(uh)), "After the kiss the",
            "paths part: the trailing disc passes below the leading one at t =",
            f"{crossings} in ours against {cu['crossing_time']:.1f} (Uhlmann) and",
            f"{ck['crossing_time']:.1f} (Koblitz), and at t = {T_END_REF:.1f} the leading disc is",
            f"{laterals} d off the centreline against {cu['leading_lateral_at_end']:.1f} d in",
            "both:",
            "ours swing less far." if all(c["leading_lateral_at_end_ours"]
                                          < cu["leading_lateral_at_end"] for c in cmp)
            else "ours swing less far at some resolutions.",
            finest_sentence(preset),
        ]), "", FIX_NOTE]
    lines += ["", "Figure: `uhlmann_comparison.png` (y, v and |x - 4| of both discs; lines ours "
              "with the default scheme at the preset offset, markers theirs).", ""]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.2))
    marks = {"Uhlmann 2005": "o", "Koblitz et al. 2017": "s"}
    for who, cur in refs.items():
        for disc, col in (("leading", "C0"), ("trailing", "C3")):
            for k, key in enumerate(("y", "v", "x")):
                ax[k].plot(*cur[disc][key], marks[who], ms=3.5, mfc="none", color=col,
                           label=f"{who}, {disc}" if k == 0 else None)
    shown = preset or rs  # the default scheme at the preset offset (the table has the others)
    for n, (info, d) in enumerate(shown):
        ours = our_curves(d)
        ls = ("-", "--", ":", "-.", (0, (5, 1, 1, 1, 1, 1)))[n % 5]
        for disc, col in (("leading", "C0"), ("trailing", "C3")):
            for k, key in enumerate(("y", "v", "x")):
                ax[k].plot(*ours[disc][key], linestyle=ls, color=col, lw=1.2,
                           label=f"jsph {run_label(info)}, {disc}" if k == 0 else None)
    ax[0].set(xlabel="t / sqrt(d/g)", ylabel="y / d")
    ax[1].set(xlabel="t / sqrt(d/g)", ylabel="v / sqrt(g d)")
    ax[2].set(xlabel="t / sqrt(d/g)", ylabel="|x - 4| / d")
    for a in ax:
        a.set_xlim(0, 20)
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=7)
    fig.suptitle("DKT, Uhlmann's set-up (rho 1.5, Rep 391): jsph (default scheme, offset "
                 "0.008 d) against Uhlmann 2005 and Koblitz et al. 2017")
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "uhlmann_comparison.png"), dpi=110)
    plt.close(fig)
    return lines, metrics, wall


if __name__ == "__main__":
    print("\n".join(section_and_metrics()[0]))
