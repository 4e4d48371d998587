"""SDD experiment: the paper's Table 1 (V and interpolation sweep), a resolution study of y(t) and
u_y(t), and the viscous time-step question (eq 18 applied to all particles vs the fluid only).

Usage: python experiments/sdd/run.py [table|resolution|dt|implicit|all] [--res R] [--scheme S]
       python experiments/sdd/run.py exact_inertia --res R (Numerics(body_inertia='exact'))
       python experiments/sdd/run.py bottom --res R [--cw 100] [--t-end 50] [--resume]
           (to the bottom wall with the body-wall contact force)
       python experiments/sdd/run.py production --res 18 [--v 100] [--viscous-time implicit]
                                     [--resume]
Writes experiments/sdd/results/*.csv and summary JSON files, then plot.py draws the figures.
Runs in float64 on the CPU. Raw outputs go to experiments/sdd/runs/ (not committed).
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

from jsph import io, provenance  # noqa: E402
from jsph.cases import sdd  # noqa: E402
from jsph.config import SCHEMES, scheme_numerics, scheme_tag  # noqa: E402
from jsph.runner import SimulationError, run_case  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
RES = os.path.join(HERE, "results")
RUNS = os.path.join(HERE, "runs")

# Paper Table 1 (J. Comput. Phys. 297 (2015) 207, t = 30, d/dp = 18, via ../shared/PARAMETERS.md)
TABLE1 = {
    ("whm", 1): (6.6035, -0.3703), ("whm", 3): (6.8568, -0.3611), ("whm", 10): (6.9818, -0.3578),
    ("whm", 30): (7.0091, -0.3567), ("whm", 100): (7.0217, -0.3565), ("whm", 300): (7.0279, -0.3564),
    ("whm", 1000): (7.0262, -0.3562), ("wam", 100): (7.8529, -0.3217),
}


def one_run(tag, resolution, v, interp="whm", viscous_dt="fluid", t_end=30.0, resume=False,
            checkpoint_every=40, quiet=True, scheme="midpoint", wall_repulsion=0.0,
            analyse_only=False, **kw):
    """One SDD run into runs/<tag>; ``resume`` continues it from its last checkpoint (the wall
    time of the earlier invocations, kept in runs/<tag>/wall_seconds.txt, is added). A run that
    stops (jsph.runner.SimulationError) is analysed up to its last frame, with the message kept
    as ``stopped``; ``analyse_only`` reads runs/<tag> as it stands."""
    num = scheme_numerics(scheme, interpolation=interp, viscous_dt=viscous_dt, **kw)
    case = sdd.build(resolution=resolution, viscosity_ratio=float(v), numerics=num, t_end=t_end,
                     wall_repulsion=wall_repulsion)
    out = os.path.join(RUNS, tag)
    wall_file = os.path.join(out, "wall_seconds.txt")
    before = float(open(wall_file).read()) if resume and os.path.exists(wall_file) else 0.0
    commit = provenance.git_info(os.path.dirname(os.path.dirname(HERE))).get("commit")
    t0 = time.perf_counter()
    stopped = None
    try:
        if not analyse_only:
            run_case(case, num, out, t_end=t_end, steps_per_chunk=25, frame_every=40,
                     checkpoint_every=checkpoint_every, quiet=quiet, resume=resume)
    except SimulationError as e:  # keep and analyse what was written before the failure
        stopped = str(e)
    finally:  # also when interrupted: the next --resume adds this invocation's time
        if not analyse_only:
            os.makedirs(out, exist_ok=True)
            with open(wall_file, "w") as fh:
                fh.write(repr(before + time.perf_counter() - t0))
    if analyse_only:
        wall = float(open(wall_file).read()) if os.path.exists(wall_file) else -1.0
    else:
        wall = before + time.perf_counter() - t0
    d = io.read_output(os.path.join(out, "output.h5"))
    t, y, v_y, x = d["bodies/t"], d["bodies/y"][:, 0], d["bodies/v"][:, 0], d["bodies/x"][:, 0]
    dt, res = d["series/dt"], d["series/cg_residual"]
    os.makedirs(RES, exist_ok=True)
    np.savetxt(os.path.join(RES, f"{tag}.csv"), np.stack([t, x, y, v_y, dt], 1), delimiter=",",
               header="t,x,y,u_y,dt", comments="", fmt="%.8g")
    at = {}
    if t[-1] >= 30.0 - 1e-9:
        at = {"y30": float(np.interp(30.0, t, y)), "uy30": float(np.interp(30.0, t, v_y))}
    info = {"tag": tag, "resolution": resolution, "V": v, "interpolation": interp,
            "viscous_dt": viscous_dt, "viscous_time": num.viscous_time,
            "scheme": scheme, "wall_repulsion": wall_repulsion, "n_particles": case.n, "steps": int(len(t)),
            "wall_seconds": wall, "mean_dt": float(np.mean(dt)), "max_cg_residual": float(res.max()),
            "t_end": float(t[-1]), "stopped": stopped, "precision": "float64",
            "device": "cpu (2 cores)", "commit": commit and commit[:7], **at}
    with open(os.path.join(RES, f"{tag}.json"), "w") as fh:
        json.dump(info, fh, indent=2)
    print(json.dumps(info), flush=True)
    return info


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("what", choices=("table", "resolution", "dt", "implicit", "production",
                                    "exact_inertia", "bottom", "all"))
    p.add_argument("--cw", type=float, default=100.0,
                   help="body-wall contact coefficient c_w of the 'bottom' run")
    p.add_argument("--res", type=float, default=6.0,
                   help="d/dp for the Table 1 sweep and for 'production'")
    p.add_argument("--viscous-time", default="explicit", choices=("explicit", "implicit"),
                   help="Numerics.viscous_time of the 'production' run")
    p.add_argument("--v", type=float, default=100.0,
                   help="viscosity ratio V of the 'production' run (tag res<R>_whm_V<V>...)")
    p.add_argument("--resume", action="store_true",
                   help="continue the 'production' or 'bottom' run from its last checkpoint")
    p.add_argument("--t-end", type=float, default=50.0,
                   help="end time of the 'bottom' run (with --resume: run on to it)")
    p.add_argument("--analyse-only", action="store_true",
                   help="'bottom': analyse runs/<tag> as it stands, without running")
    p.add_argument("--scheme", default="midpoint", choices=SCHEMES,
                   help="midpoint: the default Numerics; paper: jsph.config.paper_numerics (the"
                        " runs made before the defaults changed; the implicit runs are 'paper')")
    a = p.parse_args(argv)
    sfx = scheme_tag(a.scheme)
    if a.what == "production":  # one WHM run (V = --v) at d/dp --res, checkpointed every 100 steps
        implicit = a.viscous_time == "implicit"
        scheme = "paper" if implicit else a.scheme  # the midpoint step is explicit only
        tag = f"res{a.res:g}_whm_V{a.v:g}" + ("_implicit" if implicit else sfx)
        one_run(tag, a.res, a.v, viscous_time=a.viscous_time, resume=a.resume,
                checkpoint_every=4, quiet=False, scheme=scheme)
        return 0
    if a.what == "bottom":  # to the bottom wall (t = --t-end) with the body-wall contact force
        one_run(f"res{a.res:g}_whm_V100_bottom_cw{a.cw:g}{sfx}", a.res, 100, t_end=a.t_end,
                wall_repulsion=a.cw, resume=a.resume, checkpoint_every=4, scheme=a.scheme,
                analyse_only=a.analyse_only)
        return 0
    if a.what == "exact_inertia":  # body_inertia='exact' (beyond the paper) at d/dp --res
        one_run(f"res{a.res:g}_whm_V100_exact_inertia{sfx}", a.res, 100, body_inertia="exact",
                resume=a.resume, checkpoint_every=4, scheme=a.scheme)
        return 0
    if a.what in ("implicit", "all"):  # the implicit viscous step at the resolution-study sizes
        for r in (6.0, 8.0, 11.0):
            one_run(f"res{r:g}_whm_V100_implicit", r, 100, viscous_time="implicit", scheme="paper")
    if a.what in ("resolution", "all"):
        for r in (6.0, 7.0, 8.0):
            one_run(f"res{r:g}_whm_V100{sfx}", r, 100, scheme=a.scheme)
    if a.what in ("dt", "all"):
        for mode in ("fluid", "all"):
            one_run(f"dt_{mode}_res6{sfx}", 6.0, 100, viscous_dt=mode, t_end=3.0, scheme=a.scheme)
        # same small step as 'all' but the fluid-only limit: separates time-step size from stability
        one_run(f"dt_fluid_small_res6{sfx}", 6.0, 100, viscous_dt="fluid", t_end=3.0, dt_max=0.006,
                scheme=a.scheme)
    if a.what in ("table", "all"):
        for (interp, v) in TABLE1:
            tag = f"table_res{a.res:g}_{interp}_V{v}{sfx}"
            if interp == "whm" and v == 100 and a.res in (6.0, 8.0, 10.0):
                src = os.path.join(RES, f"res{a.res:g}_whm_V100{sfx}.json")
                if os.path.exists(src):
                    continue
            one_run(tag, a.res, v, interp=interp, scheme=a.scheme)


if __name__ == "__main__":
    sys.exit(main())
