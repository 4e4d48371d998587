"""One step of the periodic Poiseuille channel at about a million particles, on this machine.

The channel of ``bench_core.py`` (height 1, 40 particles across it, 4 wall layers top and bottom,
started from the steady profile u = 4 y (1 - y) with the driving body force, plus a divergent
perturbation of amplitude ``--perturbation`` (default 0.01: u_x += a cos(6 pi y) sin(2 pi x),
u_y += a sin(8 pi x) sin(pi y)), periodic length chosen for ``--particles``; default
``Numerics()`` with ``count_cg=True`` (the step's diagnostics carry its CG iteration count;
counting re-runs the solve from the same warm start, which the step time below includes) and
``cg_refine`` = ``--refine`` (default 1). ``jsph.runner.make_advance`` chunks of ``--steps``
steps: the first call (trace, compile, run) with the backend compile seconds from JAX's compile
events, then a second call timed; peak resident memory of the process (``ru_maxrss``) after
each stage.

Why the perturbation: from the steady profile alone the divergence of eq (24)'s source is
roundoff (|b| ~ 2e-4 against 6 with a = 0.01, 50k particles), and a relative residual of it
measures the float32 matvec's rounding, not the solver (at 50k: 3.4e-5 evaluated in float64,
with eps |diag p| / |b| = 2.3e-5; the first version of this benchmark reported 0.16 at 999 984
particles from that start, not compared with eps |diag p| there). With a = 0.01 a float32
step reached a float64-evaluated relative residual of 1.4e-6 / 4.2e-6 in 12 / 13 iterations at
250k particles (2026-12-17, a probe outside this file).

Usage: python benchmarks/bench_million.py [--particles 1000000] [--precision float32]
       [--steps 1] [--machine cpu2core]
       [--perturbation 0.01] [--refine 1]
Writes benchmarks/results/million_<machine>_<precision>.json.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)


def _rss_gb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2


def _initial_velocity(q, amplitude):
    """Steady Poiseuille profile plus a divergent perturbation (see the module docstring)."""
    import numpy as np

    x, y = q[:, 0], q[:, 1]
    ux = 4.0 * y * (1.0 - y) + amplitude * np.cos(6 * np.pi * y) * np.sin(2 * np.pi * x)
    uy = amplitude * np.sin(8 * np.pi * x) * np.sin(np.pi * y)
    return np.stack([ux, uy], axis=-1)


def channel_case(particles, resolution, amplitude=0.0, numerics=None):
    """The bench_core channel (height 1, ``resolution`` across, 4 wall layers top and bottom,
    periodic in x) of about ``particles`` particles, started from :func:`_initial_velocity`."""
    from jsph.cases.box import build_box

    length = max(int(round(particles / (resolution + 2 * 4))), 8) / resolution
    return build_box(
        "poiseuille", length, 1.0, 1.0 / resolution, 1.0,
        sides={"left": "periodic", "right": "periodic", "bottom": "wall", "top": "wall"},
        body_force=(8.0, 0.0), t_end=1.0, numerics=numerics,
        initial_velocity=lambda q: _initial_velocity(q, amplitude))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--particles", type=int, default=1_000_000)
    ap.add_argument("--precision", default="float32", choices=("float32", "float64"))
    ap.add_argument("--steps", type=int, default=1)
    ap.add_argument("--resolution", type=int, default=40)
    ap.add_argument("--machine", default="cpu2core")
    ap.add_argument("--perturbation", type=float, default=0.01)
    ap.add_argument("--refine", type=int, default=1, help="Numerics.cg_refine")
    a = ap.parse_args(argv)
    import jax

    jax.config.update("jax_enable_x64", a.precision == "float64")
    import jax.numpy as jnp
    import numpy as np
    from bench_compile import _timed

    from jsph.config import Numerics
    from jsph.provenance import git_info, machine_info
    from jsph.runner import make_advance
    from jsph.step import make_stepper

    num = Numerics(count_cg=True, cg_refine=a.refine)
    out = {"benchmark": "bench_million", "command": " ".join(["python"] + sys.argv),
           "precision": a.precision, "git": git_info(os.path.dirname(HERE)),
           "machine": machine_info(), "numerics": f"Numerics(count_cg=True, cg_refine={a.refine})"}
    t0 = time.perf_counter()
    case = channel_case(a.particles, a.resolution, a.perturbation, num)
    out.update(perturbation=a.perturbation, n_particles=case.n, length=float(case.box[0]),
               build_seconds=time.perf_counter() - t0,
               rss_gb_after_build=_rss_gb(), preconditioner=num.preconditioner(case.n))
    print(json.dumps(out), flush=True)
    st = make_stepper(case, num)
    t0 = time.perf_counter()
    s0 = st.init(case.params)
    nb = st.allocate(s0)
    out.update(init_and_allocate_seconds=time.perf_counter() - t0, slots=int(nb.idx.shape[1]),
               rss_gb_after_allocate=_rss_gb())
    print(json.dumps(out), flush=True)
    adv = make_advance(st, a.steps)
    s, d, timing = _timed(adv, (s0, nb, case.params, jnp.asarray(1e9, s0.r.dtype), st.arrays),
                          a.steps)
    out.update(timing)
    out.update(particle_steps_per_second=case.n / timing["seconds_per_step"],
               cg_iterations=np.asarray(d.cg_iterations).tolist(),
               cg_residual=np.asarray(d.cg_residual).tolist(),
               overflow=bool(np.any(np.asarray(d.overflow))),
               finite=bool(np.all(np.asarray(d.finite))),
               u_max=float(np.max(np.asarray(d.u_max))),
               peak_rss_gb=_rss_gb())
    print(json.dumps(out), flush=True)
    path = os.path.join(HERE, "results", f"million_{a.machine}_{a.precision}.json")
    with open(path, "w") as fh:
        json.dump(out, fh, indent=2)


if __name__ == "__main__":
    sys.exit(main())
