"""Figures, RESULTS.md and summary.json for the SDD experiment (reads results/ written by run.py)."""

from __future__ import annotations

import glob
import json
import os
import subprocess

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from run import TABLE1  # noqa: E402

from jsph import reference_data, summary  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))  # the repository
RES = os.path.join(HERE, "results")
EARLIER_DIR = os.path.join(RES, "earlier")  # paper-scheme runs of earlier code, since rerun
COMP = os.path.join(RES, "component")  # session-1 runs: per-component viscous form (see below)
PAPER_PROD = "d/dp = 18, 62230 particles"


def load(tag, where=RES):
    path = os.path.join(where, f"{tag}.json")
    if not os.path.exists(path):
        return None, None
    info = json.load(open(path))
    data = np.loadtxt(os.path.join(where, f"{tag}.csv"), delimiter=",", skiprows=1, ndmin=2)
    return info, data


IMPLICIT_18_3EABDA7 = "res18_whm_V100_implicit_3eabda7"  # the 1550 s run of 2026-12-21
RERUN_18 = "res18_whm_V100_implicit_3a01b14"  # a timing rerun of the d/dp 18 implicit run
RERUN_18_BOUNDED = "res18_whm_V100_implicit_b76190e"  # the same with the shift bounded
# earlier complete runs of the d/dp 18 implicit case, newest first (results/<tag><suffix>.*)
IMPLICIT_HISTORY = ("_b76190e", "_3eabda7", "_b26d4f4", "_jacobi_e78574f")
EXPLICIT_18_BEFORE = "res18_whm_V100_c4463c3"  # the paper scheme at d/dp 18 before 665a1e1
# when and beside what the d/dp 18 runs were made, by commit (their wall times depend on it)
RUN_CONDITIONS = {
    "c4463c3": " (2026-12-21; the machine otherwise idle but for 3 min of test files near the "
               "start, with hypervisor steal time of up to a third of the CPU at times, so an "
               "upper bound)",
    "64bbd9b": " (2026-12-22; the 2 cores otherwise idle)",
}
# what the stopped rerun was traced to (2026-12-22, probes to t = 5 in worktrees of each commit)
RERUN_18_NOTE = (
    "Traced: the same run passes t = 5 at 72952ae and stops at the same step at 665a1e1 (the "
    "rigid reduction about the volume-weighted centre) and at 3a01b14, there with the multigrid "
    "preconditioner as with the adaptive one; the body's path agrees with the 3eabda7 "
    "run to 4 digits up to then. By t = 4.09 two fluid particles below the disc have closed to "
    "0.11 dp, and the shift of eq (20), then unbounded in the paper's scheme (`shift_cap` acted in "
    "the midpoint scheme only), moves them 5 dp in the next step. A probe with that shift bounded as "
    "in the midpoint scheme (|dr| <= 0.05 r_av, patched in for the probe) ran past t = 8, and "
    "the code now bounds it there (below). The 1550 s run predates 665a1e1.")


def rerun_sentence(base_tag, rerun_tag, when, what, base_note=""):
    """A sentence on a rerun of results/<base_tag> kept as results/<rerun_tag>: its wall time and
    steps against the base run's (``base_note`` says which run that is), and the largest
    differences of the two trajectories (y, u_y; the rerun interpolated to the base run's
    times); '' when either is missing."""
    base, _ = load(base_tag)
    new, _ = load(rerun_tag)
    if base is None or new is None:
        return ""
    if new.get("stopped"):
        return (f" Rerun on {when} at {new['commit']} ({what}; results/{rerun_tag}.*): "
                f"**stopped after {new['steps']} written steps (t = {new['t_end']:.2f})**: "
                f"{new['stopped'].split('; the last good')[0]}.")
    if "uy30" not in new:
        return ""
    dy, du = trajectory_difference(base_tag, rerun_tag)
    return (f" Rerun on {when} at {new['commit']} ({what}; results/{rerun_tag}.*): "
            f"**{new['wall_seconds']:.0f} s**, {new['steps']} steps, against "
            f"{base['wall_seconds']:.0f} s and {base['steps']} steps{base_note} "
            f"({base['wall_seconds'] / new['wall_seconds']:.2f}x); "
            + ("the trajectories are identical to the 8 digits the CSV files keep"
               if dy == 0.0 and du == 0.0 else
               f"the trajectories agree to {dy:.1e} in y and {du:.1e} in u_y")
            + f", y(30) {new['y30']:.4f} and u_y(30) {new['uy30']:.5f}.")


def trajectory_difference(base_tag, other_tag):
    """Largest |y| and |u_y| differences of run results/<other_tag> from results/<base_tag>,
    the other interpolated to the base run's times (over the times both cover)."""
    _, bd = load(base_tag)
    _, nd = load(other_tag)
    t = bd[:, 0]
    keep = t <= min(t[-1], nd[-1, 0])
    dy = np.max(np.abs(np.interp(t[keep], nd[:, 0], nd[:, 2]) - bd[keep, 2]))
    du = np.max(np.abs(np.interp(t[keep], nd[:, 0], nd[:, 3]) - bd[keep, 3]))
    return float(dy), float(du)


def fastest_complete(tags):
    """The tag of the fastest run to t = 30 among results/<tag> (the first tag if none is)."""
    done = [(load(t)[0], t) for t in tags]
    done = [(r["wall_seconds"], t) for r, t in done if r is not None and "uy30" in r]
    return min(done)[1] if done else tags[0]


def target_sentence(tag):
    """Issue 15's d/dp 18 wall-time target (900 s) against the complete run results/<tag>."""
    run, _ = load(tag)
    if run is None or "uy30" not in run:
        return "Issue 15's target for the faster scheme at d/dp 18 is 15 min (900 s): not met."
    verdict = "met" if run["wall_seconds"] < 900.0 else "not met"
    kind = "implicit" if run.get("viscous_time") == "implicit" else "explicit"
    return (f"Issue 15's target for the faster scheme at d/dp 18, 15 min (900 s): {verdict} by "
            f"the {kind} run at {run['commit']} ({run['wall_seconds']:.0f} s, checkpoints and "
            "frames included).")


