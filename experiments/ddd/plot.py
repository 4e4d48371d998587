"""Figures, RESULTS.md and summary.json for the DDD experiment (reads results/ written by run.py)."""

from __future__ import annotations

import glob
import json
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import uhlmann  # noqa: E402  (experiments/ddd/uhlmann.py, beside this script)

from jsph import summary  # noqa: E402
from jsph.cases.ddd import DEFAULTS, PRESETS  # noqa: E402
from jsph.provenance import code_label  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
RES = os.path.join(HERE, "results")
# Table 2 of the paper (DDD1, minimum gap (c - d)/d against c_r; first column chosen), via
# ../shared/PARAMETERS.md; the c_r values lost their power of ten in extraction.
TABLE2_CHOSEN_GAP = 0.0659
PRESET_OFFSET = DEFAULTS["x_offset"]

# notes on particular runs, shown in their case's section when the run is in results/
RUN_NOTES = {
    "ddd1_res8_cr4_midpoint": [
        "",
        ("DDD1 at d/dp 8, rerun on 2026-12-21 with the rigid-body fix of 665a1e1 (1132 steps, "
         "747 s beside a test run): the upper disc stays in line behind the lower one (its x "
         "from 5.01 to 4.99 by t = 24, the lower disc's from 5.00 to 4.98; "
         "results/ddd1_res8_cr4_midpoint.csv), first contact (gap below 2 dp) at t = 24.6, "
         "closest at t = 28.09 (0.38 dp, 0.048 d), and the pair tumble, as at d/dp 6 with the "
         "fix (0.081 d at t = 26.59) and at d/dp 11 before it (0.036 d at t = 29.1). Before the "
         "fix the d/dp 8 run was the odd one out (results at 90fc494): as the upper disc entered"
         " the lower one's wake it drifted sideways (x from 5.01 to 4.62 by t = 24), to the left"
         " although the 0.02 d offset is to the right, and the pair tumbled from a wider "
         "approach (0.36 d, 2.9 dp, at t = 27.3); that was the spurious spin of the old rigid "
         "reduction (the DKT section below). The pressure-fix and multigrid-fix reruns described"
         " next were all made before the rigid-body fix."),
        "",
        ('Pressure solves at d/dp 11 (39912 particles, multigrid CG), first run (before the '
         'fixes below): 43 of the 1955 steps ended'
         ' with a reported relative residual above cg_tol = 1e-6, 14 above 1e-4, the largest '
         '6.8e-3 at t = 46.8 (the runner warned 7 times; runs/<tag>/output.h5 '
         'series/cg_residual), mostly in pairs of consecutive steps; at d/dp 8, 6 steps up to '
         '7.9e-6; the d/dp 6 runs and SDD at d/dp 18 none. Cause, found after these runs and '
         'fixed at 16fde93: a particle coupled to the rest only through a pair at the very edge '
         'of the kernel support (at d/dp 8, t = 6.4: one pair of weight 5e-33 against row sums '
         'of about 0.9) made the PPE nearly singular; its pressure came out at -9e10 and the '
         'rounding of it left the true residual at 5e-6 after CG had met 1e-6 (and the next '
         'step, warm-started from it, the same). jsph.ppe.assemble_ppe now cuts such rows loose '
         '(row sum below 1e-8 of the largest: identity rows, their pairs dropped both ways); '
         'rerun with the fix to t = 80 at d/dp 8, every one of the 912 solves met cg_tol (the '
         'largest residual 9.999e-7). d/dp 6 rerun with the fix and the multigrid fix of '
         'd338683 (2026-12-20, 531 steps, 520 s beside one other run): every solve met cg_tol '
         '(largest 9.94e-7), the same minimum gap (0.0963441 d, to 1e-10) and the disc centres '
         'within 0.016 d of the first run to t = 80 (that run is replaced in results/ by the '
         'rigid-body-fix rerun of 2026-12-21, described below). d/dp 11 rerun with both fixes (2026-12-20, '
         'jsph code as at bf671aa, 1947 steps, 4311 s on the 2 cores, shared with test runs '
         'for its first quarter hour, so not a speed figure): every one of the 1947 solves '
         'met cg_tol (largest '
         'reported residual 9.988e-7); the disc centres and velocities within 1e-4 d (and '
         '2e-4 sqrt(gd)) of the first run up to the closest approach, the same minimum gap '
         '(0.035886 against 0.035910 d, both at t = 29.14); after tumbling the paths part by up '
         'to 0.21 d (the lower disc\'s height at t = 80; u_y at t = 80 of the lower and upper '
         'disc -0.175 / -0.208 against -0.176 / -0.205). The first d/dp 11 run\'s residuals '
         'above cg_tol thus did not change its approach and kiss; the numbers of that run are '
         'replaced by the rerun\'s in results/.'),
    ],
    "ddd1_res6_cr4_midpoint": [
        "",
        ("DDD1 at d/dp 6, rerun on 2026-12-21 with the rigid-body fix (jsph as at d42d99b; 576 "
         "steps, 194 s on the 2 cores): closest at t = 26.59, 0.0813 d (0.49 dp), kissing and "
         "tumbling, against 0.0963 d (0.58 dp) at t = 26.65 in 531 steps before the fix (results"
         " at 217020a). With the fix the gap at the kiss shrinks from d/dp 6 to 8 by 0.49 to "
         "0.38 dp (0.081 to 0.048 d)."),
    ],
    "ddd2_res6_cr64_midpoint": [
        "",
        ("DDD2 at d/dp 6, rerun on 2026-12-21 with the rigid-body fix (jsph as at d42d99b; 647 "
         "steps, 504 s on the 2 cores beside the test suite): closest at t = 9.10, 0.0763 d "
         "(0.46 dp), kissing and tumbling, against 0.0912 d (0.55 dp) at t = 9.18 in 565 steps "
         "before the fix (results at 217020a). With the fix the gap at the kiss shrinks from "
         "d/dp 6 to 8 by 0.46 to 0.32 dp (0.076 to 0.041 d)."),
    ],
    "ddd2_res8_cr64_midpoint": [
        "",
        ("DDD2 at d/dp 8, rerun on 2026-12-21 with the rigid-body fix of 665a1e1 (855 steps, "
         "373 s beside a test run): the upper disc stays in the lower one's wake (its x from "
         "4.02 to 3.94 by t = 10, the lower disc's from 4.00 to 4.18; "
         "results/ddd2_res8_cr64_midpoint.csv), first contact (gap below 2 dp) at t = 8.88, "
         "closest at t = 9.53 (0.32 dp), and the pair tumble (the line of centres past 45 "
         "degrees at t = 17.8, near the bottom). Before the fix (results at 90fc494) it took "
         "another path: the upper disc left the wake sideways at t = 6-9 (x from 4.0 to 3.2), "
         "fell beside the lower one and came closest only at t = 19.6 near the bottom, 2.0 dp "
         "apart (no kissing), on the side opposite its offset for either sign of it (the mirror "
         "test below). That was the spurious spin of the old rigid reduction (the DKT section "
         "below), not the particle lattice."),
        "",
        ('Mirror test, before the rigid-body fix (results/ddd2_res8_cr64_midpoint_off-0.02.*, '
         '2026-12-18, 1481 s on the '
         'CPU shared with short analysis scripts): the same run with the upper disc offset 0.02 '
         'd to the left instead of the right. Up to t = 8 it is the mirror image of the preset '
         'run (8 - x of its discs within 0.06 d of the x of the preset run\'s, y within 0.05 d): '
         'the upper disc leaves the wake on the side opposite its offset, so the offset, not '
         'the lattice, sets that direction. From t = 10 on the two part: the upper disc swings '
         'back across the axis at other times (8 - x = 4.45 against x = 4.07 at t = 14), the '
         'gap does not fall below its early 7.4 dp (t = 5.6) until the lower disc is at the '
         'bottom (against 2.05 dp at t = 19.6 in the preset run), and the pair end apart there '
         '(0.42 d at t = 26, where the run ends; no kissing). What starts the parting was not '
         'measured (candidates: rounding in sums whose order is not mirror-symmetric, or a '
         'start that is not exactly mirror-symmetric); at Rep 391 it grows into a different '
         'path within about 10 time units.'),
    ],
    "ddd2_res6_cr64_midpoint_off0.04": [
        "",
        ("The offset ensembles side by side: at d/dp 6 the drafting, kissing and tumbling "
         "hardly depend on the offset (offsets 0.005 and 0.04 d before the rigid-body fix, "
         "0.02 d with it: closest approach at t = 8.96-9.10, 0.45-0.50 dp, every run kisses and"
         " tumbles; the 0.005 and 0.04 d runs of 2026-12-18 on the idle CPU, 264 and 213 s; the"
         " 0.02 d run before the fix: t = 9.18, 0.55 dp); at d/dp 8, before the rigid-body fix, the "
         "upper disc left the wake before it could kiss for either sign of the offset (the "
         "preset offset's rerun with the fix kisses at t = 9.53)."),
    ],
    "ddd2_res11_cr64_midpoint": [
        "",
        ("DDD2 at d/dp 11 (26140 particles), rerun on 2026-12-21 with the rigid-body fix (jsph "
         "as at d42d99b; 1150 steps, 736 s on the 2 cores, alone; every pressure solve met "
         "cg_tol): the upper disc stays in the wake (x = 4.00-4.06 at t = 10), kisses at t = "
         "10.30 (0.27 dp, 0.0250 d) and the pair tumble, the line of centres past 45 degrees "
         "from the vertical at t = 15.9 (d/dp 6 / 8 with the fix: 18.5 / 17.8) and the upper "
         "disc below the lower one from t = 21.1 (d/dp 6 / 8: 25.1 / 21.2). The run stopped "
         "at t = 24.37, 1.6 time units before its t_end, when a fluid particle squeezed between"
         " the lower disc and the bottom wall left the box (the DDD2 case has no body-wall "
         "contact force; the runner kept the frames to t = 23.98 and the checkpoint of t = "
         "20.81). The run before the fix (2026-12-20, d338683, 1153 steps to t = 26, 2040 s "
         "shared) kissed at t = 10.27 (0.28 dp, 0.0252 d) and turned back from 57 degrees as "
         "the lower disc reached the bottom: at d/dp 11 the fix changed the approach and kiss "
         "by less than 1 % of the gap, where at d/dp 8 it changed the path."),
    ],
}


