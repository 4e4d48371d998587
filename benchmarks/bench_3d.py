"""Cost of the 3-D step (issue 17, item 6): particle-steps per second, CG iterations per step,
compile time and peak memory of the 3-D cases on this machine, float64 and float32.

Cases (each size in its own subprocess, so that its peak RSS is its own):
  taylor_green_3d at 16 / 24 / 32 across (periodic in every direction, Re 100);
  duct at 20 / 26 across (walls on four sides, Re 1);
  sphere (``jsph run sphere``'s closed box, oil E4, a free sphere) at d/dp 6 and 8.
Per case: the compile time of a ``--chunk``-step rollout (ahead of time, lower + compile),
seconds per step as the minimum over ``--reps`` timed chunks after one untimed chunk,
particle-steps per second from that, the mean CG iterations per step from a separate untimed
chunk with ``Numerics(count_cg=True)``, the overflow flag, and the subprocess's peak RSS
(ru_maxrss).
Default ``Numerics()`` otherwise. Run it on an otherwise idle machine:

    python benchmarks/bench_3d.py [--cases tgv16,duct20,sphere6] [--precisions float64,float32]
                                  [--chunk 5] [--reps 3] [--machine cpu2core]

writes benchmarks/results/three_d_<machine>.json after every case, replacing the rows of the
same case and precision and keeping the others (each row names its own commit and command).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
CASES = {"tgv16": ("taylor_green_3d", {"resolution": 16}),
         "tgv24": ("taylor_green_3d", {"resolution": 24}),
         "tgv32": ("taylor_green_3d", {"resolution": 32}),
         "duct20": ("duct", {"resolution": 20}),
         "duct26": ("duct", {"resolution": 26}),
         "sphere6": ("sphere", {"resolution": 6.0}),
         "sphere8": ("sphere", {"resolution": 8.0}),
         # ten Cate et al. 2002's whole box at d/dp 6 (165862 particles; not in the default list:
         # killed for memory on the 24 GiB CPU host in both precisions; for a larger host or a
         # GPU, with --chunk 1 --reps 1)
         "tencate6": ("sphere", {"resolution": 6.0, "width": 100.0 / 15.0,
                                 "height": 160.0 / 15.0, "z0": 8.5})}


def build(name):
    from jsph.cases import sphere
    from jsph.cases.three_d import duct, taylor_green_3d
    case_name, kw = CASES[name]
    return {"taylor_green_3d": taylor_green_3d, "duct": duct,
            "sphere": sphere.build}[case_name](**kw), case_name, kw


def measure(name, precision, chunk, reps):
    """One case in this process: the measurements as a dict."""
    import jax
    jax.config.update("jax_enable_x64", precision == "float64")
    import numpy as np

    from jsph.config import Numerics
    from jsph.step import make_rollout, make_stepper
    case, case_name, kw = build(name)
    out = {"key": name, "case": case_name, "options": kw, "precision": precision,
           "n_particles": int(case.n), "chunk_steps": chunk}
    for count in (False, True):
        st = make_stepper(case, Numerics(count_cg=count))
        s = st.init(case.params)
        nb = st.allocate(s)
        t0 = time.perf_counter()  # ahead-of-time: the compile alone (the first chunk from rest
        # is cheaper than the later ones, so first call minus a later chunk underestimates it)
        roll = jax.jit(make_rollout(st, chunk, checkpoint=False)).lower(
            s, nb, case.params).compile()
        compile_s = time.perf_counter() - t0
        (s, nb), d = roll(s, nb, case.params)
        jax.block_until_ready(s.r)
        if count:
            out["cg_iterations_per_step"] = float(np.mean(np.asarray(d.cg_iterations)))
            break
        times = []
        for _ in range(reps):
            t0 = time.perf_counter()
            (s, nb), d = roll(s, nb, case.params)
            jax.block_until_ready(s.r)
            times.append(time.perf_counter() - t0)
        out["s_per_step_min"] = min(times) / chunk
        out["s_per_step_all"] = [t / chunk for t in times]
        out["compile_s"] = compile_s
        out["particle_steps_per_s"] = case.n / out["s_per_step_min"]
        out["overflow"] = bool(np.any(np.asarray(d.overflow)))
        out["finite"] = bool(np.all(np.asarray(d.finite)))
    out["peak_rss_GB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2 ** 20
    return out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cases", default="tgv16,tgv24,tgv32,duct20,duct26,sphere6,sphere8")
    p.add_argument("--precisions", default="float64,float32")
    p.add_argument("--chunk", type=int, default=5)
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--machine", default="cpu2core")
    p.add_argument("--one", default=None, help=argparse.SUPPRESS)
    a = p.parse_args(argv)
    if a.one:  # child: one case, one precision, JSON on the last line of stdout
        name, precision = a.one.split(":")
        print(json.dumps(measure(name, precision, a.chunk, a.reps)))
        return 0
    sys.path.insert(0, ROOT)
    from jsph.provenance import git_info, machine_info
    path = os.path.join(HERE, "results", f"three_d_{a.machine}.json")
    rows = json.load(open(path))["rows"] if os.path.exists(path) else []
    git, command = git_info(ROOT), " ".join(sys.argv)
    for name in a.cases.split(","):
        for precision in a.precisions.split(","):
            cmd = [sys.executable, __file__, "--one", f"{name}:{precision}",
                   "--chunk", str(a.chunk), "--reps", str(a.reps)]
            r = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
            if r.returncode:
                row = {"key": name, "precision": precision, "returncode": r.returncode,
                       "error": r.stderr[-2000:]}  # -9 with no stderr: killed (memory)
            else:
                row = json.loads(r.stdout.strip().splitlines()[-1])
            row.update(git=git, command=command)
            rows = [x for x in rows if (x["key"], x["precision"]) != (name, precision)] + [row]
            print(json.dumps(row), flush=True)
            with open(path, "w") as fh:
                json.dump({"benchmark": "bench_3d", "machine": machine_info(), "rows": rows},
                          fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
