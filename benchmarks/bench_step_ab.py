"""Seconds per step of the 2-D SDD case (d/dp 6, 8508 particles, default ``Numerics()``, float64)
for whichever jsph is on the path: run it once per checkout, alternating, to compare two
versions side by side on the same machine (the minimum of 4 timed 10-step chunks after a
warm-up chunk). Used for the dimension-generic core of issue 17, which must leave the 2-D step
within 10 % of its speed:

    PYTHONPATH=/path/to/old/checkout python benchmarks/bench_step_ab.py
    PYTHONPATH=/path/to/new/checkout python benchmarks/bench_step_ab.py

``--case channel --size 20000`` times the periodic Poiseuille channel of bench_core.py (40
particles across, started from the steady profile) at about that many particles instead;
``--case sdd --resolution 18`` SDD at d/dp 18 (66878 particles); ``--case duct`` the 3-D duct
Poiseuille flow at 14 across (``jsph.cases.three_d.duct``, 6776 particles, walls on four faces).

Prints one JSON line (the jsph it imported, the case, the particle count, seconds per step).
"""

import argparse
import json
import os
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

import jsph  # noqa: E402
from jsph.cases import sdd  # noqa: E402
from jsph.config import Numerics  # noqa: E402
from jsph.step import make_rollout, make_stepper  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--case", choices=("sdd", "channel", "duct"), default="sdd")
    ap.add_argument("--size", type=int, default=20000, help="channel: target particle count")
    ap.add_argument("--resolution", type=float, default=6.0, help="sdd: d/dp")
    args = ap.parse_args()
    if args.case == "sdd":
        case = sdd.build(resolution=args.resolution)
    elif args.case == "channel":
        # bench_million's channel (the bench_core one) with no perturbation; imported after jsph
        # so that its sys.path entry for this repository cannot replace the jsph on PYTHONPATH
        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        from bench_million import channel_case

        case = channel_case(args.size, 40)
    else:
        from jsph.cases.three_d import duct

        case = duct(resolution=14)
    st = make_stepper(case, Numerics())
    s = st.init(case.params)
    nb = st.allocate(s)
    roll = jax.jit(make_rollout(st, 10, checkpoint=False))
    (s, nb), d = roll(s, nb, case.params)
    jax.block_until_ready(s.r)
    times = []
    for _ in range(4):
        t0 = time.perf_counter()
        (s, nb), d = roll(s, nb, case.params)
        jax.block_until_ready(s.r)
        times.append(time.perf_counter() - t0)
    print(json.dumps({"jsph": jsph.__file__, "case": args.case, "n_particles": case.n,
                      "allocator_tuned": bool(getattr(jsph, "ALLOCATOR_TUNED", False)),
                      "min_s_per_step": min(times) / 10, "all_s_per_step": [t / 10 for t in times],
                      "overflow": bool(np.any(d.overflow))}))


if __name__ == "__main__":
    main()