code = code_label  # the solver revision of a run (jsph.provenance)


def runs(name):
    out = []
    for p in sorted(glob.glob(os.path.join(RES, f"{name}_res*_cr*.json"))):
        if p.endswith("_cr_calibration.json"):
            continue
        info = json.load(open(p))
        data = np.loadtxt(p[:-5] + ".csv", delimiter=",", skiprows=1, ndmin=2)
        out.append((info, data))
    for info, _ in out:  # runs without a scheme field predate the default midpoint scheme
        info.setdefault("scheme", "paper")
        info.setdefault("x_offset", PRESET_OFFSET)  # nor an offset field: the preset's
    return sorted(out, key=lambda x: (x[0]["scheme"] != "paper", x[0]["repulsion"],
                                      x[0]["resolution"], x[0]["x_offset"]))


def preset_runs(rs):
    """The runs with the preset offset of the upper disc and no body-wall contact force, as in
    the paper (the offset ensemble and the contact runs aside)."""
    return [(i, d) for i, d in rs if i["x_offset"] == PRESET_OFFSET and not contact(i)]


def contact(info) -> bool:
    """Whether a run had the body-wall contact force (c_w > 0; beyond the paper)."""
    return bool(info.get("wall_repulsion", 0.0))


def contact_section(name, rs):
    """Lines on the runs with the body-wall contact force (``run.py --cw``), each against the
    run without it of the same scheme, c_r, d/dp and offset: how far the discs came down and
    whether the run completed."""
    base = {(i["scheme"], i["repulsion"], i["resolution"], i["x_offset"]): (i, d)
            for i, d in rs if not contact(i)}
    rows = sorted(((i, d) for i, d in rs if contact(i)),
                  key=lambda m: (m[0]["resolution"], m[0]["wall_repulsion"]))
    if not rows:
        return []
    notes = []
    out = ["", f"Body-wall contact ({name.upper()}; `run.py {name} --cw C`, beyond the paper, "
           "which has no body-wall force): the same runs with the contact force of the eq-27 kind "
           "against the walls (jsph.rigid.wall_contact_force, c_w = C). Lowest y - r: the "
           "smallest height of either disc's surface above the bottom wall (negative: the disc "
           "overlaps the wall).", "",
           "| d/dp | c_r | c_w | particles | min gap / d | t(min gap) | lowest y - r (d) | "
           "last t | stopped | lowest y - r without c_w (last t) | steps | wall s | code |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for i, d in rows:
        low = float(np.min(d[:, [2, 6]])) - 0.5
        b = base.get((i["scheme"], i["repulsion"], i["resolution"], i["x_offset"]))
        without = (f"{float(np.min(b[1][:, [2, 6]])) - 0.5:.3f} ({b[0]['t_end']:.1f}"
                   + (", stopped)" if b[0].get("stopped") else ")") if b else "not run")
        out.append(f"| {i['resolution']:g} | {i['repulsion']:g} | {i['wall_repulsion']:g} | "
                   f"{i['n_particles']} | {i['min_gap_over_d']:.4f} | {i['t_min_gap']:.2f} | "
                   f"{low:.3f} | {i['t_end']:.1f} | {'yes' if i.get('stopped') else 'no'} | "
                   f"{without} | {i['steps']} | {i['wall_seconds']:.0f} | {code(i)} |")
        t_c = first_near_wall(d, WIDTH[name], 1.0 / i["resolution"])
        notes += ["", f"d/dp {i['resolution']:g}, c_w {i['wall_repulsion']:g}: a disc first "
                  f"comes within 2 dp of a wall at t = {t_c:.2f}; the closest either disc's "
                  "surface comes to a side wall is "
                  f"{float(np.min(side_distance(d, WIDTH[name]))):.3f} d."]
        if b is not None:
            dy = centre_difference(d, b[1], t_c)
            notes[-1] += (f" Up to then the disc centres lie within {dy:.2g} d of the run "
                          f"without the force (code {code(b[0])}"
                          + ("; another code version, so the difference is not the force's "
                             "alone)." if code(b[0]) != code(i) else ")."))
        if i.get("stopped"):
            notes[-1] += f" The run ended early: {i['stopped'].split('; the last good')[0]}."
    for (i, d), (j, e) in zip(rows, rows[1:]):  # consecutive c_w at one d/dp, one code
        if i["resolution"] != j["resolution"] or code(i) != code(j):
            continue
        dp = 1.0 / i["resolution"]
        t_c = min(first_near_wall(d, WIDTH[name], dp), first_near_wall(e, WIDTH[name], dp))
        dx = centre_difference(d, e, t_c)
        notes += ["", f"c_w {i['wall_repulsion']:g} against {j['wall_repulsion']:g} (d/dp "
                  f"{i['resolution']:g}, one code version): the disc centres agree to {dx:.2g} d "
                  f"up to t = {t_c:.2f}, where a disc first comes within 2 dp of a wall in "
                  "either run."]
    return out + notes


WIDTH = {name: p["width"] for name, p in PRESETS.items()}  # the box widths, in d


def side_distance(d, width):
    """Smallest distance of either disc's surface (radius 0.5) from the side walls x = 0 and
    x = ``width``, per CSV row of a run."""
    x = d[:, [1, 5]]
    return np.min(np.minimum(x - 0.5, width - x - 0.5), axis=1)


def wall_distance(d, width):
    """Smallest distance of either disc's surface from any of the side and bottom walls."""
    return np.minimum(side_distance(d, width), np.min(d[:, [2, 6]], axis=1) - 0.5)


def first_near_wall(d, width, dp):
    """The first time a disc's surface comes within 2 dp of a wall (the run's last time if
    never), from a run's CSV rows ``d``."""
    near = np.flatnonzero(wall_distance(d, width) < 2.0 * dp)
    return float(d[near[0], 0]) if near.size else float(d[-1, 0])


def centre_difference(d, e, t_max):
    """Largest difference of either disc centre's x or y between runs ``d`` and ``e`` (CSV rows,
    ``e`` interpolated to ``d``'s times) up to ``t_max`` and over the times both cover."""
    keep = d[:, 0] <= min(t_max, e[-1, 0])
    return max(float(np.max(np.abs(np.interp(d[keep, 0], e[:, 0], e[:, k]) - d[keep, k])))
               for k in (1, 2, 5, 6))


def offset_groups(rs):
    """The offset ensembles: {(scheme, c_r, d/dp): [(info, data), ...] by offset} for every
    scheme, c_r and d/dp run with two or more offsets of the upper disc."""
    groups = {}
    for info, d in rs:
        groups.setdefault((info["scheme"], info["repulsion"], info["resolution"]), []).append(
            (info, d))
    return {k: sorted(v, key=lambda m: m[0]["x_offset"]) for k, v in sorted(groups.items())
            if len(v) >= 2}


def offset_section(rs):
    """Lines of the offset ensembles: the closest approach of each member and the spread of its
    time."""
    out = []
    for (scheme, cr, res), members in offset_groups(rs).items():
        infos = [i for i, _ in members]
        ts = [i["t_min_gap"] for i in infos]
        out += ["", f"Offset ensemble ({scheme}, c_r = {cr:g}, d/dp {res:g}): the upper disc's "
                "horizontal offset, which breaks the left-right symmetry, varied (the disc's "
                "particle count follows the lattice it is cut from):", "",
                "| offset / d | particles | min gap / d | min gap / dp | t(min gap) | kissing | "
                "tumbling | steps | wall s | code |", "|---|---|---|---|---|---|---|---|---|---|"]
        for i in infos:
            out.append(f"| {i['x_offset']:g} | {i['n_particles']} | {i['min_gap_over_d']:.4f} | "
                       f"{i['min_gap_over_dp']:.2f} | {i['t_min_gap']:.2f} | "
                       f"{'yes' if i['kissing'] else 'no'} | {'yes' if i['tumbling'] else 'no'} "
                       f"| {i['steps']} | {i['wall_seconds']:.0f} | {code(i)} |")
        kiss = sum(i["kissing"] for i in infos)
        out += ["", f"Across the {len(infos)} offsets t(min gap) spans {min(ts):.2f}-{max(ts):.2f} "
                f"(mean {np.mean(ts):.2f}); {kiss} of {len(infos)} kiss, "
                f"{sum(i['tumbling'] for i in infos)} tumble."]
    return out


def offset_figure(name, rs):
    """gap / dp against t for every run of an offset ensemble (<name>_offsets.png); False if the
    case has none."""
    groups = offset_groups(rs)
    if not groups:
        return False
    fig, ax = plt.subplots(1, len(groups), figsize=(5 * len(groups), 3.8), squeeze=False)
    for a, ((scheme, cr, res), members) in zip(ax[0], groups.items(), strict=True):
        for info, d in members:
            a.plot(d[:, 0], d[:, 9] * res, label=f"offset {info['x_offset']:g} d")
        a.axhline(2.0, color="k", lw=0.6, ls=":", label="kissing: 2 dp")
        a.set(xlabel="t", ylabel="gap / dp", ylim=(-1, 16),
              title=f"{name.upper()}, d/dp {res:g}, c_r = {cr:g}, {scheme}")
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, f"{name}_offsets.png"), dpi=110)
    plt.close(fig)
    return True


