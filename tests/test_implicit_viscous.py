"""The implicit viscous predictor (``Numerics(viscous_time='implicit')``, beyond the paper's
explicit eq 21): its time order, its accuracy at the advective step, and exact gradients through
the BiCGSTAB solve (float64)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _fixed_dt import fixed_dt_runner

from jsph import analytic
from jsph.calibrate import set_param, trajectory_fn
from jsph.cases import channels
from jsph.cases.box import build_box
from jsph.config import Numerics
from jsph.phases import FLUID
from jsph.step import make_rollout, make_stepper


def _couette_runs(theta, step_counts, t_end=0.1, resolution=10):
    """Couette start-up (Re 1, moving top wall) with fixed steps t_end / n for each n of
    ``step_counts``, all through one compiled program (``fixed_dt_runner``). The eq-18 limits
    (advective 0.25 h / 1 = 0.033, no force limit, no viscous limit for the implicit step) stay
    above every step used. Backward Euler runs with the Jacobi preconditioner, Crank-Nicolson
    without, so that both solver paths are exercised."""
    num = Numerics(time_scheme="paper", viscous_time="implicit", viscous_theta=theta,
                   visc_tol=1e-12, cg_tol=1e-10,
                   visc_precond="jacobi" if theta == 1.0 else "none")
    case = channels.couette(re=1.0, resolution=resolution, numerics=num)
    run, s0, nb0 = fixed_dt_runner(case, num, t_end)
    out = []
    for n in step_counts:
        s, ok, visc_res = run(jnp.asarray(n), s0, nb0, case.params)
        assert bool(ok)
        assert float(s.t) == pytest.approx(t_end, rel=1e-9)
        assert float(visc_res) < 1e-10  # the solve converged (measured ~1e-12)
        out.append(np.asarray(s.u)[case.kind == FLUID])
    assert run._cache_size() == 1
    return out


@pytest.mark.parametrize("theta, low, high", [(0.5, 3.5, 5.0), (1.0, 1.8, 2.6)])
def test_time_error_has_the_order_of_the_theta_scheme(theta, low, high):
    # Same particles, same initial state; only dt changes, so the difference to a run of 160
    # steps is the time error (up to that run's own, 1/64 or 1/16 of the 20-step one's).
    # Measured against 256 steps: theta 0.5 (Crank-Nicolson) errors 1.9e-4, 4.8e-5, 1.1e-5 at
    # 10, 20, 40 steps (ratios 4.0, 4.5: second order); theta 1 (backward Euler) 6.0e-3,
    # 2.9e-3, 1.3e-3 (ratios 2.1, 2.2: first order). The bounds bracket 4 and 2 with room for
    # the pressure-splitting and shifting terms that also vary with dt.
    ref, u10, u20 = _couette_runs(theta, (160, 10, 20))
    err = [np.sqrt(np.mean((u - ref) ** 2)) for u in (u10, u20)]
    assert low < err[0] / err[1] < high, err


def test_poiseuille_at_the_advective_step_matches_the_series():
    # Poiseuille start-up at 20 particles across H, Re = 1, to t = 0.2. The explicit step takes
    # 181 steps (viscous limit of eq 18) to an L2 error of 0.49 % of the peak speed; implicit
    # Crank-Nicolson takes 9 (advective and force limits; measured L2 0.49 %, 2026-12-16). The
    # bound 1 % is the accuracy required of the explicit run in test_channels at this resolution.
    num = Numerics(time_scheme="paper", viscous_time="implicit")
    case = channels.poiseuille(re=1.0, resolution=20, numerics=num)
    st = make_stepper(case, num)
    s = st.init(case.params)
    nbrs = st.allocate(s)
    roll = jax.jit(make_rollout(st, 1, checkpoint=False))
    steps = 0
    while float(s.t) < 0.2:
        (s, nbrs), d = roll(s, nbrs, case.params)
        steps += 1
        assert bool(d.finite.all()) and not bool(d.overflow.any())
        assert float(d.visc_residual.max()) < 100 * num.visc_tol
    fluid = case.kind == FLUID
    y, ux = np.asarray(s.r)[fluid, 1], np.asarray(s.u)[fluid, 0]
    t = float(s.t)
    exact = analytic.poiseuille_startup(y, t, height=1.0, force=8.0, nu=1.0)
    peak = np.abs(analytic.poiseuille_startup(np.linspace(0, 1, 401), t, 1.0, 8.0, 1.0)).max()
    err = np.sqrt(np.mean((ux - exact) ** 2)) / peak
    assert err < 0.01, err
    assert steps <= 181 // 10, steps  # at least 10x fewer steps than the explicit run


def test_gradient_through_the_implicit_solve_matches_finite_differences():
    # a settling disc (V = 10) for 4 steps: the loss depends on V only through the viscous
    # operator, which the implicit step inverts; BiCGSTAB's adjoint solve (custom_linear_solve)
    # must give the finite-difference slope. Tolerances as in test_gradients (1e-3 against
    # central differences of step 1e-3; forward vs reverse mode limited by the solver
    # tolerances, here visc_tol 1e-10 and cg_tol 1e-6: 1e-5).
    disc = ({"shape": "disc", "center": (2.0, 3.0), "radius": 0.5, "V": 10.0, "D": 1.5},)
    walls = {s: "wall" for s in ("left", "right", "bottom", "top")}
    case = build_box("grad", 4.0, 5.0, 1 / 6, 39.1, walls, gravity=(0.0, -1.0), bodies=disc)
    num = Numerics(time_scheme="paper", viscous_time="implicit", visc_tol=1e-10)
    _, nbrs, f = trajectory_fn(case, num, 4)

    def loss(v):
        (s, _), _ = f(set_param(case.params, "viscosity_ratio", v), nbrs)
        return 100.0 * s.body_u[0, 1] + s.body_x[0, 1]

    x0 = jnp.asarray(10.0)
    vg = jax.jit(jax.value_and_grad(loss))  # primal values from the same program: one compile
    gv = float(vg(x0)[1])
    fd = float((vg(x0 + 1e-3)[0] - vg(x0 - 1e-3)[0]) / 2e-3)
    jv = float(jax.jit(lambda x: jax.jvp(loss, (x,), (jnp.ones_like(x),))[1])(x0))
    assert abs(gv - fd) <= 1e-3 * abs(fd), (gv, fd)
    assert abs(gv - jv) <= 1e-5 * abs(jv), (gv, jv)
    assert abs(gv) > 1e-4  # the trajectory does depend on V
