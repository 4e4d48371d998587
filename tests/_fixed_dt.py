"""Fixed-step runs that share one compiled program across step counts (temporal-order tests)."""

import jax
import jax.numpy as jnp

from jsph.step import make_stepper


def fixed_dt_runner(case, numerics, t_end):
    """``(run, state0, nbrs0)`` with jit ``run(n, state, nbrs, params) -> (state, ok, visc_res)``:
    n steps of dt = t_end / n to t_end, n a traced argument, so every n runs through one compiled
    program (a rollout per n compiles once per n). The step's own eq-18 dt is replaced through
    ``make_stepper``'s ``dt_reduce`` hook. ``ok``: every step finite and free of neighbour-list
    overflow; ``visc_res``: the largest viscous-solve residual of the run."""
    holder = {}
    st = make_stepper(case, numerics, dt_reduce=lambda dt: holder["dt"])

    def run(n, s, nb, params):
        holder["dt"] = t_end / n  # read while the loop body is traced: a tracer of this program

        def body(_, c):
            carry, ok, vres = c
            carry, d = st.step(carry, params)
            ok = ok & ~jnp.any(d.overflow) & jnp.all(d.finite)
            return carry, ok, jnp.maximum(vres, jnp.max(d.visc_residual))

        init = ((s, nb), jnp.asarray(True), jnp.zeros((), s.u.dtype))
        (s, _), ok, vres = jax.lax.fori_loop(0, n, body, init)
        return s, ok, vres

    s0 = st.init(case.params)
    return jax.jit(run), s0, st.allocate(s0, 4)