def resolution_section(rs):
    """Lines of a resolution study: the runs of one scheme and c_r at two or more d/dp, with the
    observed order and Richardson value (jsph.summary.richardson) of the time of closest approach
    and of the gap in units of d where three of them converge monotonically."""
    groups = {}
    for info, _ in rs:  # runs before and after the rigid-body fix are not mixed
        groups.setdefault((info["scheme"], info["repulsion"], uhlmann.before_fix(info)),
                          []).append(info)
    out = []
    for (scheme, cr, before), infos in sorted(groups.items()):
        infos = sorted(infos, key=lambda i: i["resolution"])
        if len(infos) < 2:
            continue
        made = (f"runs made before the rigid-body fix {uhlmann.RIGID_FIX}" if before
                else "runs with the rigid-body fix")
        out += ["", f"Resolution study ({scheme}, c_r = {cr:g} at every d/dp, {made}; the "
                "paper's Table 2 chose c_r for each resolution instead):", "",
                "| d/dp | particles | min gap / d | min gap / dp | t(min gap) | kissing | "
                "tumbling | steps | wall s | code |", "|---|---|---|---|---|---|---|---|---|---|"]
        for i in infos:
            out.append(f"| {i['resolution']:g} | {i['n_particles']} | {i['min_gap_over_d']:.4f} "
                       f"| {i['min_gap_over_dp']:.2f} | {i['t_min_gap']:.2f} | "
                       f"{'yes' if i['kissing'] else 'no'} | {'yes' if i['tumbling'] else 'no'} "
                       f"| {i['steps']} | {i['wall_seconds']:.0f} | {code(i)} |")
        if len(infos) >= 3:
            last = infos[-3:]
            h = [1.0 / i["resolution"] for i in last]
            for key, what in (("t_min_gap", "t(min gap)"), ("min_gap_over_d", "min gap / d")):
                r = summary.richardson(h, [i[key] for i in last])
                out.append("")
                out.append(f"{what} over d/dp " + ", ".join(f"{i['resolution']:g}" for i in last)
                           + (": no observed order between 0.1 and 8 (not monotone, or the "
                              "differences grow with resolution), so no extrapolation."
                              if r is None
                              else f": observed order {r['order']:.2f}, Richardson value "
                              f"{r['extrapolated']:.4g}."))
                if key == "min_gap_over_d" and r is not None:
                    out.append("")
                    out.append("At one c_r for every d/dp the closest gap is set by the range "
                               "of eq (27), 2h, which shrinks with dp: the gap in d has no "
                               "resolution-independent limit but contact, so this order and "
                               "value describe these runs, not a converged gap.")
    return out


