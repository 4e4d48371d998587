"""DDD experiment: two discs settling one above the other, drafting-kissing-tumbling (paper section
3.2, Figs. 4-6, Table 2).

Usage: python experiments/ddd/run.py [ddd1|ddd2|uhlmann|all] [--res R] [--cr 0.1,0.5,2]
       [--offset 0.02] [--cw 0] [--resume]
       ("uhlmann": DDD2's box, discs and Rep with Uhlmann's 2005 start, discs at y = 18 and 20,
       upper disc 0.008 d right of the lower one; compared with his and Koblitz et al.'s 2017
       trajectories by uhlmann.py, which plot.py calls)
then   python experiments/ddd/plot.py
float64, CPU. Per run it records y(t), u_y(t) of both discs and the minimum surface gap
(|x_1 - x_2| - d) / d; "kissing" is a gap below 2 dp, "tumbling" that after the closest approach the
line of centres turns past 45 degrees from the vertical.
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
from jsph.cases import ddd  # noqa: E402
from jsph.config import SCHEMES, scheme_numerics, scheme_tag  # noqa: E402
from jsph.provenance import git_info  # noqa: E402
from jsph.runner import SimulationError, run_case  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
RES = os.path.join(HERE, "results")
RUNS = os.path.join(HERE, "runs")
T_END = {"ddd1": 80.0, "ddd2": 26.0,  # DDD2: both discs reach the bottom wall near t = 30
         "uhlmann": 19.5}  # Uhlmann 2005 Figs 6-8 end at 0.30 s = 18.8 sqrt(d/g)
# Uhlmann, J. Comput. Phys. 209 (2005) 448, section 5.2 (as set up in the basilisk sandbox case
# ghigo/src/test-particle-multicolor/bicylinders-drafting-kissing-tumbling.c): channel 2 x 6 cm,
# d = 0.25 cm, rho_s / rho_f = 1.5, nu = 0.01 cm^2/s, trailing disc 1.0 cm and leading disc
# 1.5 cm below the top wall, at +/- 0.001 cm from the centreline: in units of d DDD2's box,
# density ratio and Rep = sqrt(g d^3) / nu = 391.5 (DDD2: 391.3), discs at y = 20 and 18.
UHLMANN = {"y_upper": 20.0, "x_offset": 0.008}
BUILDERS = {"ddd1": ddd.build_ddd1, "ddd2": ddd.build_ddd2,
            "uhlmann": lambda **kw: ddd.build_ddd2(**({"y_upper": UHLMANN["y_upper"]} | kw))}


def one(name, resolution, cr, t_end=None, analyse_only=False, scheme="midpoint",
        resume=False, offset=None, cw=0.0):
    """One run into runs/<tag>; ``resume`` continues it from its last checkpoint (the wall time
    of the earlier invocations, kept in runs/<tag>/wall_seconds.txt, is added). ``offset``: the
    upper disc's horizontal offset in d (None: the preset, 0.02, or 0.008 for "uhlmann", left out
    of the tag). ``cw``: c_w of the body-wall contact force (0: none, as in the paper; tag
    suffix _cw<c_w> otherwise)."""
    if offset is None:
        offset = UHLMANN["x_offset"] if name == "uhlmann" else ddd.DEFAULTS["x_offset"]
    preset = UHLMANN["x_offset"] if name == "uhlmann" else ddd.DEFAULTS["x_offset"]
    off = "" if offset == preset else f"_off{offset:g}"
    tag = (f"{name}_res{resolution:g}_cr{cr:g}{scheme_tag(scheme)}{off}"
           + (f"_cw{cw:g}" if cw else ""))
    num = scheme_numerics(scheme)
    build = BUILDERS[name]
    t_end = T_END[name] if t_end is None else t_end
    case = build(resolution=resolution, repulsion=cr, numerics=num, t_end=t_end,
                 x_offset=offset, wall_repulsion=cw)
    out = os.path.join(RUNS, tag)
    wall_file = os.path.join(out, "wall_seconds.txt")
    recorded = float(open(wall_file).read()) if os.path.exists(wall_file) else None
    before = recorded if resume and recorded is not None else 0.0
    t0 = time.perf_counter()
    stopped = None
    if analyse_only:  # an earlier run's output (its recorded wall time, else unknown: -1)
        stopped = None if recorded is not None else "analysed from an earlier run's output"
    else:
        try:
            run_case(case, num, out, t_end=t_end, steps_per_chunk=25, frame_every=8,
                     checkpoint_every=8, quiet=True, resume=resume)
        except SimulationError as e:  # keep and analyse what was written before the failure
            stopped = str(e)
        finally:  # also when interrupted: the next --resume adds this invocation's time
            os.makedirs(out, exist_ok=True)
            with open(wall_file, "w") as fh:
                fh.write(repr(before + time.perf_counter() - t0))
    if analyse_only:
        wall = recorded if recorded is not None else -1.0
    else:
        wall = before + time.perf_counter() - t0
    d = io.read_output(os.path.join(out, "output.h5"))
    t = d["bodies/t"]
    if analyse_only and stopped is None and t[-1] < t_end - 1e-6:
        stopped = (f"interrupted at t = {t[-1]:.4g} before t_end = {t_end:g} (analysed from its "
                   "output; python experiments/ddd/run.py ... --resume continues it)")
    x, y = d["bodies/x"], d["bodies/y"]
    u, v = d["bodies/u"], d["bodies/v"]
    sep = np.hypot(x[:, 0] - x[:, 1], y[:, 0] - y[:, 1])
    gap = sep - 1.0  # units of d
    k = int(np.argmin(gap))
    dp = 1.0 / resolution
    # body 0 starts below, body 1 on top (jsph.cases.ddd)
    # tumbling: after the closest approach the line of centres turns past 45 degrees from the
    # vertical (the pair falls side by side or the upper disc overtakes)
    tumbled = bool(np.any(np.abs(x[k:, 1] - x[k:, 0]) > np.abs(y[k:, 1] - y[k:, 0])))
    info = {"tag": tag, "case": name, "resolution": resolution, "repulsion": cr,
            "wall_repulsion": cw,
            "scheme": scheme, "x_offset": offset, "n_particles": case.n, "steps": int(len(t)),
            "t_end": float(t[-1]),
            "wall_seconds": wall, "min_gap_over_d": float(gap[k]),
            "min_gap_over_dp": float(gap[k] / dp), "t_min_gap": float(t[k]),
            "kissing": bool(gap[k] < 2 * dp), "tumbling": tumbled,
            "stopped": stopped, "precision": "float64", "device": "cpu (2 cores)"}
    if not analyse_only:  # the solver revision that made the run
        info["jsph_commit"] = git_info(os.path.dirname(os.path.dirname(HERE)))["commit"]
    os.makedirs(RES, exist_ok=True)
    step = max(1, len(t) // 600)
    np.savetxt(os.path.join(RES, f"{tag}.csv"),
               np.stack([t, x[:, 0], y[:, 0], u[:, 0], v[:, 0], x[:, 1], y[:, 1], u[:, 1],
                         v[:, 1], gap], 1)[::step], delimiter=",",
               header="t,x_lower,y_lower,u_lower,v_lower,x_upper,y_upper,u_upper,v_upper,gap_over_d",
               comments="", fmt="%.7g")
    # snapshots (disc particles only) for the DKT figure
    ft, fpos = d["frames/time"], d["frames/position"]
    solid = d["particles/kind"] == 2
    np.savez_compressed(os.path.join(RES, f"{tag}_frames.npz"), t=ft,
                        pos=fpos[:, solid].astype(np.float32), body=d["particles/body"][solid])
    with open(os.path.join(RES, f"{tag}.json"), "w") as fh:
        json.dump(info, fh, indent=2)
    print(json.dumps(info), flush=True)
    return info


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("what", choices=("ddd1", "ddd2", "uhlmann", "all"))
    p.add_argument("--res", type=float, default=6.0)
    p.add_argument("--cr", default="0.5")
    p.add_argument("--t-end", type=float, default=None)
    p.add_argument("--analyse-only", action="store_true")
    p.add_argument("--resume", action="store_true",
                   help="continue each run from its last checkpoint (runs/<tag>/checkpoint.npz)")
    p.add_argument("--offset", default=None,
                   help="upper disc's horizontal offset(s) in d, comma-separated (preset 0.02;"
                        " uhlmann 0.008)")
    p.add_argument("--scheme", default="midpoint", choices=SCHEMES,
                   help="midpoint: the default Numerics; paper: jsph.config.paper_numerics")
    p.add_argument("--cw", type=float, default=0.0,
                   help="c_w of the body-wall contact force (0: none, the paper)")
    a = p.parse_args(argv)
    crs = [float(c) for c in a.cr.split(",")]
    for name in (("ddd1", "ddd2") if a.what == "all" else (a.what,)):
        for cr in crs:
            offsets = [None] if a.offset is None else [float(o) for o in a.offset.split(",")]
            for off in offsets:
                one(name, a.res, cr, a.t_end, a.analyse_only, a.scheme, a.resume, off, a.cw)


if __name__ == "__main__":
    sys.exit(main())
