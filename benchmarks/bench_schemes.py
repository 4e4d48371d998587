"""Cost per step of the time schemes and wall-pressure conditions (issue 14: before and after).

For each case (Taylor-Green, periodic; lid-driven cavity, walled; SDD, a settling disc) and each
configuration (paper / midpoint scheme x zero-gradient / extrapolated walls) the step is compiled
once (timed separately: ``compile_s``) and then ``--steps`` steps are run ``--repeat`` times from
the same state; ``step_s`` is the minimum over the repeats divided by the steps. The case first
advances ``--advance`` steps with the paper scheme so the flow is developed. float64 unless
``--precision float32``.

Usage: python benchmarks/bench_schemes.py [--cases tgv,cavity,sdd] [--res 50] [--steps 20]
Writes benchmarks/results/schemes_<machine>_<precision>.json and prints a table. Take figures
only with the machine otherwise idle.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

CONFIGS = [("paper", "zero_gradient"), ("midpoint", "zero_gradient"), ("paper", "extrapolated"),
           ("midpoint", "extrapolated")]


def build(name, res, num):
    from jsph.cases import sdd
    from jsph.cases.single_phase import cavity, taylor_green
    if name == "tgv":
        return taylor_green(resolution=res, numerics=num)
    if name == "cavity":
        return cavity(resolution=res, numerics=num)
    return sdd.build(resolution=6.0, numerics=num)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--cases", default="tgv,cavity,sdd")
    ap.add_argument("--res", type=int, default=50)
    ap.add_argument("--advance", type=int, default=10)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--precision", default="float64", choices=["float32", "float64"])
    ap.add_argument("--machine", default="cpu2core")
    a = ap.parse_args(argv)
    import jax
    jax.config.update("jax_enable_x64", a.precision == "float64")
    from jsph.config import Numerics
    from jsph.provenance import git_info, machine_info
    from jsph.step import make_rollout, make_stepper

    rows = []
    for name in a.cases.split(","):
        base = Numerics()
        case = build(name, a.res, base)
        st = make_stepper(case, base)
        s0 = st.init(case.params)
        nb0 = st.allocate(s0, 4)
        (s0, nb0), _ = jax.jit(make_rollout(st, a.advance, checkpoint=False))(s0, nb0,
                                                                             case.params)
        for scheme, walls in CONFIGS:
            if name == "tgv" and walls == "extrapolated":
                continue  # no walls
            num = Numerics(time_scheme=scheme, wall_pressure=walls)
            st = make_stepper(build(name, a.res, num), num)
            roll = jax.jit(make_rollout(st, a.steps, checkpoint=False))
            t0 = time.perf_counter()
            roll = roll.lower(s0, nb0, case.params).compile()
            compile_s = time.perf_counter() - t0
            times = []
            for _ in range(a.repeat):
                t0 = time.perf_counter()
                (s, _), d = roll(s0, nb0, case.params)
                jax.block_until_ready(s.r)
                times.append(time.perf_counter() - t0)
            row = dict(case=name, n_particles=case.n, scheme=scheme, wall_pressure=walls,
                       compile_s=compile_s, step_s=min(times) / a.steps,
                       finite=bool(d.finite.all()), overflow=bool(d.overflow.any()))
            rows.append(row)
            print(f"{name:7s} N={case.n:6d} {scheme:9s} {walls:14s} compile {compile_s:6.1f} s"
                  f"  step {row['step_s'] * 1e3:8.1f} ms", flush=True)
    out = dict(rows=rows, precision=a.precision, steps=a.steps, repeat=a.repeat,
               machine=machine_info(), git=git_info(os.path.dirname(HERE)))
    path = os.path.join(HERE, "results", f"schemes_{a.machine}_{a.precision}.json")
    with open(path, "w") as fh:
        json.dump(out, fh, indent=1)
    print("wrote", path)


if __name__ == "__main__":
    main()