def calibration_section():
    """The c_r calibration by gradient (calibrate_cr.py): text and table from its JSON files."""
    cals = [json.load(open(p)) for p in sorted(glob.glob(os.path.join(RES, "*_cr_calibration.json")))]
    if not cals:
        return []
    checks = "; ".join(
        f"{c['case'].upper()} d/dp {c['resolution']:g}, c_r = {c['c_r_preset']:g}: "
        f"{c['check_preset']['window_min_gap_over_dp']:.8f} dp in the window, "
        f"{c['check_preset']['complete_run_min_gap_over_dp']:.8f} dp in the complete run"
        for c in cals if c["check_preset"].get("complete_run_min_gap_over_dp") is not None)
    out = ["## c_r calibrated by gradient (replaces the manual Table 2 sweep)", "",
           "`python experiments/ddd/calibrate_cr.py ddd1` (and `ddd2`): "
           "`jsph.calibrate.calibrate_repulsion` finds c_r for a target closest approach (1 dp, "
           "what the paper's Table 2 sweep chose by hand, at d/dp 6; the paper's own DDD1 gap of "
           "Table 2, 0.0659 d, at d/dp 8 with the rigid-body fix) by "
           "Newton's method in log c_r, the slope d gap / d log c_r from forward-mode AD through "
           "every step of the window (CG solves, rigidity constraint, eq 27). Only the approach "
           "window is differentiated: the run to the window start is made once; there the solid "
           "particles of the two discs are farther apart than the colour support 2h of eq 27 and "
           "the gap is the smallest so far, so nothing before it depends on c_r. Check of that "
           f"claim, the window run forward at the preset c_r against the complete run: {checks}. "
           "float64, 2-core CPU (the d/dp 6 calibrations shared it with 2-3 other jobs, so their "
           "wall times are upper bounds; the d/dp 8 one ran alone).", "",
           "| case | d/dp | scheme, code | target gap / dp (/ d) | window start t (step), steps | "
           "closest particles at start / dp (2h / dp) | Newton iterates: c_r (min gap / dp) | "
           "calibrated c_r | min gap / dp | wall s |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for c in cals:
        w = c["window"]
        its = ", ".join(f"{e['c_r']:.4g} ({e['gap_over_dp']:.4f})" for e in c["newton"])
        made = f"{c.get('scheme', 'paper')}, {code_label(c)}"
        tgt = c.get("target_gap_over_d", c["target_gap_over_dp"] * c["dp"])
        out.append(f"| {c['case'].upper()} | {c['resolution']:g} | {made} | "
                   f"{c['target_gap_over_dp']:.4g} ({tgt:.4f}) | {w['t_start']:.2f} "
                   f"({w['step_start']}), {w['steps']} | {w['interbody_min_distance_over_dp']:.2f}"
                   f" ({w['two_h_over_dp']:.2f}) | {its} | **{c['c_r_calibrated']:.4g}** | "
                   f"{c['min_gap_over_dp_at_calibrated']:.5f} | "
                   f"{c['wall_seconds']['calibration']:.0f} |")
    out += ["", "The gap grows slowly with c_r (0.12-0.25 dp per e-fold, less at larger c_r), "
            "which is why the Table 2 columns span three decades. The DDD2 file's "
            "`closest_approach_so_far_at_start` was filled in from the same approach run after the "
            "script's check was corrected from \"monotone\" to \"smallest so far\" (the DDD2 gap "
            "first grows from 1.000 to 1.005 d). Complete runs at a calibrated c_r appear in the "
            "tables above (DDD2 c_r = 970: the complete run's minimum gap is 1.00 dp, and the discs "
            "kiss and tumble); the presets of `jsph.cases.ddd` stay c_r = 4 and 64.", ""]
    return out


def calibration_metrics():
    """Summary metrics of the calibrations: the calibrated c_r (fitted) and whether the gap at it
    meets its target to 0.1 % (a criterion; for the paper's DDD1 gap the target is Table 2's
    0.0659 d)."""
    out = []
    for p in sorted(glob.glob(os.path.join(RES, "*_cr_calibration.json"))):
        c = json.load(open(p))
        tag = f"{c['case'].upper()} d/dp {c['resolution']:g}, target {c['target_gap_over_dp']:.4g} dp"
        common = dict(resolution={"d_over_dp": c["resolution"]}, n_particles=c["n_particles"],
                      scheme=c.get("scheme", "paper"),
                      target_source=c.get("target_source", "1 dp, the paper's manual choice"))
        out.append(summary.own_value(f"calibrated c_r ({tag})", c["c_r_calibrated"], "fitted",
                                     **common))
        miss = abs(c["min_gap_over_dp_at_calibrated"] / c["target_gap_over_dp"] - 1.0)
        out.append(summary.criterion(
            f"gap at the calibrated c_r meets its target ({tag})",
            "|min gap / target - 1| below 1e-3 (the Newton tolerance)", miss, bool(miss < 1e-3),
            **common))
    return out


def main():
    lines = ["# DDD: drafting, kissing and tumbling of two settling discs (paper section 3.2)", "",
             "Units d, sqrt(g d). DDD1: box 10 x 30, Rep = 56, D = 1.1, discs at y = 23 and 25 "
             "(Hashemi et al. 2012 set-up); DDD2: box 8 x 24, Rep = 391.3, D = 1.5, discs at 16 and "
             "18 (Glowinski et al. 2001). The upper disc is offset 0.02 d to the right (guess, "
             "breaks the symmetry). V = 100, WHM, viscous_form = hybrid; scheme per row: paper = "
             "`jsph.config.paper_numerics()` (the defaults before 2026-12-17), midpoint = "
             "`Numerics()` (midpoint step, extrapolated walls; `run.py --scheme`); "
             "float64 on the 2-core CPU. Gap = (centre distance - d)/d. Kissing: gap < 2 dp; "
             "tumbling: after the closest approach the line of centres turns past 45 degrees from the "
             "vertical. "
             "Reproduce: `python experiments/ddd/run.py ddd1 --cr ...`, `... ddd2`, then "
             "`python experiments/ddd/plot.py`.", ""]
    summ_metrics = []
    summ_wall = 0.0
    figures = ["`ddd1_history.png`, `ddd2_history.png` (y, u_y of both discs, gap)",
               "`ddd1_snapshots.png`, `ddd2_snapshots.png`"]
    for name in ("ddd1", "ddd2"):
        every = runs(name)
        rs = preset_runs(every)  # the tables, resolution study and figures: the preset offset
        if not rs:
            continue
        lines += [f"## {name.upper()}", "",
                  "| scheme | c_r | d/dp | particles | min gap / d | min gap / dp | t(min gap) | "
                  "kissing | tumbling | steps | wall s | code |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for info, _ in rs:
            lines.append(
                f"| {info['scheme']} | {info['repulsion']:g} | {info['resolution']:g} | "
                f"{info['n_particles']} | "
                f"{info['min_gap_over_d']:.4f} | {info['min_gap_over_dp']:.2f} | "
                f"{info['t_min_gap']:.1f} | {'yes' if info['kissing'] else 'no'} | "
                f"{'yes' if info['tumbling'] else 'no'} | {info['steps']} | "
                f"{info['wall_seconds']:.0f} | {code(info)} |")
        for info, _ in rs:
            if info.get("stopped"):
                note = (" (the c_r = 0.5 DDD2 run stopped at t = 29.95 when a particle left the "
                        "box as the discs reached the bottom wall; it was analysed from its output, "
                        "its wall time not recorded)" if info["tag"] == "ddd2_res6_cr0.5" else "")
                lines += ["", f"c_r = {info['repulsion']:g} ({info['scheme']}): the run ended at "
                          f"t = {info['t_end']:.1f}: {info['stopped']}{note}."]
        paper_runs = {(i["repulsion"], i["resolution"]): i for i, _ in rs if i["scheme"] == "paper"}
        for info, _ in rs:
            old = paper_runs.get((info["repulsion"], info["resolution"]))
            if info["scheme"] != "paper" and old:
                lines += ["", f"The default scheme ({info['scheme']}) at c_r = "
                          f"{info['repulsion']:g}, d/dp {info['resolution']:g}: minimum gap "
                          f"{info['min_gap_over_dp']:.2f} dp against {old['min_gap_over_dp']:.2f} "
                          f"with the paper's scheme, closest approach at t = "
                          f"{info['t_min_gap']:.1f} against {old['t_min_gap']:.1f}; kissing "
                          f"{'yes' if info['kissing'] else 'no'}, tumbling "
                          f"{'yes' if info['tumbling'] else 'no'} (paper scheme: "
                          f"{'yes' if old['kissing'] else 'no'}, "
                          f"{'yes' if old['tumbling'] else 'no'})."]
        lines += resolution_section(rs)
        lines += offset_section([(i, d) for i, d in every if not contact(i)])
        lines += contact_section(name, every)
        for tag, note in RUN_NOTES.items():
            if any(i["tag"] == tag for i, _ in every):
                lines += note
        if name == "ddd1":
            lines += ["", f"Paper Table 2 (d/dp = 14.5): the chosen c_r gives a minimum gap of "
                      f"{TABLE2_CHOSEN_GAP} d, about one particle spacing; smaller c_r let the discs "
                      "overlap (negative gaps)."]
        lines.append("")
        fig, ax = plt.subplots(1, 3, figsize=(14, 4))
        for info, d in rs:
            lab = f"c_r = {info['repulsion']:g}, d/dp {info['resolution']:g}, {info['scheme']}"
            ax[0].plot(d[:, 0], d[:, 2], label=f"lower, {lab}")
            ax[0].plot(d[:, 0], d[:, 6], "--", label=f"upper, {lab}")
            ax[1].plot(d[:, 0], d[:, 4], label=f"lower, {lab}")
            ax[1].plot(d[:, 0], d[:, 8], "--", label=f"upper, {lab}")
            ax[2].plot(d[:, 0], d[:, 9] / (1.0 / info["resolution"]), label=lab)
        ax[2].axhspan(0.5, 1.5, color="g", alpha=0.15, label="target 0.5-1.5 dp")
        ax[0].set(xlabel="t", ylabel="y / d")
        ax[1].set(xlabel="t", ylabel="u_y")
        ax[2].set(xlabel="t", ylabel="gap / dp", ylim=(-1, 12))
        for a in ax:
            a.grid(alpha=0.3)
            a.legend(fontsize=7)
        fig.suptitle(name.upper())
        fig.tight_layout()
        fig.savefig(os.path.join(HERE, f"{name}_history.png"), dpi=110)
        plt.close(fig)
        # snapshots of the discs (DKT)
        info, _ = min(rs, key=lambda x: abs(x[0]["min_gap_over_dp"] - 1.0))
        fr = os.path.join(RES, f"{info['tag']}_frames.npz")
        if os.path.exists(fr):
            f = np.load(fr)
            t = f["t"]
            tk = info["t_min_gap"]
            picks = sorted(set(int(np.argmin(np.abs(t - tt))) for tt in
                               (0.0, 0.5 * tk, 0.9 * tk, tk, 1.15 * tk, 1.4 * tk, t[-1])))
            box = (10.0, 30.0) if name == "ddd1" else (8.0, 24.0)
            fig, ax = plt.subplots(figsize=(3.2 * box[0] / 8, 9))
            for k in picks:
                for b in (0, 1):
                    m = f["body"] == b
                    ax.plot(f["pos"][k, m, 0], f["pos"][k, m, 1], ".", ms=1.2,
                            color="C0" if b == 0 else "C3")
                ctr = f["pos"][k].mean(axis=0)
                ax.annotate(f"t={t[k]:.1f}", (ctr[0] + 1.0, ctr[1]), fontsize=7)
            ax.set(xlim=(0, box[0]), ylim=(0, box[1]), xlabel="x / d", ylabel="y / d",
                   title=f"{name.upper()}, c_r = {info['repulsion']:g}\nlower disc blue, upper red")
            ax.set_aspect("equal")
            ax.grid(alpha=0.3)
            fig.tight_layout()
            fig.savefig(os.path.join(HERE, f"{name}_snapshots.png"), dpi=110)
            plt.close(fig)
        chosen = min(rs, key=lambda x: abs(x[0]["min_gap_over_dp"] - 1.0))[0]
        res = {"d_over_dp": chosen["resolution"]}
        common = dict(resolution=res, n_particles=chosen["n_particles"],
                      repulsion_c_r=chosen["repulsion"], t_end=chosen["t_end"],
                      scheme=chosen["scheme"])
        gap = chosen["min_gap_over_dp"]
        summ_metrics.append(summary.criterion(
            f"{name} min gap / dp (c_r={chosen['repulsion']:g}, the run closest to 1 dp)",
            "minimum surface gap between 0.5 and 1.5 dp (paper Table 2 chose c_r for a gap of "
            "about one dp; c_r here chosen among our runs for it, so not an independent check)",
            gap, bool(0.5 <= gap <= 1.5), **common))
        if name == "ddd1":
            summ_metrics.append(summary.relative_error(
                f"ddd1 min gap / d (c_r={chosen['repulsion']:g})", chosen["min_gap_over_d"],
                TABLE2_CHOSEN_GAP, "paper Table 2 (DDD1, chosen c_r, at the paper's resolution "
                "d/dp about 14.5, not this one)", **common))
        summ_metrics.append(summary.criterion(
            f"{name} kissing and tumbling (c_r={chosen['repulsion']:g})",
            "the discs kiss (gap < 2 dp) and tumble (line of centres past 45 degrees), as in "
            "Fortes et al. 1987 and Glowinski et al. 2001", float(chosen["kissing"] and
                                                                  chosen["tumbling"]),
            bool(chosen["kissing"] and chosen["tumbling"]), **common))
        summ_wall += sum(i["wall_seconds"] for i, _ in every)
        if offset_figure(name, [(i, d) for i, d in every if not contact(i)]):
            figures.append(f"`{name}_offsets.png` (gap against t per offset)")
    dkt_lines, dkt_metrics, dkt_wall = uhlmann.section_and_metrics()
    lines += dkt_lines
    summ_metrics += dkt_metrics
    summ_wall += dkt_wall
    if dkt_lines:
        figures.append("`uhlmann_comparison.png` (against Uhlmann 2005 and Koblitz et al. 2017)")
    lines += calibration_section()
    summ_metrics += calibration_metrics()
    lines += ["Figures: " + ", ".join(figures) + "."]
    with open(os.path.join(HERE, "RESULTS.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    if summ_metrics:
        summary.write_summary(os.path.join(HERE, "summary.json"), "ddd", summ_metrics,
                              precision="float64", device="cpu (2 cores)",
                              wall_seconds=summ_wall)
    print("\n".join(lines))


if __name__ == "__main__":
    main()
