"""SED experiment: an elliptic disc settling in a vertical channel (paper section 3.5, Figs. 12-13,
Table 4; Xia et al. 2009). Units l_c = sqrt(a b), u_c = sqrt(g l_c), Rep = 58.8, a/b = 2, W/a = 4,
released at x = W/2 inclined at pi/4.

Usage: python experiments/sed/run.py [--res N] [--D 1.01,1.1] [--resume]
then   python experiments/sed/plot.py
float64, CPU. Re_t = Rep |u_t| a with a = sqrt(2) the full major axis; u_t is the mean settling
velocity over the last 15 % of the run; the JSON records how much u_y changed over that window
(`u_late_change`: 0.8 % for D = 1.1 to t = 100, 1.1 % for D = 1.01 to t = 150).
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
from jsph.cases import sed  # noqa: E402
from jsph.config import SCHEMES, scheme_numerics, scheme_tag  # noqa: E402
from jsph.provenance import RIGID_FIX, code_label, git_info  # noqa: E402, F401 (plot/xia import the first two from here)
from jsph.runner import run_case  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
RES = os.path.join(HERE, "results")
RUNS = os.path.join(HERE, "runs")
# Table 4 of the paper (J. Comput. Phys. 297 (2015) 207) via ../shared/PARAMETERS.md
TABLE4 = {1.01: {"paper": 2.15, "Xia et al. 2009": 2.08, "Suzuki & Inamuro": 1.92},
          1.1: {"paper": 13.5, "Xia et al. 2009": 12.9, "Suzuki & Inamuro": 12.6}}
T_END = {1.01: 300.0, 1.1: 120.0}
def one(D, resolution, t_end=None, analyse_only=False, scheme="midpoint", resume=False):
    """One run into runs/<tag>; ``resume`` continues it from its last checkpoint, adding the wall
    time of the earlier invocations (kept in runs/<tag>/wall_seconds.txt)."""
    tag = f"D{D:g}_res{resolution:g}{scheme_tag(scheme)}"
    t_end = T_END.get(D, 200.0) if t_end is None else t_end
    num = scheme_numerics(scheme)
    case = sed.build(resolution=resolution, density_ratio=D, numerics=num, t_end=t_end)
    out = os.path.join(RUNS, tag)
    wall_file = os.path.join(out, "wall_seconds.txt")
    recorded = float(open(wall_file).read()) if os.path.exists(wall_file) else None
    before = recorded if resume and recorded is not None else 0.0
    t0 = time.perf_counter()
    if not analyse_only:
        try:
            run_case(case, num, out, t_end=t_end, steps_per_chunk=25, frame_every=20,
                     checkpoint_every=40, quiet=True, resume=resume)
        finally:  # also when interrupted: the next --resume adds this invocation's time
            os.makedirs(out, exist_ok=True)
            with open(wall_file, "w") as fh:
                fh.write(repr(before + time.perf_counter() - t0))
        wall = before + time.perf_counter() - t0
    else:  # an earlier run's output: its recorded wall time, else unknown (-1)
        wall = recorded if recorded is not None else -1.0
    d = io.read_output(os.path.join(out, "output.h5"))
    t, x, y = d["bodies/t"], d["bodies/x"][:, 0], d["bodies/y"][:, 0]
    v, th = d["bodies/v"][:, 0], d["bodies/theta"][:, 0]
    late = t >= 0.85 * t[-1]
    u_t = float(np.mean(v[late]))
    change = float(abs(v[late][-1] - v[late][0]) / max(abs(u_t), 1e-12))
    a_full = sed.A_FULL
    re_t = float(case.params.re) * abs(u_t) * a_full
    info = {"tag": tag, "D": D, "resolution": resolution, "scheme": scheme,
            "n_particles": case.n,
            "a_over_dp": a_full / case.dp, "steps": int(len(t)), "t_end": float(t[-1]),
            "wall_seconds": wall, "u_t": u_t, "u_late_change": change, "Re_t": re_t,
            "x_final": float(x[-1]), "theta0": float(sed.DEFAULTS["theta0"]),
            "theta_final": float(sed.DEFAULTS["theta0"] + th[-1]),
            "precision": "float64", "device": "cpu (2 cores)", "reference": TABLE4.get(D)}
    prev = os.path.join(RES, f"{tag}.json")
    if not analyse_only:  # the solver revision that made the run
        info["jsph_commit"] = git_info(os.path.dirname(os.path.dirname(HERE)))["commit"]
    elif os.path.exists(prev) and json.load(open(prev)).get("jsph_commit"):
        info["jsph_commit"] = json.load(open(prev))["jsph_commit"]  # re-analysed: keep it
    os.makedirs(RES, exist_ok=True)
    step = max(1, len(t) // 600)
    np.savetxt(os.path.join(RES, f"{tag}.csv"),
               np.stack([t, x, y, v, sed.DEFAULTS["theta0"] + th], 1)[::step], delimiter=",",
               header="t,x,y,u_y,theta", comments="", fmt="%.7g")
    with open(os.path.join(RES, f"{tag}.json"), "w") as fh:
        json.dump(info, fh, indent=2)
    print(json.dumps(info), flush=True)
    return info


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--res", type=float, default=34.0, help="particles across the channel width")
    p.add_argument("--D", default="1.1,1.01")
    p.add_argument("--t-end", type=float, default=None)
    p.add_argument("--analyse-only", action="store_true", help="analyse runs/ as it stands")
    p.add_argument("--resume", action="store_true",
                   help="continue each run from its last checkpoint (runs/<tag>/checkpoint.npz)")
    p.add_argument("--scheme", default="midpoint", choices=SCHEMES,
                   help="midpoint: the default Numerics; paper: jsph.config.paper_numerics")
    a = p.parse_args(argv)
    for D in (float(s) for s in a.D.split(",")):
        one(D, a.res, a.t_end, a.analyse_only, a.scheme, a.resume)


if __name__ == "__main__":
    sys.exit(main())
