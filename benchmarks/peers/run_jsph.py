"""jsph (this repository) on the peer benchmarks (see README.md): Poiseuille start-up and the
Taylor-Green vortex.

Case: ``jsph.cases.channels.poiseuille(re=1, resolution=R, length=L, t_end=T)`` - H = 1, nu = 1,
F = 8, walls at y = 0 and 1, periodic in x, from rest. Integration: jsph's own adaptive step
(eq-18 CFL/viscous/force limit, default ``Numerics``), advanced by ``stepper.step`` inside one
jitted ``lax.while_loop`` until the first time level t >= T. Compile (lower + compile) is timed
separately; the timed run is the compiled call with ``jax.block_until_ready``.
``--problem tgv``: ``jsph.cases.single_phase.taylor_green(re=100, resolution=R, t_end=T)``
(unit periodic box, started exact on the lattice), errors from ``_common.tgv_errors``.
``--problem cavity``: ``jsph.cases.single_phase.cavity(re=100, resolution=R, t_end=T)`` (walls
on all four sides, lid at u = 1 from rest), errors from ``_common.cavity_errors``.

Usage: python run_jsph.py --resolution 20 [--problem poiseuille|tgv|cavity]
                          [--length 1] [--t-end 0.2] [--set KEY=VALUE] [--out /tmp/jsph.json]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
import warnings

warnings.filterwarnings("ignore", message="scatter inputs have incompatible types")

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _common as C  # noqa: E402

from jsph.cases.channels import poiseuille  # noqa: E402
from jsph.cases.single_phase import cavity, taylor_green  # noqa: E402
from jsph.config import Numerics, apply_overrides, split_overrides  # noqa: E402
from jsph.phases import FLUID, WALL  # noqa: E402
from jsph.provenance import git_info  # noqa: E402
from jsph.step import make_stepper  # noqa: E402


def make_advance(stepper):
    """jit(advance)(state, nbrs, params, t_target) -> ((state, nbrs), (steps, overflow, finite))."""

    def advance(state, nbrs, params, t_target):
        def cond(c):
            (s, _), (k, ovf, fin) = c
            return (s.t < t_target - 1e-12) & ~ovf & fin

        def body(c):
            carry, (k, ovf, fin) = c
            carry, d = stepper.step(carry, params)
            return carry, (k + 1, ovf | d.overflow, fin & d.finite)

        init = ((state, nbrs), (jnp.zeros((), jnp.int32), jnp.zeros((), bool),
                                jnp.ones((), bool)))
        return jax.lax.while_loop(cond, body, init)

    return jax.jit(advance)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--resolution", type=int, default=20)
    ap.add_argument("--length", type=float, default=1.0)
    ap.add_argument("--t-end", type=float, default=0.2)
    ap.add_argument("--out", default=None)
    ap.add_argument("--problem", choices=("poiseuille", "tgv", "cavity"), default="poiseuille")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a jsph.config.Numerics field, e.g. viscous_time=implicit")
    a = ap.parse_args(argv)

    fields = {f.name: getattr(Numerics(), f.name) for f in dataclasses.fields(Numerics)}
    overrides = apply_overrides(fields, split_overrides(a.set), "Numerics")
    numerics = Numerics(**overrides)
    changed = {k: v for k, v in overrides.items() if v != fields[k]}
    if a.problem == "tgv":
        case = taylor_green(re=C.TGV_RE, resolution=a.resolution, t_end=a.t_end,
                            numerics=numerics)
    elif a.problem == "cavity":
        case = cavity(re=C.CAVITY_RE, resolution=a.resolution, t_end=a.t_end, numerics=numerics)
    else:
        case = poiseuille(re=1.0, resolution=a.resolution, length=a.length, t_end=a.t_end,
                          numerics=numerics)
        assert case.info["force"] == C.FORCE and case.info["nu"] == C.NU
    stepper = make_stepper(case, numerics)
    s0 = stepper.init(case.params)
    advance = make_advance(stepper)
    t_target = jnp.asarray(a.t_end, s0.r.dtype)
    extra = 0
    for _ in range(4):
        nbrs = stepper.allocate(s0, extra_capacity=extra)
        t0 = time.perf_counter()
        compiled = advance.lower(s0, nbrs, case.params, t_target).compile()
        t_compile = time.perf_counter() - t0
        with C.Timer() as tm:
            (s, nbrs), (k, ovf, fin) = compiled(s0, nbrs, case.params, t_target)
            jax.block_until_ready(s)
        if not bool(ovf):
            break
        extra = 8 if extra == 0 else 2 * extra
    else:
        raise RuntimeError("neighbour list keeps overflowing")
    if not bool(fin):
        raise RuntimeError("non-finite state")

    fluid = case.kind == FLUID
    t = float(s.t)
    r, u = np.asarray(s.r)[fluid], np.asarray(s.u)[fluid]
    if a.problem == "tgv":
        err = C.tgv_errors(r, u, t)
    elif a.problem == "cavity":
        wall = case.kind == WALL
        err = C.cavity_errors(r, u, np.asarray(s.r)[wall], np.asarray(case.wall_velocity)[wall],
                              case.dp)
    else:
        err = C.l2_error(r[:, 1], u[:, 0], t)
    steps = int(k)
    rec = dict(
        code="jsph", problem=a.problem,
        scheme="ISPH (jsph Numerics" + (f" {changed})" if changed else " defaults)"),
        resolution=a.resolution,
        dx=case.dp, length=a.length, t_end=a.t_end, t_final=t, n_fluid=int(fluid.sum()),
        n_wall=int(case.n - fluid.sum()), n_particles=int(case.n), steps=steps,
        dt_mean=t / steps, compile_seconds=t_compile, wall_seconds=tm.seconds,
        sim_time_per_wall_second=t / tm.seconds,
        particle_steps_per_second=case.n * steps / tm.seconds,
        load_before=tm.load_before, load_after=tm.load_after, neighbour_extra_capacity=extra,
        timing="one jit(lax.while_loop) of stepper.step until t >= t_end; compile excluded",
        precision="float64" if s.r.dtype == jnp.float64 else str(s.r.dtype),
        numerics={**dict(h_factor=numerics.h_factor, gamma=numerics.gamma,
                         cg_tol=numerics.cg_tol), **changed},
        machine=C.machine(), versions=C.versions(["jsph", "jax", "jaxlib", "jax-md", "numpy",
                                                  "equinox"]),
        jax_backend=jax.default_backend(), git=git_info(C.REPO), **err)
    C.emit(rec, a.out)


if __name__ == "__main__":
    main()
