"""Growth of the pressure solve (eq 24) with N: multigrid-preconditioned CG against Jacobi-CG.

The state is SDD's (a disc, D = 1.25, V = 100, settling in the closed 8 x 24 box, zero-gradient
walls, the paper's time scheme) at d/dp ``--resolutions``; N grows as resolution^2 (d/dp 65 is
827 871 particles; the case builder's own limit of 60 is bypassed here). For each size:

- ``steps`` real steps with ``cg_precond='multigrid'`` and ``count_cg=True`` from rest: CG
  iterations of each step's own solve (warm-started, ``cg_tol``), then the same steps again
  without counting, timed (seconds per step, after compilation); compile time of that rollout;
  peak resident memory of the process so far (sizes run in increasing order).
- the same with ``cg_precond='jacobi'`` up to ``--jacobi-max`` particles (Jacobi-CG needs about
  N^0.5 iterations, hours per step at 1M here).
- PPE time side by side: on the state after those steps, the system is assembled with the public
  ``jsph.ppe`` functions (weights from the state's density; right-hand side from the divergence of
  u + dt (1 - 1/rho) g, the body-force part of the predictor) and solved from zero with each
  preconditioner (assembly and, for multigrid, the hierarchy included): minimum of ``--reps``,
  with the iteration counts of ``count_cg_iterations``.

Usage: python benchmarks/bench_multigrid.py [--resolutions 6,8,11,18,25,36,50,65]
       [--precision float64] [--jacobi-max 140000]
Writes benchmarks/results/multigrid_<machine>_<precision>.json after every size and prints rows.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))


def _sdd(resolution, numerics):
    from jsph.cases.box import build_box

    return build_box("sdd", 8.0, 24.0, 1.0 / resolution, 39.1,
                     sides={s: "wall" for s in ("left", "right", "bottom", "top")},
                     gravity=(0.0, -1.0),
                     bodies=({"shape": "disc", "center": (4.0, 16.0), "radius": 0.5, "V": 100.0,
                              "D": 1.25},), t_end=30.0, numerics=numerics)


def _peak_rss_gb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2


def _run_steps(case, numerics, steps):
    """Counted rollout (iterations per step), then a timed one; returns dict and final state."""
    import jax
    import numpy as np

    from jsph.step import make_rollout, make_stepper

    counting = make_stepper(case, dataclasses.replace(numerics, count_cg=True))
    nbrs = counting.allocate()
    s0 = jax.jit(counting.init)(case.params, nbrs)
    (s, nb), d = jax.jit(make_rollout(counting, steps, checkpoint=False))(s0, nbrs, case.params)
    its = np.asarray(d.cg_iterations).tolist()
    res = float(np.max(np.asarray(d.cg_residual)))
    ovf = bool(np.any(np.asarray(d.overflow)))
    del s, nb, d
    st = make_stepper(case, numerics)
    roll = jax.jit(make_rollout(st, steps, checkpoint=False))
    t0 = time.perf_counter()
    compiled = roll.lower(s0, nbrs, case.params).compile()
    t_compile = time.perf_counter() - t0
    t0 = time.perf_counter()
    (s, nb), d = compiled(s0, nbrs, case.params)
    jax.block_until_ready(s.u)
    t_run = time.perf_counter() - t0
    return {"cg_iterations_per_step": its, "max_cg_residual": res, "overflow": ovf,
            "compile_seconds": t_compile, "seconds_per_step": t_run / steps}, st, s, nb


def _ppe_side_by_side(case, st, s, nbrs, numerics, reps):
    """Solve one assembled system from zero with each preconditioner (times, iterations)."""
    import jax
    import jax.numpy as jnp
    import numpy as np

    from jsph import multigrid, operators, ppe
    from jsph.phases import WALL

    n = case.n
    active = jnp.asarray(case.kind != WALL)
    pairs = jax.jit(st.geometry)(s.r, nbrs)
    psi = jnp.where(active, operators.number_density(pairs, n, st.h), 1.0 / case.dp**2)
    a = operators.correction_tensor(pairs, psi)
    a_inv = operators.invert_2x2(a)
    f = (1.0 - 1.0 / s.rho)[:, None] * case.params.gravity
    dt = 0.25 * st.h / max(float(jnp.max(jnp.linalg.norm(s.u, axis=-1))), 1e-3)
    div = operators.divergence(pairs, jnp.where(active[:, None], s.u + dt * f, 0.0), psi, a_inv)
    w = ppe.ppe_weights(pairs, psi, s.rho, active)
    b = ppe.ppe_rhs(div, dt, psi, a, active)
    per = np.asarray(case.periodic)
    grid = multigrid.make_cell_grid(np.where(per, 0.0, case.positions.min(axis=0) - case.dp),
                                    np.where(per, case.box, case.positions.max(axis=0) + case.dp),
                                    per, case.dp, 3.0 * st.h, cycles=numerics.mg_cycles)
    tol, maxiter = numerics.cg_tol, 20000
    out = {}
    for name in ("jacobi", "multigrid"):
        def system(pairs, w, r, name=name):
            A = ppe.assemble_ppe(pairs, w, active)
            M = (ppe.multigrid_preconditioner(A, grid, r) if name == "multigrid"
                 else ppe.jacobi_preconditioner(A))
            return A, M

        def solve_only(pairs, w, b, r, name=name):
            A, M = system(pairs, w, r, name)
            return ppe.solve_pressure(A, b, jnp.zeros_like(b), tol, maxiter, M=M)

        def solve(pairs, w, b, r, name=name):  # solve_only plus its iteration count (untimed)
            A, M = system(pairs, w, r, name)
            p, res = ppe.solve_pressure(A, b, jnp.zeros_like(b), tol, maxiter, M=M)
            k = ppe.count_cg_iterations(A, b, jnp.zeros_like(b), tol, maxiter, M=M)
            return p, res, k

        p, res, k = jax.jit(solve)(pairs, w, b, s.r)
        timed = jax.jit(solve_only)
        jax.block_until_ready(timed(pairs, w, b, s.r))
        ts = []
        for _ in range(reps):
            t0 = time.perf_counter()
            jax.block_until_ready(timed(pairs, w, b, s.r))
            ts.append(time.perf_counter() - t0)
        out[name] = {"iterations_from_zero": int(k), "relative_residual": float(res),
                     "seconds_min": min(ts), "seconds_all": ts}
    out["speedup_jacobi_over_multigrid"] = out["jacobi"]["seconds_min"] / out["multigrid"][
        "seconds_min"]
    out["levels"] = [list(lev.shape) for lev in grid.levels]
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--resolutions", default="6,8,11,18,25,36,50,65")
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--jacobi-max", type=int, default=140000)
    ap.add_argument("--precision", default="float64", choices=["float32", "float64"])
    ap.add_argument("--machine", default="cpu2core")
    a = ap.parse_args(argv)

    import jax

    jax.config.update("jax_enable_x64", a.precision == "float64")
    from jsph.config import Numerics
    from jsph.provenance import machine_info

    path = os.path.join(HERE, "results", f"multigrid_{a.machine}_{a.precision}.json")
    rows = []
    for res in [float(x) for x in a.resolutions.split(",")]:
        base = Numerics(cg_precond="multigrid")
        case = _sdd(res, base)
        row = {"case": "sdd", "d_over_dp": res, "n_particles": case.n, "precision": a.precision,
               "cg_tol": base.cg_tol}
        mg, st, s, nb = _run_steps(case, base, a.steps)
        row["multigrid_step"] = mg
        if case.n <= a.jacobi_max:
            row["jacobi_step"], *_ = _run_steps(case, dataclasses.replace(
                base, cg_precond="jacobi", cg_maxiter=20000), a.steps)
        row["ppe_from_zero"] = _ppe_side_by_side(case, st, s, nb, base, a.reps)
        row["peak_rss_gb_so_far"] = _peak_rss_gb()
        rows.append(row)
        ppe_row = row["ppe_from_zero"]
        print(f"d/dp {res:5.1f} N {case.n:8d} mg its/step {mg['cg_iterations_per_step']} "
              f"step {mg['seconds_per_step']:.3f}s compile {mg['compile_seconds']:.1f}s | "
              + (f"jacobi its/step {row['jacobi_step']['cg_iterations_per_step']} step "
                 f"{row['jacobi_step']['seconds_per_step']:.3f}s | " if "jacobi_step" in row
                 else "")
              + f"PPE from zero: jacobi {ppe_row['jacobi']['iterations_from_zero']} its "
              f"{ppe_row['jacobi']['seconds_min']:.3f}s, mg "
              f"{ppe_row['multigrid']['iterations_from_zero']} its "
              f"{ppe_row['multigrid']['seconds_min']:.3f}s "
              f"(x{ppe_row['speedup_jacobi_over_multigrid']:.1f}) "
              f"rss {row['peak_rss_gb_so_far']:.1f} GB", flush=True)
        with open(path, "w") as fh:
            json.dump({"benchmark": "bench_multigrid", "command": " ".join(sys.argv),
                       "machine": machine_info(), "rows": rows}, fh, indent=1)
    return rows


if __name__ == "__main__":
    main()