def midpoint_section():
    """The default scheme's SDD runs (results/res*_whm_V100_midpoint.*): rows and RESULTS lines."""
    rows = [json.load(open(p)) for p in glob.glob(os.path.join(RES, "res*_whm_V100_midpoint.json"))]
    rows = sorted((r for r in rows if "uy30" in r), key=lambda r: r["resolution"])
    if not rows:
        return [], []
    y_p, u_p = TABLE1[("whm", 100)]
    drop = 16.0 - 0.5
    lines = ["## Resolution study, the default scheme (WHM, V = 100)", "",
             "`Numerics()` since 2026-12-17: the midpoint step and extrapolated wall pressure "
             "(README, Numerical choices); `python experiments/sdd/run.py production --res R`. "
             "Values at t = 30 interpolated between the two nearest steps. Wall times: the 2 "
             "cores also ran the test suite or another experiment, so they are upper bounds.", "",
             "| d/dp | particles | steps to t=30 | wall s | y(30) | y error / drop | u_y(30) | "
             "u_y error | paper scheme u_y(30), same d/dp | max abs(u_y) | against Glowinski |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    u_g = reference_data.GLOWINSKI2001_SDD_PLATEAU_SPEED
    for r in rows:
        old, _ = load(f"res{r['resolution']:g}_whm_V100")
        _, d = load(r["tag"])
        r["max_speed"] = float(np.max(np.abs(d[:, 3])))
        wall = r.get("wall_seconds")
        lines.append(f"| {r['resolution']:g} | {r['n_particles']} | {r['steps']} | "
                     + (f"{wall:.0f}" if wall else "not timed") + " | "
                     f"{r['y30']:.4f} | {100 * (r['y30'] - y_p) / drop:+.1f} % | "
                     f"{r['uy30']:.4f} | {100 * (r['uy30'] - u_p) / abs(u_p):+.2f} % | "
                     + (f"{old['uy30']:.4f} |" if old and "uy30" in old else "not run |")
                     + f" {r['max_speed']:.4f} | {100 * (r['max_speed'] - u_g) / u_g:+.1f} % |")
    lines += ["", f"Glowinski et al. 2001 (finite elements, the same set-up): plateau settling "
              f"speed {u_g:.4f} sqrt(g d) = 5.57 cm/s, read off their curve as Hashemi et al. "
              "2012 plot it (Fig. 8; a third-party digitisation, good to about 1-2 %; source in "
              "`jsph/reference_data.py`); the disc reaches the bottom at t = 47.0-47.6."]
    if len(rows) == 3:
        hs = [1.0 / r["resolution"] for r in rows]
        for key, ref, what in (("uy30", u_p, "u_y(30)"), ("y30", y_p, "y(30)")):
            fit = summary.richardson(hs, [r[key] for r in rows])
            if fit is None:
                lines.append(f"\n{what}: the three values are {no_fit_reason([r[key] for r in rows])}, "
                             "so no observed order or extrapolation.")
            else:
                lines.append(f"\n{what}: observed order {fit['order']:.2f}, Richardson-"
                             f"extrapolated {fit['extrapolated']:.4f} (paper Table 1: {ref}, "
                             f"{100 * (fit['extrapolated'] - ref) / abs(ref):+.2f} %).")
    lines += ["", f"Paper Table 1 (d/dp 18): y(30) = {y_p}, u_y(30) = {u_p}.", ""]
    return rows, lines


def code_of(info):
    """The commit a run was made at (``commit`` in its JSON), or, for runs from before the field
    existed, 'before <commit that committed the result>'."""
    if info.get("commit"):
        return info["commit"]
    return EARLIER.get(info["tag"], "earlier")


# runs of the paper's scheme whose JSON predates the commit field: the commit that added them
EARLIER = {"res6_whm_V100": "before 40e6170", "res8_whm_V100": "before f91e9ae",
           "res11_whm_V100": "2a179ab"}


def solver_version(code, ref):
    """``ref`` where the solver of commit ``code`` is that of ``ref``: jsph/ identical apart from
    calibrate.py (the fit functions, which run_case does not use), by ``git diff``; else
    ``code`` (also for labels of runs from before the commit field)."""
    if code == ref:
        return ref
    try:
        same = subprocess.run(["git", "diff", "--quiet", ref, code, "--", "jsph",
                               ":!jsph/calibrate.py"], cwd=ROOT, capture_output=True)
    except OSError:
        return code
    return ref if same.returncode == 0 else code


def paper_scheme_fits(rows):
    """(the three finest runs of the paper's scheme made with one code version, {key: Richardson
    fit or None} for y30 and uy30), or ([], {}) when there are not three such runs (runs of
    different versions differ in more than the resolution)."""
    done = sorted((r for r in rows if "uy30" in r), key=lambda r: r["resolution"])
    dated = [r for r in done if r.get("commit")]
    ref = dated[-1]["commit"] if dated else None  # the finest run with a recorded commit
    by_code = {}
    for r in done:
        code = code_of(r)
        by_code.setdefault(solver_version(code, ref) if ref else code, []).append(r)
    same = max(by_code.values(), key=len, default=[])
    if len(same) < 3:
        return [], {}
    same = sorted(same, key=lambda r: r["resolution"])[-3:]
    hs = [1.0 / r["resolution"] for r in same]
    return same, {k: summary.richardson(hs, [r[k] for r in same]) for k in ("uy30", "y30")}


def no_fit_reason(values):
    """Why jsph.summary.richardson gave no fit for three values: not monotone, or monotone with
    an observed order outside its bracket (0.1-8)."""
    return ("monotone, but the observed order falls outside 0.1-8" if summary.monotone(values)
            else "not monotone")


ASYMPTOTIC_ORDER = 3.0  # above it an observed order is not that of a first/second-order scheme


def paper_scheme_convergence(rows, y_p, u_p, scheme="the paper's scheme"):
    """RESULTS lines: observed order and Richardson extrapolation of y(30) and u_y(30) from
    :func:`paper_scheme_fits` (``rows``: the runs of one scheme, named ``scheme``)."""
    same, fits = paper_scheme_fits(rows)
    if not same:
        return ["", f"Observed order: no three resolutions of {scheme} made with one code "
                "version yet (" + ", ".join(f"d/dp {r['resolution']:g} at {code_of(r)}"
                                             for r in rows if "uy30" in r) + ")."]
    out = [""]
    res = "/".join(f"{r['resolution']:g}" for r in same)
    codes = "code " + "/".join(code_of(r) for r in same) + " (one solver: plot.py solver_version)"
    for key, ref, what in (("uy30", u_p, "u_y(30)"), ("y30", y_p, "y(30)")):
        fit = fits[key]
        vals = [r[key] for r in same]
        at = ", ".join(f"{v:.4f}" for v in vals)
        if fit is None:
            out.append(f"{what} at d/dp {res} ({at}, {codes}): {no_fit_reason(vals)}, so no "
                       "observed order or extrapolation.")
        else:
            out.append(f"{what} at d/dp {res} ({at}, {codes}): observed order "
                       f"{fit['order']:.2f}, Richardson-extrapolated {fit['extrapolated']:.4f} "
                       f"(paper Table 1 at d/dp 18: {ref}; "
                       f"{100 * (fit['extrapolated'] - ref) / abs(ref):+.2f} %)"
                       + ("." if fit["order"] <= ASYMPTOTIC_ORDER else
                          f"; an order above {ASYMPTOTIC_ORDER:g}, more than a first- or "
                          "second-order scheme can give, says these resolutions are not in the "
                          "asymptotic range, so the extrapolated value is not a converged "
                          "estimate, and its agreement with Table 1 is no evidence of "
                          "convergence."))
    return out


def convergence_metrics(three, fits, scheme, src, **extra):
    """summary.json metrics of a three-resolution study (``three`` rows, coarse to fine, and
    their Richardson ``fits`` by key): per quantity a monotone-convergence criterion and, where
    it holds, the observed order (self-convergence) and the extrapolated value against Table 1."""
    y_p, u_p = TABLE1[("whm", 100)]
    fine = dict(resolution={"d_over_dp": three[-1]["resolution"]},
                n_particles=three[-1]["n_particles"],
                resolutions_d_over_dp=[r["resolution"] for r in three],
                n_particles_each=[r["n_particles"] for r in three], **extra)
    res = "/".join(f"{r['resolution']:g}" for r in three)
    out = []
    for key, ref, what in (("uy30", u_p, "u_y(t=30)"), ("y30", y_p, "y(t=30)")):
        fit = fits[key]
        vals = [r[key] for r in three]
        mono = summary.monotone(vals)
        out.append(summary.criterion(
            f"{what} converges monotonically, {scheme}, d/dp {res}",
            "successive differences of one sign (needed for an observed order and a "
            "Richardson extrapolation)", float(mono), mono, values=vals, **fine))
        if fit is None:
            continue
        out.append(summary.own_value(f"{what} observed order, {scheme}", fit["order"],
                                     "self-convergence", **fine))
        asym = fit["order"] <= ASYMPTOTIC_ORDER
        out.append(summary.criterion(
            f"{what} observed order in the asymptotic range, {scheme}",
            f"observed order at most {ASYMPTOTIC_ORDER:g} (a first/second-order scheme); "
            "otherwise the extrapolated value is not a converged estimate",
            fit["order"], asym, **fine))
        out.append(summary.relative_error(f"{what} Richardson-extrapolated, {scheme}",
                                          fit["extrapolated"], ref, src,
                                          observed_order=fit["order"],
                                          asymptotic_range=asym, **fine))
    return out


def paper_resolution_lines(rows, imp_rows):
    """RESULTS lines on the paper-scheme run at the paper's resolution (d/dp 18), against the
    implicit viscous step at the same resolution and Glowinski's plateau speed."""
    r18 = next((r for r in rows if r["resolution"] == 18.0 and "uy30" in r), None)
    i18 = next((r for r in imp_rows if r["resolution"] == 18.0 and "uy30" in r), None)
    if r18 is None:
        return ["", "The paper's explicit scheme at its resolution (d/dp = 18) has not been run."]
    _, d = load(r18["tag"])
    u_g = reference_data.GLOWINSKI2001_SDD_PLATEAU_SPEED
    top = float(np.max(np.abs(d[:, 3])))
    out = ["", f"d/dp = 18, the paper's resolution ({r18['n_particles']} particles with the walls; "
           "the paper counts 62230), with the paper's explicit scheme: `python "
           "experiments/sdd/run.py production --res 18 --scheme paper` (checkpointed every 100 "
           f"steps, `--resume`), run at {code_of(r18)}{RUN_CONDITIONS.get(code_of(r18), '')}: "
           f"{r18['steps']} steps (mean dt {r18['mean_dt']:.5f} from the step control of eq 18), "
           f"**{r18['wall_seconds']:.0f} s** on the 2 cores "
           f"({r18['wall_seconds'] / r18['steps']:.2f} s per step, checkpoints and frames "
           f"included). Largest settling speed {top:.4f}, {100 * (top - u_g) / u_g:+.2f} % from "
           f"Glowinski et al.'s plateau {u_g:.4f}."]
    old, _ = load(EXPLICIT_18_BEFORE)
    if old is not None and "uy30" in old:
        dy, du = trajectory_difference(EXPLICIT_18_BEFORE, r18["tag"])
        out[-1] += (f" The same run at {code_of(old)}{RUN_CONDITIONS.get(code_of(old), '')}, "
                    f"before the rigid-body fix 665a1e1 and the adaptive preconditioner (kept as "
                    f"results/{EXPLICIT_18_BEFORE}.*): {old['wall_seconds']:.0f} s in "
                    f"{old['steps']} steps ({old['wall_seconds'] / r18['wall_seconds']:.2f}x "
                    f"the time), y(30) {old['y30']:.4f} and u_y(30) {old['uy30']:.5f}; the two "
                    f"trajectories agree to {dy:.1e} in y and {du:.1e} in u_y.")
    if i18 is not None:
        _, di = load(i18["tag"])
        t = np.linspace(0.5, 30.0, 300)
        dy = np.abs(np.interp(t, d[:, 0], d[:, 2]) - np.interp(t, di[:, 0], di[:, 2]))
        du = np.abs(np.interp(t, d[:, 0], d[:, 3]) - np.interp(t, di[:, 0], di[:, 3]))
        out[-1] += (f" The implicit viscous step at the same resolution (below) took "
                    f"{i18['wall_seconds']:.0f} s in {i18['steps']} steps, "
                    f"{r18['wall_seconds'] / i18['wall_seconds']:.1f}x less; its trajectory lies "
                    f"within {dy.max():.4f} in y and {du.max():.4f} in u_y of the explicit one "
                    f"over t = 0.5-30 ({abs(r18['y30'] - i18['y30']):.4f} and "
                    f"{abs(r18['uy30'] - i18['uy30']):.4f} at t = 30). "
                    + target_sentence(min((r18, i18), key=lambda r: r["wall_seconds"])["tag"]))
    return out


def t30_metrics(label, r, uy_ref, y_ref, src, **common):
    """The u_y(30) and y(30) metrics of run ``r`` against Table 1's pair (relative errors, y
    also as a fraction of the drop height 15.5)."""
    return [summary.relative_error(f"u_y(t=30), {label}", r["uy30"], uy_ref, src, **common),
            summary.relative_error(f"y(t=30), {label}", r["y30"], y_ref, src,
                                   error_over_drop_height=abs(r["y30"] - y_ref) / (16.0 - 0.5),
                                   **common)]


def table1_paper_resolution():
    """The paper-scheme production runs at d/dp 18 for each V of Table 1 (results/
    res18_whm_V<V>.json, ``run.py production --res 18 --v V --scheme paper``): (rows, lines)."""
    rows = []
    for (interp, v), (yp, up) in sorted(TABLE1.items(), key=lambda kv: kv[0][1]):
        info, _ = load(f"res18_{interp}_V{v:g}")
        if info is not None and "uy30" in info and info.get("scheme", "paper") == "paper":
            rows.append((v, interp, info, yp, up))
    if not rows:
        return [], []
    drop = 16.0 - 0.5
    lines = ["## Table 1 at the paper's resolution (d/dp 18, the paper's scheme)", "",
             "`python experiments/sdd/run.py production --res 18 --v V --scheme paper`, one run per "
             "V (66878 particles with walls); wall s on the 2 cores, shared with one other run for "
             "the runs of 2026-12-21 other than V = 100, so upper bounds.", "",
             "| V | interp. | steps | wall s | y(30) | paper y | y error / drop | u_y(30) | paper u_y "
             "| u_y error | code |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for v, interp, r, yp, up in rows:
        lines.append(f"| {v:g} | {interp.upper()} | {r['steps']} | {r['wall_seconds']:.0f} | "
                     f"{r['y30']:.4f} | {yp} | {100 * (r['y30'] - yp) / drop:+.2f} % | "
                     f"{r['uy30']:.5f} | {up} | {100 * (r['uy30'] - up) / abs(up):+.2f} % | "
                     f"{code_of(r)} |")
    if len(rows) >= 2:
        errs = [abs(r["uy30"] - up) / abs(up) for _, _, r, _, up in rows]
        lines += ["", f"Largest |u_y(30)| difference from Table 1 at d/dp 18: {100 * max(errs):.2f} % "
                  f"(V = {rows[int(np.argmax(errs))][0]:g}); at d/dp 6 the batched sweeps above "
                  "differ by up to 5.4 % (paper scheme)."]
    return rows, lines + [""]


def bottom_arrival(d):
    """(index, t) of the first step after t = 1 with u_y >= 0 (the disc stopped by the bottom) in
    a run's CSV rows, or None."""
    t, u_y = d[:, 0], d[:, 3]
    up = np.flatnonzero((u_y >= 0) & (t > 1.0))
    return (int(up[0]), float(t[up[0]])) if up.size else None


def bottom_metrics():
    """summary.json metrics of the runs to the bottom (Glowinski et al. 2001 as reference)."""
    u_g = reference_data.GLOWINSKI2001_SDD_PLATEAU_SPEED
    t_g = reference_data.GLOWINSKI2001_SDD_BOTTOM_TIME
    src = reference_data.GLOWINSKI2001_SOURCE
    out = []
    for p in sorted(glob.glob(os.path.join(RES, "res*_bottom_*.json"))):
        r = json.load(open(p))
        _, d = load(r["tag"])
        common = dict(resolution={"d_over_dp": r["resolution"]}, n_particles=r["n_particles"],
                      wall_repulsion=r["wall_repulsion"], t_end=float(d[-1, 0]),
                      scheme="default (midpoint, extrapolated walls, wall reflection)")
        out.append(summary.relative_error(
            f"largest settling speed on the way to the bottom, d/dp={r['resolution']:g}",
            float(np.max(np.abs(d[:, 3]))), u_g, src, **common))
        arr = bottom_arrival(d)
        if arr is not None:
            out.append(summary.criterion(
                f"arrival at the bottom (u_y first >= 0), d/dp={r['resolution']:g}",
                f"within Glowinski et al.'s {t_g[0]:.1f}-{t_g[1]:.1f}", arr[1],
                bool(t_g[0] <= arr[1] <= t_g[1]), reference=src, **common))
        end = abs(float(d[-1, 3]))
        out.append(summary.criterion(
            f"at rest on the bottom at the end, d/dp={r['resolution']:g}",
            "|u_y| below 0.01 at the last step and no particle left the domain", end,
            bool(end < 0.01 and not r.get("stopped")), **common))
    return out


def bottom_section():
    """The runs to the bottom wall with the body-wall contact force (run.py bottom)."""
    rows = [json.load(open(p)) for p in sorted(glob.glob(os.path.join(RES, "res*_bottom_*.json")))]
    if not rows:
        return []
    u_g = reference_data.GLOWINSKI2001_SDD_PLATEAU_SPEED
    t_g = reference_data.GLOWINSKI2001_SDD_BOTTOM_TIME
    lines = ["## To the bottom wall (body-wall contact, default scheme)", "",
             "`python experiments/sdd/run.py bottom --res 6 --cw 100` (and `--res 8`), then the same "
             "with `--resume --t-end 60`: the same case to t = 60 with "
             "the body-wall contact force (`wall_repulsion` c_w). Against Glowinski et al. 2001 "
             f"({reference_data.GLOWINSKI2001_SOURCE}): plateau speed {u_g:.4f}, bottom reached at "
             f"t = {t_g[0]:.1f}-{t_g[1]:.1f}.", "",
             "| d/dp | c_w | particles | last step t | arrival t (u_y first >= 0) | y - r at "
             "arrival (d / dp) | largest u_y after arrival (rebound) | y - r, u_y at the end | "
             "max abs(u_y) | against Glowinski | stopped |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    for r in rows:
        _, d = load(r["tag"])
        t, gap, u_y = d[:, 0], d[:, 2] - 0.5, d[:, 3]
        vmax = float(np.max(np.abs(u_y)))
        arr = bottom_arrival(d)
        if arr is not None:
            k = arr[0]
            arrival = (f"{t[k]:.2f} | {gap[k]:.3f} / {gap[k] * r['resolution']:.2f} | "
                       f"{np.max(u_y[k:]):+.3f}")
        else:
            arrival = "not reached | - | -"
        lines.append(f"| {r['resolution']:g} | {r['wall_repulsion']:g} | {r['n_particles']} | "
                     f"{t[-1]:.2f} | {arrival} | {gap[-1]:.3f}, {u_y[-1]:+.3f} | {vmax:.4f} | "
                     f"{100 * (vmax - u_g) / u_g:+.1f} % | {r.get('stopped') or 'no'} |")
        lab = f"d/dp {r['resolution']:g}, c_w {r['wall_repulsion']:g}"
        ax[0].plot(d[:, 0], d[:, 2] - 0.5, label=lab)
        ax[1].plot(d[:, 0], d[:, 3], label=lab)
    ax[1].axhline(-u_g, color="k", ls="--", lw=1, label="Glowinski et al. 2001 plateau")
    for a in ax:
        a.axvspan(t_g[0], t_g[1], color="0.8", label="Glowinski: at the bottom")
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    ax[0].set(xlabel="t", ylabel="gap to the bottom (y - r) / d")
    ax[1].set(xlabel="t", ylabel="u_y")
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "sdd_bottom.png"), dpi=110)
    plt.close(fig)
    lines += ["", "Before the wall reflection (`Numerics.wall_reflection`, 2026-12-18) the d/dp 6 "
              "run stopped at t = 48.05 when a particle left the domain: a fluid particle under "
              "the disc, squeezed between it and the bottom, crept 0.09 to 0.48 dp into the wall "
              "over 0.7 time units and then past the escape line (seen in a rerun at c2614e8, "
              "without the reflection, frames every step: it stopped at t = 48.65). With the "
              "reflection the squeezed row is put back and no particle leaves; the disc arrives "
              "(u_y first >= 0) and rebounds off the contact force (an elastic repulsion of the "
              "eq-27 kind, with no damping of its own; a real disc at this Re is stopped by the "
              "lubrication film, which one or two particle rows cannot resolve); the fluid damps "
              "the rebounds, and by t = 60 (`--resume --t-end 60`) the disc rests about one "
              "spacing above the wall. The reflection keeps acting under the resting disc "
              "(from the runs' warnings: d/dp 6: 10 crossings put back in 6 steps at t = "
              "47.9-48.6, then 36 in 36 steps at t = 55.2-60.1; d/dp 8: 61 in 32 steps at "
              "t = 48.3-49.8, 380 in 148 steps at t = 51.5-60.0). Runs at 2357115 (wall time to t = 60: "
              "550 s at d/dp 6, 1296 s at d/dp 8, on the 2 cores shared with the test suite and "
              "with each other). ![bottom](sdd_bottom.png)", ""]
    return lines


def main():
    lines = ["# SDD: single disc descent (paper section 3.1, Table 1)", ""]
    lines += ["Box 8 x 24 (units of d), disc from rest at (4, 16), Rep = 39.1, D = 1.25, walls on all "
              "sides; float64 on the 2-core CPU; settings of `jsph.config.Numerics` (h = 1.33 dp, "
              "gamma = 0.25, zeta = 0.05, density = phase, viscous_dt = fluid) unless stated. "
              f"Paper values: Table 1 ({PAPER_PROD}). Reproduce: `python experiments/sdd/run.py all`"
              " then `python experiments/sdd/plot.py`.", ""]
    # the default scheme (midpoint step, extrapolated walls): resolution study and observed order
    mid_rows, mid_lines = midpoint_section()
    lines += mid_lines
    # resolution study
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    rows = []
    for tag in sorted(glob.glob(os.path.join(RES, "res*_whm_V100.json")),
                      key=lambda p: json.load(open(p))["resolution"]):
        tag = os.path.basename(tag)[:-5]
        info, d = load(tag)
        lab = f"d/dp = {info['resolution']:g} (N = {info['n_particles']})"
        ax[0].plot(d[:, 0], d[:, 2], label=lab)
        ax[1].plot(d[:, 0], d[:, 3], label=lab)
        rows.append(info)
    # the same with the implicit (Crank-Nicolson) viscous step, beyond the paper
    imp_rows = []
    for tag in sorted(glob.glob(os.path.join(RES, "res*_whm_V100_implicit.json")),
                      key=lambda p: json.load(open(p))["resolution"]):
        info, d = load(os.path.basename(tag)[:-5])
        lab = f"d/dp = {info['resolution']:g}, implicit viscous (N = {info['n_particles']})"
        ax[0].plot(d[:, 0], d[:, 2], "--", label=lab)
        ax[1].plot(d[:, 0], d[:, 3], "--", label=lab)
        imp_rows.append(info)
    for info in mid_rows:
        _, d = load(info["tag"])
        lab = f"d/dp = {info['resolution']:g}, default midpoint scheme (N = {info['n_particles']})"
        ax[0].plot(d[:, 0], d[:, 2], ":", lw=2, label=lab)
        ax[1].plot(d[:, 0], d[:, 3], ":", lw=2, label=lab)
    y_p, u_p = TABLE1[("whm", 100)]
    ax[0].plot([30], [y_p], "k*", ms=12, label="paper Table 1 (t = 30)")
    ax[1].plot([30], [u_p], "k*", ms=12, label="paper Table 1 (t = 30)")
    ax[0].set(xlabel="t", ylabel="y")
    ax[1].set(xlabel="t", ylabel="u_y")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "sdd_resolution.png"), dpi=120)
    plt.close(fig)
    lines += ["## Resolution study, the paper's scheme (WHM, V = 100)", "",
              "`jsph.config.paper_numerics()` (first-order step, zero-gradient walls, as in the "
              "paper; `run.py production --res R --scheme paper`). Wall times: the runs at "
              "64bbd9b were made on 2026-12-22 one after the other, the 2 cores otherwise idle "
              "but for a few seconds of plotting at nice 19.", "",
              "| d/dp | particles | steps to t=30 | wall s | y(30) | paper y | y error / drop | "
              "u_y(30) | paper u_y | u_y error | code |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    drop = 16.0 - 0.5
    for r in rows:
        if "uy30" not in r:
            continue
        lines.append(f"| {r['resolution']:g} | {r['n_particles']} | {r['steps']} | "
                     f"{r['wall_seconds']:.0f} | {r['y30']:.4f} | {y_p} | "
                     f"{100 * (r['y30'] - y_p) / drop:+.2f} % | {r['uy30']:.4f} | {u_p} | "
                     f"{100 * (r['uy30'] - u_p) / abs(u_p):+.2f} % | {code_of(r)} |")
    earlier = [json.load(open(p)) for p in sorted(glob.glob(os.path.join(EARLIER_DIR, "*.json")))]
    if earlier:
        lines += ["", "The same runs made with earlier code versions (results/earlier/, replaced "
                  "above by reruns with the code of the d/dp 18 run): " + "; ".join(
                      f"d/dp {r['resolution']:g} ({code_of(r)}): {r['steps']} steps, y(30) "
                      f"{r['y30']:.4f}, u_y(30) {r['uy30']:.4f}"
                      for r in sorted(earlier, key=lambda r: r["resolution"])) + "."]
        now = {r["resolution"]: r for r in rows if "uy30" in r}
        pairs = [(e, now[e["resolution"]]) for e in earlier if e["resolution"] in now]
        if pairs:
            du = max(abs(e["uy30"] - n["uy30"]) for e, n in pairs)
            dy = max(abs(e["y30"] - n["y30"]) for e, n in pairs)
            spread = max(n["uy30"] for _, n in pairs) - min(n["uy30"] for _, n in pairs)
            lines[-1] += (f" The reruns reproduce them to {du:.1e} in u_y(30) "
                          f"({100 * du / abs(u_p):.2f} % of Table 1's) and {dy:.1e} in y(30), "
                          "the effect of the solver changes between the versions; the spread of "
                          f"u_y(30) over these resolutions is {spread:.1e}.")
    lines += paper_scheme_convergence(rows, y_p, u_p)
    old_rows = [json.load(open(p)) for p in sorted(glob.glob(os.path.join(COMP, "res*_whm_V100.json")))]
    if old_rows:
        lines += ["", "Same runs with the session-1 viscous operator (eq 15 per component on every "
                  "pair, `viscous_form=component, rigid_pairs=include`, the plain eq-18 viscous "
                  "limit), kept in `results/component/`:", "",
                  "| d/dp | steps | y(30) | u_y(30) | u_y error |", "|---|---|---|---|---|"]
        for r in old_rows:
            if "uy30" in r:
                lines.append(f"| {r['resolution']:g} | {r['steps']} | {r['y30']:.4f} | "
                             f"{r['uy30']:.4f} | {100 * (r['uy30'] - u_p) / abs(u_p):+.1f} % |")
        lines += ["", "The default (hybrid) form changes u_y(30) by up to 2.7 % at these resolutions "
                  "and takes 1.5-2x the steps (its viscous limit near the body is 3x stricter, "
                  "experiments/sdr/NOTES.md); the effect of the operator and that of the smaller "
                  "step were not separated. The wall times were measured while the 2 cores ran "
                  "other jobs as well (2 to 5 at a time), so they are upper bounds."]
    lines += paper_resolution_lines(rows, imp_rows)
    if imp_rows:
        lines += ["", "### Implicit viscous step (`viscous_time=implicit`, beyond the paper)", "",
                  "Crank-Nicolson viscous predictor (README, Numerical choices): the viscous limit "
                  "leaves eq (18), so the step follows the advective (CFL) and force limits and "
                  "the step count grows only as d/dp. `python experiments/sdd/run.py implicit` "
                  "(d/dp 6, 8, 11) and `python experiments/sdd/run.py production --res 18 "
                  "--viscous-time implicit [--resume]`. The rows are the runs at 64bbd9b "
                  "(2026-12-22, one after the other, the 2 cores otherwise idle but for a few "
                  "seconds of plotting at nice 19). History of the d/dp 18 run: at b26d4f4 on "
                  "2026-12-18 (the "
                  "multigrid-preconditioned PPE, `cg_precond=auto`, and the row-layout pair sums; "
                  "for about 20 of its 50 min the 2 cores also ran 3-D notebook runs and test "
                  "files): 3030 s against 8527 s for the same run at e78574f on 2026-12-16 "
                  "(Jacobi CG, 12 min of it paused for the peer benchmark; "
                  "results/res18_whm_V100_implicit_jacobi_e78574f.*), 2.8x; the two "
                  "trajectories agree to 1.0e-3 in y and 3.3e-4 in u_y at every step (both "
                  "solves stop at cg_tol = 1e-6) and take the same 508 steps. Rerun on "
                  "2026-12-21 at 3eabda7 (the pair sums as row-axis contractions, the wall "
                  "average on the wall rows; the 2 cores otherwise idle): **1550 s**, 508 steps, "
                  "against 3030 s (1.95x; the b26d4f4 run is kept as "
                  "results/res18_whm_V100_implicit_b26d4f4.*); the two trajectories agree to "
                  "1.0e-3 in y and 2.8e-4 in u_y at every step, y(30) 7.0127 against 7.0135 and "
                  "u_y(30) -0.35280 against -0.35281."
                  + rerun_sentence(IMPLICIT_18_3EABDA7, RERUN_18, "2026-12-22",
                                   "the adaptive preconditioner and the row sums as contractions "
                                   "with ones; the 2 cores otherwise idle")
                  + " " + RERUN_18_NOTE
                  + rerun_sentence(IMPLICIT_18_3EABDA7, RERUN_18_BOUNDED, "2026-12-22",
                                   "with the shift of eq (20) bounded by shift_cap = 0.05 r_av "
                                   "in this scheme too, jsph.step.shift_bound; the adaptive "
                                   "preconditioner; the 2 cores otherwise idle")
                  + " The code before the adaptive preconditioner ran the 80k channel about 1.4x "
                  "faster on 2026-12-22 than on 2026-12-21 (README, Speed), so part of that "
                  "ratio is the machine, not the code."
                  + rerun_sentence(RERUN_18_BOUNDED, "res18_whm_V100_implicit", "2026-12-22",
                                   "the code of the explicit d/dp 18 rerun above and of the "
                                   "d/dp 6, 8, 11 rows; its solver changes since b76190e (the "
                                   "Jacobi branch calling jacobi_preconditioner, the diagnostic "
                                   "count under lax.cond) leave the trajectory as it was, so "
                                   "the difference in wall time is the machine's; the 2 cores "
                                   "otherwise idle",
                                   base_note=" of the b76190e run")
                  + " " + target_sentence(fastest_complete(
                      ["res18_whm_V100_implicit", RERUN_18_BOUNDED])), "",
                  "| d/dp | particles | steps to t=30 | wall s | y(30) | paper y | y error / drop "
                  "| u_y(30) | paper u_y | u_y error | explicit u_y(30), same d/dp |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        expl = {r["resolution"]: r for r in rows if "uy30" in r}
        for r in imp_rows:
            if "uy30" not in r:
                continue
            e = expl.get(r["resolution"])
            before = [(sfx[1:].replace("_", " "), load(f"{r['tag']}{sfx}")[0])
                      for sfx in IMPLICIT_HISTORY]  # label: the suffix, e.g. 'jacobi e78574f'
            before = [(lab, b) for lab, b in before if b is not None and "uy30" in b]
            wall = f"{r['wall_seconds']:.0f}" + (" (" + "; ".join(
                f"{lab}: {b['wall_seconds']:.0f}" for lab, b in before) + ")" if before else "")
            lines.append(f"| {r['resolution']:g} | {r['n_particles']} | {r['steps']} | "
                         f"{wall} | {r['y30']:.4f} | {y_p} | "
                         f"{100 * (r['y30'] - y_p) / drop:+.2f} % | {r['uy30']:.4f} | {u_p} | "
                         f"{100 * (r['uy30'] - u_p) / abs(u_p):+.2f} % | "
                         + (f"{e['uy30']:.4f} |" if e else "not run |"))
        lines += paper_scheme_convergence(imp_rows, y_p, u_p, "the implicit viscous step")
    lines += ["", "![resolution](sdd_resolution.png)", ""]
    lines += bottom_section()
    # table 1 with the default (hybrid) operator, as one batched sweep per scheme (table1_sweep.py)
    sweeps = []
    for tag in ("", "_midpoint"):
        sw_path = os.path.join(RES, f"table1_sweep_res6{tag}.json")
        if os.path.exists(sw_path):
            sw = json.load(open(sw_path))
            sw.setdefault("scheme", "paper")  # files without the field predate the midpoint default
            sweeps.append(sw)
    if sweeps:
        lines += ["## Table 1: viscosity ratio, one batched sweep per scheme (default hybrid operator)",
                  "", "`python experiments/sdd/table1_sweep.py [--scheme paper]` runs `jsph sweep "
                  "sdd --param V=...`: the members advanced as one `vmap`-batched computation with "
                  "one common eq-18 time step, written to one `sweep.h5` with a batch axis. y error "
                  "is relative to the drop height 15.5 (start at 16, radius 0.5); paper = Table 1 "
                  "(d/dp 18).", ""]
        for sweep in sweeps:
            m = sweep["members"]
            lines.append(f"- {sweep['scheme']}: `jsph {sweep['command']}`, {len(m)} members of "
                         f"{sweep['n_particles_per_member']} particles, status "
                         f"{sweep['status']!r}, wall {sweep['wall_seconds']:.0f} s (2 cores shared "
                         "with other jobs).")
        lines += ["", "| scheme | V | d/dp | steps | y(30) ours | y paper | y error / drop | "
                  "u_y(30) ours | u_y paper | u_y diff |", "|---|---|---|---|---|---|---|---|---|---|"]
        for sweep in sweeps:
            for r in sweep["members"]:
                lines.append(f"| {sweep['scheme']} | {r['V']:g} | {sweep['resolution']:g} | "
                             f"{r['steps']} | {r['y30']:.4f} | {r['y30_paper']} | "
                             f"{100 * r['y30_error_over_drop']:+.1f} % | {r['uy30']:.4f} | "
                             f"{r['uy30_paper']} | {100 * r['uy30_rel_error']:+.1f} % |")
        for sweep in sweeps:
            m = sweep["members"]
            errs = [abs(r["uy30_rel_error"]) for r in m if r["uy30_rel_error"] is not None]
            single = [r for r in m if r.get("uy30_single_run") is not None]
            if single:
                lines += ["", f"{sweep['scheme']}: against the separate single run of the same "
                          "member (own time step): " +
                          ", ".join(f"V = {r['V']:g}: u_y {r['uy30']:.5f} vs "
                                    f"{r['uy30_single_run']:.5f}" for r in single) + "."]
            lines += ["", f"{sweep['scheme']}: largest |u_y| difference from Table 1: "
                      f"{100 * max(errs):.1f} % (V = {m[int(np.argmax(errs))]['V']:g}); mean "
                      f"{100 * np.mean(errs):.1f} %."]
        lines.append("")
    t18_rows, t18_lines = table1_paper_resolution()
    lines += t18_lines
    # table 1 (session-1 operator; not rerun with the hybrid form)
    tab = []
    for (interp, v), (yp, up) in TABLE1.items():
        cands = glob.glob(os.path.join(COMP, f"table_res*_{interp}_V{v}.json"))
        if interp == "whm" and v == 100:
            cands += glob.glob(os.path.join(COMP, "res6_whm_V100.json"))
        for c in cands:
            info = json.load(open(c))
            if "uy30" in info:
                tab.append((interp, v, info, yp, up))
    if tab:
        lines += ["## Table 1: viscosity ratio and interpolation (session-1 operator)", "",
                  "Measured in session 1 with `viscous_form=component, rigid_pairs=include` "
                  "(`results/component/`); not rerun with the default hybrid form.", "",
                  "| V | interp. | d/dp | y(30) ours | y paper | u_y(30) ours | u_y paper | "
                  "u_y diff |", "|---|---|---|---|---|---|---|---|"]
        for interp, v, info, yp, up in sorted(tab, key=lambda x: (x[0] != "whm", x[1])):
            lines.append(f"| {v} | {interp.upper()} | {info['resolution']:g} | {info['y30']:.4f} | "
                         f"{yp} | {info['uy30']:.4f} | {up} | "
                         f"{100 * (info['uy30'] - up) / abs(up):+.1f} % |")
        fig, ax = plt.subplots(figsize=(6, 4))
        whm = sorted([(v, i["uy30"]) for it, v, i, _, _ in tab if it == "whm"])
        if whm:
            res_s1 = sorted({i["resolution"] for it, _, i, _, _ in tab if it == "whm"})
            ax.semilogx(*zip(*whm), "o-", label="ours WHM, session-1 operator, d/dp "
                        + "/".join(f"{r:g}" for r in res_s1))
        for sweep, mark in zip(sweeps, ("D-", "P-")):
            ax.semilogx([r["V"] for r in sweep["members"]], [r["uy30"] for r in sweep["members"]],
                        mark, label=f"ours WHM, hybrid, {sweep['scheme']} scheme, d/dp "
                        f"{sweep['resolution']:g} (batched sweep)")
        pv = sorted([(v, u) for (it, v), (_, u) in TABLE1.items() if it == "whm"])
        ax.semilogx(*zip(*pv), "ks--", label="paper WHM")
        if t18_rows:
            ax.semilogx([v for v, it, *_ in t18_rows if it == "whm"],
                        [r["uy30"] for v, it, r, *_ in t18_rows if it == "whm"], "g*", ms=11,
                        label="ours WHM, hybrid, paper scheme, d/dp 18 (single runs)")
        for it, v, i, _, up in tab:
            if it == "wam":
                ax.plot([v], [i["uy30"]], "r^", label="ours WAM")
                ax.plot([v], [up], "kv", label="paper WAM")
        ax.set(xlabel="V", ylabel="u_y(t = 30)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(HERE, "sdd_table1.png"), dpi=120)
        plt.close(fig)
        lines += ["", "![table1](sdd_table1.png)", ""]
    # viscous time step
    dts = [load(f"dt_{m}_res6", COMP) for m in ("fluid", "all")]
    if all(i is not None for i, _ in dts):
        (fi, fd), (ai, ad) = dts
        tt = min(fd[-1, 0], ad[-1, 0])
        uf, ua = np.interp(tt, fd[:, 0], fd[:, 3]), np.interp(tt, ad[:, 0], ad[:, 3])
        lines += ["## Viscous time-step limit (eq 18) inside the solid (session-1 operator)", "",
                  "| viscous_dt | steps to t = 3 | mean dt | wall s | u_y(3) |", "|---|---|---|---|---|",
                  f"| fluid | {fi['steps']} | {fi['mean_dt']:.3g} | {fi['wall_seconds']:.0f} | {uf:.4f} |",
                  f"| all | {ai['steps']} | {ai['mean_dt']:.3g} | {ai['wall_seconds']:.0f} | {ua:.4f} |",
                  "", f"Relative difference of u_y at t = {tt:.2f}: {100 * abs(uf - ua) / abs(ua):.2f} %.", ""]
        si, sd = load("dt_fluid_small_res6", COMP)
        if si is not None:
            us = np.interp(tt, sd[:, 0], sd[:, 3])
            lines += [f"Control: `viscous_dt=fluid` with `dt_max=0.006` (the step of `all`): "
                      f"{si['steps']} steps, u_y(3) = {us:.4f}, {100 * abs(us - ua) / abs(ua):.2f} % from "
                      "`all`. The difference between the first two rows is therefore the size of the "
                      "time step in the start-up transient, not an instability of the solid.", ""]
    ex, _ = load("res6_whm_V100_exact_inertia")
    base6 = next((r for r in rows if r["resolution"] == 6.0 and "uy30" in r), None)
    if ex and "uy30" in ex and base6:
        lines += ["## Exact body volume and inertia (`body_inertia=exact`, d/dp 6)", "",
                  "`python experiments/sdd/run.py exact_inertia --res 6`: the disc's particle "
                  "volume is 4.8 % above pi r^2 at d/dp 6 (moment +2.2 %); with "
                  "`body_inertia=exact` the force-driven change of its velocity is rescaled to "
                  "the exact area and moment (README, numerical choices).", "",
                  "| d/dp 6, paper scheme | y(30) | u_y(30) | u_y vs Table 1 | steps | wall s |",
                  "|---|---|---|---|---|---|"]
        for lab, r in (("particle volume (paper)", base6), ("exact volume and inertia", ex)):
            lines.append(f"| {lab} | {r['y30']:.4f} | {r['uy30']:.4f} | "
                         f"{100 * (r['uy30'] - u_p) / abs(u_p):+.2f} % | {r['steps']} | "
                         f"{r['wall_seconds']:.0f} |")
        lines += [f"| paper Table 1 (d/dp 18) | {y_p} | {u_p} | | | |", "",
                  "(negative: faster than the paper.) The rescaling moves u_y(30) away from "
                  "Table 1, not towards it, so the particle volume is not what makes d/dp 6 "
                  "settle fast, and `particles` stays the default. A likely reason: the "
                  "rescaled body velocity no longer matches the divergence-free field the "
                  "projection made, and the next pressure solve pushes part of the change "
                  "back; a consistent version would scale the solid density inside the "
                  "projection (not done). Wall times: the two runs are from different sessions "
                  "and loads.", ""]
    pj = os.path.join(RES, "res8_precision.json")
    prec = json.load(open(pj)) if os.path.exists(pj) else None
    if prec:
        lines += ["## float32 against float64 (d/dp 8)", "",
                  "`python experiments/sdd/precision.py --res 8`: the same run "
                  "(`jsph run sdd --set resolution=8 --set count_cg=true`) in each precision; "
                  "CG preconditioned by the aggregation multigrid (auto from 12k particles); "
                  "wall times shared the cores with other jobs.", "",
                  "| precision | particles | steps | y(30) | u_y(30) | CG its / step (mean, max) | "
                  "largest CG residual |", "|---|---|---|---|---|---|---|"]
        for k in ("float64", "float32"):
            r = prec["runs"][k]
            lines.append(f"| {k} | {r['n_particles']} | {r['steps']} | {r['y30']:.5f} | "
                         f"{r['uy30']:.5f} | {r['cg_iterations_mean']:.2f}, "
                         f"{r['cg_iterations_max']} | {r['cg_residual_max']:.2g} |")
        lines += ["", f"float32 against float64: u_y(30) {100 * prec['uy30_float32_vs_float64']:+.3f} %"
                  f", y(30) {100 * prec['y30_float32_vs_float64']:+.3f} %, CG iterations "
                  f"{prec['cg_iterations_ratio']:.3f}x (issue 15 targets: within 0.3 %, at most "
                  "1.3x).", ""]
    lines += open(os.path.join(HERE, "NOTES.md")).read().splitlines() if os.path.exists(
        os.path.join(HERE, "NOTES.md")) else []
    with open(os.path.join(HERE, "RESULTS.md"), "w") as fh:
        fh.write("\n".join(lines) + "\n")
    metrics, wall = [], 0.0
    src = f"paper Table 1 (WHM, V = 100, {PAPER_PROD}, explicit scheme)"
    for r, scheme in [(r, "explicit viscous step (paper)") for r in rows] + [
            (r, "implicit Crank-Nicolson viscous step (beyond the paper)") for r in imp_rows]:
        if "uy30" not in r:
            continue
        common = dict(resolution={"d_over_dp": r["resolution"]}, n_particles=r["n_particles"],
                      scheme=scheme, wall_seconds=r["wall_seconds"])
        metrics += t30_metrics(f"d/dp={r['resolution']:g}, {scheme.split(' (')[0]}", r, u_p,
                               y_p, src, **common)
        wall += r["wall_seconds"]
    for mid in mid_rows:
        common = dict(resolution={"d_over_dp": mid["resolution"]}, n_particles=mid["n_particles"],
                      scheme="default: midpoint time scheme, extrapolated wall pressure (beyond "
                             "the paper)", wall_seconds=mid.get("wall_seconds"))
        label = f"d/dp={mid['resolution']:g}, midpoint, extrapolated walls"
        metrics += t30_metrics(label, mid, u_p, y_p, src, **common)
        metrics.append(summary.relative_error(
            f"largest settling speed to t=30, {label}", mid["max_speed"],
            reference_data.GLOWINSKI2001_SDD_PLATEAU_SPEED,
            reference_data.GLOWINSKI2001_SOURCE + ": plateau speed 5.57 cm/s", **common))
    same, fits = paper_scheme_fits(rows)
    if same:
        metrics += convergence_metrics(same, fits, "paper scheme", src, code=code_of(same[-1]))
    same, fits = paper_scheme_fits(imp_rows)
    if same:
        metrics += convergence_metrics(same, fits, "implicit viscous step", src,
                                       code=code_of(same[-1]))
    if len(mid_rows) == 3:
        hs = [1.0 / r["resolution"] for r in mid_rows]
        mid_fits = {k: summary.richardson(hs, [r[k] for r in mid_rows]) for k in ("uy30", "y30")}
        metrics += convergence_metrics(mid_rows, mid_fits, "midpoint scheme", src)
    for sw in sweeps:  # Table 1 sweeps (table1_sweep.py, loaded above), one member per V
        scheme = sw["scheme"]
        for m in sw["members"]:
            common = dict(resolution={"d_over_dp": sw["resolution"]},
                          n_particles=sw["n_particles_per_member"], scheme=f"{scheme} scheme",
                          batched_sweep=True, common_time_steps=m["steps"])
            src_v = f"paper Table 1 (WHM, V = {m['V']:g}, d/dp 18, explicit scheme)"
            label = f"V={m['V']:g}, d/dp={sw['resolution']:g}, {scheme} scheme, batched sweep"
            metrics += t30_metrics(label, m, m["uy30_paper"], m["y30_paper"], src_v, **common)
    for v, interp, r, yp, up in t18_rows:
        if v == 100 and interp == "whm":
            continue  # the V = 100 run is in the resolution study's metrics above
        common = dict(resolution={"d_over_dp": r["resolution"]}, n_particles=r["n_particles"],
                      scheme="explicit viscous step (paper)", wall_seconds=r["wall_seconds"])
        src_v = f"paper Table 1 ({interp.upper()}, V = {v:g}, {PAPER_PROD}, explicit scheme)"
        label = f"V={v:g}, d/dp={r['resolution']:g}, explicit viscous step"
        metrics += t30_metrics(label, r, up, yp, src_v, **common)
        wall += r["wall_seconds"]
    if ex and "uy30" in ex:
        common = dict(resolution={"d_over_dp": ex["resolution"]}, n_particles=ex["n_particles"],
                      scheme="paper scheme, body_inertia=exact (beyond the paper)",
                      wall_seconds=ex["wall_seconds"])
        metrics += t30_metrics("d/dp=6, exact body volume and inertia", ex, u_p, y_p, src,
                               **common)
    if prec:
        r32 = prec["runs"]["float32"]
        common = dict(resolution={"d_over_dp": prec["resolution_d_over_dp"]},
                      n_particles=r32["n_particles"], precision_compared="float32 vs float64")
        du = abs(prec["uy30_float32_vs_float64"])
        metrics.append(summary.criterion("float32 u_y(t=30) against float64",
                                         "|u_y32 / u_y64 - 1| below 0.003 (issue 15)", du,
                                         bool(du < 3e-3), **common))
        ratio = prec["cg_iterations_ratio"]
        metrics.append(summary.criterion("float32 CG iterations against float64",
                                         "mean iterations per step at most 1.3x (issue 15)",
                                         ratio, bool(ratio <= 1.3), **common))
    metrics += bottom_metrics()
    if metrics:
        summary.write_summary(os.path.join(HERE, "summary.json"), "sdd", metrics,
                              precision="float64", device="cpu (2 cores)", wall_seconds=wall)


if __name__ == "__main__":
    main()
