"""Throughput of a vmap-batched sweep against the same members run one after the other.

Case: SDD shrunk to a 4 x 6 box at d/dp = 6 (the disc released at (2, 4)), V swept over
``--values`` (default 1,3,10,30,100: the Table 1 sweep), ``--steps`` steps each. Batched:
one jitted ``jax.vmap`` of the rollout over the values with a common eq-18 step
(``jsph.sweep.common_dt_reduce``), as ``jsph sweep`` runs it.
Sequential: one jitted single-member rollout called once per value (each with its own step). Both timed after a warm-up call that compiles them
(compilation reported separately). Prints and writes benchmarks/results/sweep_<machine>.json with
wall seconds, member-steps per second and the ratio. Float64.

Usage: python benchmarks/bench_sweep.py [--steps 50] [--values 1,3,10,30,100] [--machine NAME]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--steps", type=int, default=50)
    p.add_argument("--values", default="1,3,10,30,100")
    p.add_argument("--machine", default="cpu2core")
    a = p.parse_args(argv)
    import jax

    jax.config.update("jax_enable_x64", True)
    import numpy as np

    from jsph.calibrate import set_param
    from jsph.cases import sdd
    from jsph.config import Numerics
    from jsph.step import make_rollout, make_stepper
    from jsph.sweep import batch_params, common_dt_reduce

    vals = [float(v) for v in a.values.split(",")]
    num = Numerics()
    case = sdd.build(resolution=6.0, width=4.0, height=6.0, x0=2.0, y0=4.0, numerics=num)
    # sequential: one compiled single run, called once per value (params are traced arguments)
    st = make_stepper(case, num)
    nbrs = st.allocate(extra_capacity=4)
    roll = make_rollout(st, a.steps, checkpoint=False)
    single = jax.jit(lambda prm: roll(st.init(prm, nbrs), nbrs, prm))
    # batched: one vmap over the values with a common eq-18 step
    stc = make_stepper(case, num, dt_reduce=common_dt_reduce)
    rollc = make_rollout(stc, a.steps, checkpoint=False)
    batch = jax.jit(jax.vmap(lambda prm: rollc(stc.init(prm, nbrs), nbrs, prm), axis_name="batch"))
    pb = batch_params(case.params, "viscosity_ratio", vals)
    members = [set_param(case.params, "viscosity_ratio", v) for v in vals]

    def batched():
        (s, _), d = batch(pb)
        jax.block_until_ready(s.r)
        return d

    def sequential():
        out = []
        for prm in members:
            (s, _), d = single(prm)
            jax.block_until_ready(s.r)
            out.append(d)
        return out

    rows = {}
    for name, fn in (("batched", batched), ("sequential", sequential)):
        t0 = time.perf_counter()
        fn()
        first = time.perf_counter() - t0
        t0 = time.perf_counter()
        d = fn()
        wall = time.perf_counter() - t0
        ds = [d] if name == "batched" else d
        ok = all(bool(np.all(np.asarray(x.finite))) and not bool(np.any(np.asarray(x.overflow)))
                 for x in ds)
        rows[name] = {"compile_and_first_call_s": first, "wall_s": wall,
                      "member_steps_per_s": len(vals) * a.steps / wall, "finite_no_overflow": ok}
        print(name, json.dumps(rows[name]), flush=True)
    out = {"case": "sdd 4x6, d/dp 6", "n_particles": case.n, "values_V": vals, "steps": a.steps,
           "precision": "float64", "jax": jax.__version__, "device": str(jax.devices()[0]),
           "host": platform.node(), "rows": rows,
           "batched_over_sequential_speed": rows["sequential"]["wall_s"] / rows["batched"]["wall_s"],
           "note": "both compiled once (first call, reported separately) and timed on the second "
                   "call; sequential members use their own step, the batch the common (smallest) "
                   "one; the batch runs every lax.cond branch of jax-md's rebuild check"}
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "results",
                        f"sweep_{a.machine}.json")
    with open(path, "w") as fh:
        json.dump(out, fh, indent=2)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    sys.exit(main())
