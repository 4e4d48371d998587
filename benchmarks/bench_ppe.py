"""Pressure solve (eq 24): CG iterations per step with and without the Jacobi preconditioner and
the warm start, against the particle count.

The case is SDD (a disc settling in the 8 x 24 box, two phases, D = 1.25, V = 100) at d/dp
``--resolutions`` (the box is fixed, so N grows as resolution^2 and the PPE's condition number
with it). For each size the run is advanced ``--advance`` steps with the default numerics (the
disc starts to fall and the pressure field develops); from that state each configuration
(Numerics.cg_precond jacobi/none x cg_warm_start on/off) runs ``--steps`` real steps with
``count_cg=True`` (``Diagnostics.cg_iterations``: the iterations of each step's own solve, counted
by a replica of jax.scipy's CG with the same stopping rule |r| <= cg_tol |b|). The pair
coefficients w_ij are built once per step (``ppe_weights``) and reused by every matvec. Fits
iterations ~ N^q per configuration.

Usage: python benchmarks/bench_ppe.py [--resolutions 6,8,11,16] [--precision float64]
Writes benchmarks/results/ppe_<machine>_<precision>.json and prints a table.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

CONFIGS = [("jacobi", True), ("none", True), ("jacobi", False), ("none", False)]


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--resolutions", default="6,8,11,16")
    ap.add_argument("--advance", type=int, default=20)
    ap.add_argument("--steps", type=int, default=5)
    ap.add_argument("--precision", default="float64", choices=["float32", "float64"])
    ap.add_argument("--machine", default="cpu2core")
    a = ap.parse_args(argv)

    import jax

    jax.config.update("jax_enable_x64", a.precision == "float64")
    import numpy as np

    from jsph.cases import sdd
    from jsph.config import Numerics
    from jsph.provenance import machine_info
    from jsph.step import make_rollout, make_stepper

    base = Numerics()
    rows = []
    for res in [float(x) for x in a.resolutions.split(",")]:
        case = sdd.build(resolution=res, numerics=base)
        st = make_stepper(case, base)
        s = st.init(case.params)
        nbrs = st.allocate(s)
        t0 = time.perf_counter()
        (s, nbrs), d = jax.jit(make_rollout(st, a.advance, checkpoint=False))(s, nbrs, case.params)
        jax.block_until_ready(s)
        if bool(np.any(np.asarray(d.overflow))):
            nbrs = st.allocate(s, extra_capacity=8)
        row = {"resolution": res, "n_particles": case.n, "t": float(s.t),
               "advance_seconds": time.perf_counter() - t0, "configs": {}}
        print(f"d/dp = {res:g}: N = {case.n}, t = {float(s.t):.4f}", flush=True)
        for precond, warm in CONFIGS:
            num = dataclasses.replace(base, cg_precond=precond, cg_warm_start=warm, count_cg=True)
            stc = make_stepper(case, num)
            (_, _), dc = jax.jit(make_rollout(stc, a.steps, checkpoint=False))(
                s, nbrs, case.params)
            its = np.asarray(dc.cg_iterations)
            resid = np.asarray(dc.cg_residual)
            key = f"{precond}_{'warm' if warm else 'zero'}"
            row["configs"][key] = {"cg_iterations": its.tolist(),
                                   "cg_iterations_mean": float(its.mean()),
                                   "cg_residual_max": float(resid.max()),
                                   "hit_maxiter": bool(np.any(its >= num.cg_maxiter))}
            print(f"   {key:12s} CG iterations per step {its.mean():7.1f}  (max residual "
                  f"{resid.max():.1e})", flush=True)
        rows.append(row)
    fits = {}
    n = np.array([r["n_particles"] for r in rows], float)
    for precond, warm in CONFIGS:
        key = f"{precond}_{'warm' if warm else 'zero'}"
        k = np.array([r["configs"][key]["cg_iterations_mean"] for r in rows])
        if len(n) >= 2:
            q, _ = np.polyfit(np.log(n), np.log(k), 1)
            fits[key] = float(q)
    for key, q in fits.items():
        print(f"{key:12s} iterations ~ N^{q:.3f}")
    info = machine_info()
    info["precision"] = a.precision
    doc = {"rows": rows, "iteration_exponents": fits, "numerics": dataclasses.asdict(base),
           "info": info, "method": __doc__}
    path = os.path.join(HERE, "results", f"ppe_{a.machine}_{a.precision}.json")
    with open(path, "w") as fh:
        json.dump(doc, fh, indent=2)
    print("wrote", path)


if __name__ == "__main__":
    sys.exit(main())
