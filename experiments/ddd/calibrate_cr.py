"""Calibrate the repulsion coefficient c_r (eq 27) of DDD1/DDD2 so that the closest approach of the
two discs is one particle spacing (what the paper's Table 2 sweep chose by hand), with
``jsph.calibrate.calibrate_repulsion`` (Newton in log c_r, slope from forward-mode AD through the
whole window: the CG solves, the rigid-body reductions and eq 27).

Window: the approach up to ``--t-start`` does not depend on c_r (no pair of eq 27 is active while
the solid particles of the two discs are farther apart than 2h, checked below at the start, where
the gap is also the smallest so far), so the run to ``t-start`` is made once with run_case and only the
``--steps`` steps after it are differentiated. As a check of that claim the window is first run
forward at the preset c_r and its minimum gap compared with the complete run of experiments/ddd
(results/<case>_res<R>_cr<preset>_midpoint.json, the default scheme).

Usage: python experiments/ddd/calibrate_cr.py [ddd1|ddd2] [--res 6] [--target 1.0] [--steps N]
(the paper's DDD1 gap of Table 2, 0.0659 d, at d/dp 8: ddd1 --res 8 --target 0.5272 --steps 95)
float64, CPU. Writes results/<case>_res<R>_cr_calibration.json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

from jsph import io  # noqa: E402
from jsph.calibrate import calibrate_repulsion, interbody_min_distance, min_gap_fn  # noqa: E402
from jsph.cases import ddd  # noqa: E402
from jsph.config import Numerics, scheme_tag  # noqa: E402
from jsph.provenance import git_info  # noqa: E402
from jsph.runner import arrays_to_state, run_case  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
RES = os.path.join(HERE, "results")
RUNS = os.path.join(HERE, "runs")
# window start (gap about 0.4 d = 2.4 dp at d/dp 6 in the complete runs) and length (steps that
# cover the closest approach: DDD1 t 22 -> 31, DDD2 t 9.4 -> 11)
WINDOW = {"ddd1": (22.0, 70), "ddd2": (9.4, 45)}


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("case", choices=["ddd1", "ddd2"])
    p.add_argument("--res", type=float, default=6.0)
    p.add_argument("--target", type=float, default=1.0, help="target minimum gap in dp")
    p.add_argument("--t-start", type=float, default=None)
    p.add_argument("--steps", type=int, default=None)
    a = p.parse_args(argv)
    t_start, n_win = WINDOW[a.case]
    t_start = a.t_start if a.t_start is not None else t_start
    n_win = a.steps if a.steps is not None else n_win
    num = Numerics()
    build = ddd.build_ddd1 if a.case == "ddd1" else ddd.build_ddd2
    preset = ddd.PRESETS[a.case]["repulsion"]
    case = build(resolution=a.res, numerics=num, t_end=t_start)
    dp = case.dp
    h = num.h_factor * dp
    out = os.path.join(RUNS, f"{a.case}_res{a.res:g}_approach")
    wall0 = time.perf_counter()
    run_case(case, num, out, t_end=t_start, steps_per_chunk=25, frame_every=10**6,
             checkpoint_every=1, quiet=True, resume=True)
    wall_approach = time.perf_counter() - wall0
    arrays = dict(np.load(os.path.join(out, "checkpoint.npz")))
    state = arrays_to_state(arrays)
    d = io.read_output(os.path.join(out, "output.h5"))
    gap_series = np.hypot(d["bodies/x"][:, 0] - d["bodies/x"][:, 1],
                          d["bodies/y"][:, 0] - d["bodies/y"][:, 1]) - 1.0
    # the closest approach so far is at the window start (the gap first grows a little in DDD2)
    closest_at_start = bool(gap_series[-1] <= gap_series.min())
    dmin = interbody_min_distance(case, state)
    print(f"window start t = {float(state.t):.4f}, step {int(state.step)}; gap {gap_series[-1] / dp:.3f}"
          f" dp; closest inter-body particles {dmin / dp:.3f} dp (2h = {2 * h / dp:.3f} dp); "
          f"closest approach so far at the start: {closest_at_start}", flush=True)
    if dmin <= 2 * h:
        raise SystemExit("eq 27 is already active at the window start: choose an earlier --t-start")

    stepper, f = min_gap_fn(case, num, n_win)
    nbrs = stepper.allocate(state)
    gap_fn = jax.jit(lambda c: f(c, state, nbrs, case.params))
    t0 = time.perf_counter()
    gap_preset = float(gap_fn(preset))
    wall_fwd = time.perf_counter() - t0
    # the complete run of run.py with the same (default) scheme at the preset c_r
    ref_path = os.path.join(RES, f"{a.case}_res{a.res:g}_cr{preset:g}{scheme_tag('midpoint')}.json")
    ref = json.load(open(ref_path)) if os.path.exists(ref_path) else None
    print(f"window forward at the preset c_r = {preset:g}: min gap {gap_preset / dp:.4f} dp "
          f"(complete run: {ref['min_gap_over_dp'] if ref else 'n/a'}) in {wall_fwd:.1f} s "
          f"(incl. compile)", flush=True)

    t0 = time.perf_counter()
    c_r, hist = calibrate_repulsion(
        case, a.target * dp, n_win, numerics=num, init=preset, state=state, nbrs=nbrs,
        tol=1e-3, steps=8, callback=lambda e: print(
            f"  c_r = {e['value']:.5g}: min gap {e['gap'] / dp:.5f} dp, d gap/d log c_r = "
            f"{e['dgap_dlog'] / dp:.4f} dp", flush=True))
    wall_cal = time.perf_counter() - t0
    gap_check = float(gap_fn(c_r))
    info = {
        "case": a.case, "resolution": a.res, "n_particles": case.n, "dp": dp,
        "target_gap_over_dp": a.target, "target_gap_over_d": a.target * dp,
        "scheme": "midpoint", "c_r_preset": preset, "c_r_calibrated": c_r,
        "window": {"t_start": float(state.t), "step_start": int(state.step), "steps": n_win,
                   "gap_at_start_over_dp": float(gap_series[-1] / dp),
                   "interbody_min_distance_over_dp": dmin / dp, "two_h_over_dp": 2 * h / dp,
                   "closest_approach_so_far_at_start": closest_at_start},
        "check_preset": {"window_min_gap_over_dp": gap_preset / dp,
                         "complete_run_min_gap_over_dp": ref["min_gap_over_dp"] if ref else None},
        "min_gap_over_dp_at_calibrated": gap_check / dp,
        "min_gap_over_d_at_calibrated": gap_check,
        "newton": [{"c_r": e["value"], "gap_over_dp": e["gap"] / dp,
                    "dgap_dlog_over_dp": e["dgap_dlog"] / dp} for e in hist],
        "wall_seconds": {"approach_run": wall_approach, "window_forward_incl_compile": wall_fwd,
                         "calibration": wall_cal},
        "precision": "float64", "device": "cpu (2 cores)",
        "jsph_commit": git_info(os.path.dirname(os.path.dirname(HERE)))["commit"],
    }
    os.makedirs(RES, exist_ok=True)
    path = os.path.join(RES, f"{a.case}_res{a.res:g}_cr_calibration.json")
    with open(path, "w") as fh:
        json.dump(info, fh, indent=2)
    print(json.dumps(info, indent=2), flush=True)


if __name__ == "__main__":
    sys.exit(main())
