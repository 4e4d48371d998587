"""The true residual of the float32 pressure solve, evaluated in float64 on the host.

The bench_million channel (``bench_million.channel_case``: height 1, ``--resolution`` across,
periodic, the steady profile plus a divergent perturbation of amplitude ``--perturbation``) at
``--particles``, ``--steps`` steps of ``Numerics(count_cg=True)`` in float32 through
``jsph.runner.make_advance``. Every call of ``jsph.ppe.solve_pressure`` in the step is wrapped:
its matrix (rows ``nbr``, weights ``w``, the identity rows), right-hand side and returned
pressure go to the host (``jax.debug.callback``), where NumPy evaluates |b - A p| / |b| in
float64 on the float32 values, independently of the code's own float32 product. Beside it: the
residual the step reports (evaluated by the code in float32), and eps32 diag |p| / |b|, the
rounding level of a product in diagonal form (diag p_i - sum w p_j).

Run it once per checkout to compare two versions of the matrix product (``PYTHONPATH`` pointing
at the other checkout). Writes ``results/f32_residual_<machine>.json``, merging rows by
(commit, dirty flag, particles, perturbation, refinement passes).

Usage: python benchmarks/bench_f32_residual.py [--particles 50000] [--perturbation 0.01,0]
       [--steps 1] [--resolution 40] [--refine 0] [--machine cpu2core]
"""

from __future__ import annotations

import argparse
import json
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)


def float64_residual(nbr, w, active, b, p):
    """|b - A p| / |b| in float64 of the float32 operator: rows with no weight (and inactive rows)
    are the identity, the others sum_k w_ik (p_i - p_nbr)."""
    import numpy as np

    w = np.asarray(w, np.float64)
    p = np.asarray(p, np.float64)
    b = np.asarray(b, np.float64)
    nbr = np.asarray(nbr)
    coupled = np.asarray(active) & (w.sum(axis=1) > 0)
    ap = np.where(coupled, np.sum(w * (p[:, None] - p[nbr]), axis=1), p)
    diag = np.where(coupled, w.sum(axis=1), 1.0)
    bn = np.linalg.norm(b)
    eps = float(np.finfo(np.float32).eps)
    return (float(np.linalg.norm(b - ap) / bn),
            float(eps * np.linalg.norm(diag * p) / bn),
            float(eps * np.linalg.norm(np.sum(np.abs(w * (p[:, None] - p[nbr])), axis=1)) / bn))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--particles", type=int, default=50_000)
    ap.add_argument("--perturbation", default="0.01,0")
    ap.add_argument("--steps", type=int, default=1)
    ap.add_argument("--resolution", type=int, default=40)
    ap.add_argument("--refine", type=int, default=0, help="Numerics.cg_refine")
    ap.add_argument("--machine", default="cpu2core")
    a = ap.parse_args(argv)

    import jax

    jax.config.update("jax_enable_x64", False)
    import jax.numpy as jnp
    import numpy as np

    import jsph
    from jsph import ppe
    from jsph.config import Numerics
    from jsph.provenance import git_info
    from jsph.runner import make_advance
    from jsph.step import make_stepper

    # isort: off
    from bench_million import channel_case  # after jsph: it puts this checkout first on sys.path
    # isort: on

    records = []
    original = ppe.solve_pressure

    def wrapped(A, b, p0, *args, **kwargs):
        p, rel = original(A, b, p0, *args, **kwargs)
        jax.debug.callback(lambda *v: records.append(float64_residual(*v)),
                           A.nbr, A.w, A.active, b, p)
        return p, rel

    ppe.solve_pressure = wrapped
    root = os.path.dirname(os.path.dirname(os.path.abspath(jsph.__file__)))
    git = git_info(root)
    rows = []
    for amp in [float(x) for x in a.perturbation.split(",")]:
        records.clear()
        num = Numerics(count_cg=True, cg_refine=a.refine)
        case = channel_case(a.particles, a.resolution, amp, num)
        st = make_stepper(case, num)
        s0 = st.init(case.params)
        nb = st.allocate(s0)
        adv = make_advance(st, a.steps)
        (s, _), d = adv(s0, nb, case.params, jnp.asarray(1e9, s0.r.dtype), st.arrays)
        jax.block_until_ready(s.u)
        jax.effects_barrier()
        row = {"commit": git.get("commit"), "jsph_dirty": git.get("jsph_dirty"),
               "n_particles": case.n,
               "perturbation": amp, "steps": a.steps, "precision": "float32",
               "cg_tol": num.cg_tol, "cg_refine": num.cg_refine,
               "cg_iterations": np.asarray(d.cg_iterations).tolist(),
               "reported_residual_float32": np.asarray(d.cg_residual).tolist(),
               "solves": [{"residual_float64_evaluated": r, "eps_diag_p_over_b": e1,
                           "eps_sum_w_dp_over_b": e2} for r, e1, e2 in records]}
        print(json.dumps(row), flush=True)
        rows.append(row)
    path = os.path.join(HERE, "results", f"f32_residual_{a.machine}.json")
    old = json.load(open(path))["rows"] if os.path.exists(path) else []
    key = lambda r: (r["commit"], r["jsph_dirty"], r["n_particles"], r["perturbation"],  # noqa: E731
                     r["cg_refine"])
    merged = {key(r): r for r in old + rows}
    with open(path, "w") as fh:
        json.dump({"benchmark": "bench_f32_residual", "command": " ".join(["python"] + sys.argv),
                   "rows": list(merged.values())}, fh, indent=2)


if __name__ == "__main__":
    sys.exit(main())
