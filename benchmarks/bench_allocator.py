"""glibc's malloc settings and XLA:CPU's large buffers (jsph.allocator), side by side.

Each measurement runs in its own process, alternately without ``JSPH_KEEP_BUFFERS`` (glibc's
defaults: buffers above 32 MiB mmap-ed afresh on every call) and with ``JSPH_KEEP_BUFFERS=1``
(``import jsph`` keeps freed buffers for reuse), ``--reps`` times; the minimum of each is kept.
results/allocator_cpu2core.json was measured when ``import jsph`` applied the setting by default
and ``JSPH_SYSTEM_MALLOC=1`` turned it off (the same two settings):
- ``gather``: x[nbr].sum(1) for nbr (N, 71), the pattern of every pair operator, at N = 20000
  (a 11 MB intermediate) and 80000 (45 MB), minimum of 9 calls per process;
- ``step``: seconds per step of benchmarks/bench_step_ab.py (channel at 20k and 80k particles,
  SDD at d/dp 6), float64.

    python benchmarks/bench_allocator.py --reps 2 --out benchmarks/results/allocator_cpu2core.json
"""

import argparse
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))

GATHER = r"""
import json, sys, time
import jsph
import jax, jax.numpy as jnp, numpy as np
jax.config.update("jax_enable_x64", True)
n, width = int(sys.argv[1]), 71
rng = np.random.default_rng(0)
nbr = jnp.asarray((np.arange(n)[:, None] + rng.integers(-300, 300, (n, width))) % n, jnp.int32)
x = jnp.asarray(rng.random(n))
f = jax.jit(lambda nbr, x: x[nbr].sum(1))
jax.block_until_ready(f(nbr, x))
ts = []
for _ in range(9):
    t0 = time.perf_counter()
    jax.block_until_ready(f(nbr, x))
    ts.append(time.perf_counter() - t0)
print(json.dumps({"allocator_tuned": jsph.ALLOCATOR_TUNED, "min_ms": 1e3 * min(ts)}))
"""

STEPS = {"channel_20k": ["--case", "channel", "--size", "20000"],
         "channel_80k": ["--case", "channel", "--size", "80000"],
         "sdd_6": ["--case", "sdd", "--resolution", "6"]}


def run(cmd, system_malloc):
    env = dict(os.environ)
    env.pop("JSPH_KEEP_BUFFERS", None)
    if not system_malloc:
        env["JSPH_KEEP_BUFFERS"] = "1"
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=2)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    results = {}
    jobs = [(f"gather_{n}", [sys.executable, "-c", GATHER, str(n)], "min_ms")
            for n in (20000, 80000)]
    jobs += [(name, [sys.executable, os.path.join(HERE, "bench_step_ab.py")] + a,
              "min_s_per_step") for name, a in STEPS.items()]
    for name, cmd, key in jobs:
        runs = {"system_malloc": [], "kept_buffers": []}
        for _ in range(args.reps):
            for label, system in (("system_malloc", True), ("kept_buffers", False)):
                res = run(cmd, system)
                assert res["allocator_tuned"] is (not system), res
                runs[label].append(res[key])
        best = {k: min(v) for k, v in runs.items()}
        results[name] = {"unit": "ms" if key == "min_ms" else "s/step", "runs": runs,
                         "min": best, "speedup": best["system_malloc"] / best["kept_buffers"]}
        print(name, json.dumps(results[name]), flush=True)
    doc = {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
           "machine": "2-core AMD EPYC CPU (this project's), XLA:CPU, float64",
           "command": " ".join(sys.argv), "results": results}
    if args.out:
        with open(args.out, "w") as fh:
            json.dump(doc, fh, indent=1)


if __name__ == "__main__":
    main()
