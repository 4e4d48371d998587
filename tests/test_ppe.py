"""Pressure Poisson operator and projection (jsph.ppe, eq 24) on a walled channel.

The operator is assembled for the Poiseuille channel at resolution 10 (100 fluid + 80 wall
particles, periodic in x, walls top and bottom) with the fluid positions randomly perturbed and a
non-uniform rho+, so symmetry cannot come from lattice symmetry alone. N = 180 is small enough to
form the dense matrix and check its spectrum directly.
"""

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jsph import operators, ppe
from jsph.cases import channels
from jsph.cases.box import build_box
from jsph.pairs import pair_geometry
from jsph.phases import FLUID, WALL
from jsph.step import make_rollout, make_stepper

RESOLUTION = 10  # shared with tests/test_channels.py, so eager kernels compile once per session


class Channel(NamedTuple):
    case: object
    pairs: object
    psi: jnp.ndarray
    a: jnp.ndarray
    active: jnp.ndarray
    weights: jnp.ndarray
    dense: np.ndarray  # the operator as an (N, N) matrix


def _apply(ch, x):
    return ppe.ppe_apply(ch.pairs, ch.weights, ch.active, x)


def _matrix(ch):
    return ppe.assemble_ppe(ch.pairs, ch.weights, ch.active)


@pytest.fixture(scope="module")
def channel():
    case = channels.poiseuille(resolution=RESOLUTION)
    st = make_stepper(case)
    s0 = st.init(case.params)
    rng = np.random.default_rng(5)
    fluid = case.kind == FLUID
    r = np.asarray(s0.r).copy()
    r[fluid] += rng.uniform(-0.2, 0.2, (fluid.sum(), 2)) * case.dp  # stays inside [0, 1] in y
    r = jnp.asarray(r)
    nbrs = st.allocate(eqx.tree_at(lambda s: s.r, s0, r))  # host allocation at the moved positions
    pairs = pair_geometry(r, nbrs.idx, st.displacement, st.h)
    n = case.n
    kind = jnp.asarray(case.kind)
    active = kind != WALL
    # as in the stepper: wall particles carry the lattice volume
    psi = operators.number_density(pairs, n, st.h)
    psi = jnp.where(kind == WALL, 1.0 / case.dp**2, psi)
    a = operators.correction_tensor(pairs, psi)
    rho_plus = jnp.asarray(1.0 + 0.2 * rng.random(n))
    w = ppe.ppe_weights(pairs, psi, rho_plus, active)
    dense = np.asarray(jax.vmap(lambda e: ppe.ppe_apply(pairs, w, active, e))(jnp.eye(n))).T
    return Channel(case, pairs, psi, a, active, w, dense)


def test_weights_nonnegative_and_zero_on_walls(channel):
    w = np.asarray(channel.weights)
    assert np.all(w >= 0.0)  # F_ij = dW/dr / r <= 0, so -phi F / (psi psi) >= 0
    act = np.asarray(channel.active)
    i, j = np.asarray(channel.pairs.i), np.asarray(channel.pairs.j)
    assert np.all(w[~(act[i] & act[j])] == 0.0)  # zero-gradient walls: wall pairs dropped
    assert np.sum(w > 0) > 10 * channel.case.n  # and fluid-fluid pairs are really coupled


def test_operator_symmetric_on_random_vectors(channel):
    rng = np.random.default_rng(0)
    for _ in range(5):
        x = jnp.asarray(rng.standard_normal(channel.case.n))
        y = jnp.asarray(rng.standard_normal(channel.case.n))
        lhs, rhs = float(x @ _apply(channel, y)), float(y @ _apply(channel, x))
        scale = float(jnp.linalg.norm(x) * jnp.linalg.norm(_apply(channel, y)))
        # w_ij = w_ji exactly (harmonic mean and F_ij are symmetric), so only summation order
        # differs: measured |x.Ay - y.Ax| ~ 3e-17 of |x| |Ay|; 1e-12 relative.
        assert abs(lhs - rhs) <= 1e-12 * scale


def test_operator_positive_semidefinite(channel):
    rng = np.random.default_rng(1)
    act = np.asarray(channel.active)
    for k in range(6):
        x = rng.standard_normal(channel.case.n)
        if k % 2:
            x = np.where(act, x, 0.0)  # probe the graph-Laplacian block alone
        x = jnp.asarray(x)
        ax = _apply(channel, x)
        # x.Ax = sum_walls x_i^2 + 1/2 sum_ij w_ij (x_i - x_j)^2 >= 0; rounding: -1e-12 |x| |Ax|
        assert float(x @ ax) >= -1e-12 * float(jnp.linalg.norm(x) * jnp.linalg.norm(ax))


def test_dense_spectrum_and_null_space(channel):
    m = channel.dense
    # symmetric as a matrix (measured max |A - A^T| / max |A| = 2.4e-16)
    assert np.abs(m - m.T).max() <= 1e-12 * np.abs(m).max()
    ev = np.linalg.eigvalsh(0.5 * (m + m.T))
    # PSD: smallest eigenvalue is rounding (measured 3e-16 with lambda_max = 1.04)
    assert ev.min() >= -1e-12 * ev.max()
    # the fluid of the periodic channel is one connected graph: exactly one zero mode (the
    # constant), the next eigenvalue is a finite gap (measured 0.042 lambda_max; 1e-3 catches a
    # decoupled particle or a disconnected band, which would add zero modes)
    assert np.sum(ev < 1e-10 * ev.max()) == 1
    assert np.sort(ev)[1] > 1e-3 * ev.max()


def test_constants_in_null_space(channel):
    const = jnp.where(channel.active, 3.7, 0.0)
    # A 1 = sum_j w_ij (1 - 1) = 0 term by term: exactly zero
    assert float(jnp.abs(_apply(channel, const)).max()) <= 1e-12


def test_rhs_consistent_with_null_space(channel):
    rng = np.random.default_rng(2)
    div_u = jnp.asarray(rng.standard_normal(channel.case.n) + 0.5)  # non-zero mean on purpose
    b = ppe.ppe_rhs(div_u, 1e-3, channel.psi, channel.a, channel.active)
    act = np.asarray(channel.active)
    b = np.asarray(b)
    assert np.all(b[~act] == 0.0)
    # orthogonal to the constant mode, so A p = b is solvable: mean removed to rounding
    # (|b| ~ 17, sum of 100 entries: measured 2e-14)
    assert abs(b[act].sum()) <= 1e-10 * np.abs(b).max()


def test_row_layout_equals_pair_form(channel):
    """The ELL matrix of assemble_ppe is the pair-form operator: its product with random vectors
    agrees with ppe_apply to rounding (1e-12 of |A||x|; both sum w (p_i - p_j), in different
    orders, so they differ only by float64 reassociation). The fixture's
    pairs are unsorted (no compaction), which exercises the sorting path; the stepper's compacted
    i-sorted pairs are checked the same way."""
    rng = np.random.default_rng(11)
    A = _matrix(channel)
    assert not bool(A.overflow)
    scale = np.abs(channel.dense).sum(axis=1).max()
    for _ in range(3):
        x = jnp.asarray(rng.standard_normal(channel.case.n))
        ref = np.asarray(_apply(channel, x))
        got = np.asarray(ppe.ppe_matvec(A, x))
        assert np.abs(got - ref).max() <= 1e-12 * scale * float(jnp.abs(x).max())
    # the compacted, sorted buffer of the stepper
    st = make_stepper(channel.case)
    s0 = st.init(channel.case.params)
    nbrs = st.allocate(s0)
    pairs = st.geometry(s0.r, nbrs)
    assert pairs.sorted
    w = ppe.ppe_weights(pairs, channel.psi, jnp.ones(channel.case.n), channel.active)
    A2 = ppe.assemble_ppe(pairs, w, channel.active)
    x = jnp.asarray(rng.standard_normal(channel.case.n))
    ref = np.asarray(ppe.ppe_apply(pairs, w, channel.active, x))
    got = np.asarray(ppe.ppe_matvec(A2, x))
    assert np.abs(got - ref).max() <= 1e-12 * np.abs(ref).max() * 10


def test_float32_product_keeps_its_accuracy_at_a_high_pressure_level(channel):
    """ppe_matvec in float32 against the float64 product of the same (float32-rounded) weights
    and vector, for a smooth pressure on a level of 1e3 (the pressure of a step is fixed up to a
    constant, and its scale over its Laplacian's grows with the resolution). The difference form
    rounds each term of the order of w |p_i - p_j|, so the error stays within a few eps32 (1.2e-7)
    of sum_k w |p_i - p_j| (measured: 0.39 of it, a relative error of 5.6e-8 in A p; bound 2);
    the diagonal form diag p_i - sum w p_j, evaluated here beside it, rounds terms of the order
    of diag |p| (measured: relative error 3.2e-4, 5.8e3 times the difference form's; bound
    1e3). It is what ppe_matvec computed before, and it limits float32 CG to a true residual of
    about eps diag |p| / |b|."""
    A = _matrix(channel)
    x = np.asarray(channel.case.positions)[:, 0]
    y = np.asarray(channel.case.positions)[:, 1]
    p = 1e3 + np.cos(2 * np.pi * x / x.max()) * np.sin(np.pi * y)
    A32 = jax.tree_util.tree_map(
        lambda v: v.astype(jnp.float32) if v.dtype == jnp.float64 else v, A)
    p32 = jnp.asarray(p, jnp.float32)
    A64 = jax.tree_util.tree_map(
        lambda v: v.astype(jnp.float64) if v.dtype == jnp.float32 else v, A32)
    ref = np.asarray(ppe.ppe_matvec(A64, p32.astype(jnp.float64)))
    got = np.asarray(ppe.ppe_matvec(A32, p32), np.float64)
    act = np.asarray(A.active)
    scale = np.asarray(jnp.sum(jnp.abs(A64.w * (p32[:, None] - p32[A64.nbr])), axis=1))
    eps = float(jnp.finfo(jnp.float32).eps)
    err = np.abs(got - ref)[act]
    assert err.max() <= 2 * eps * scale[act].max(), (err.max(), eps * scale[act].max())
    diag_form = np.asarray(jnp.where(A32.unit, p32, A32.diag * p32
                                     - jnp.sum(A32.w * p32[A32.nbr], axis=1)), np.float64)
    err_diag = np.abs(diag_form - ref)[act]
    assert np.linalg.norm(err_diag) > 1e3 * np.linalg.norm(err), (err_diag.max(), err.max())


def test_float32_solve_at_an_unreachable_tolerance_stays_finite(channel):
    """A float32 solve asked for tol 1e-12 (below float32's eps), 1000 iterations: solve_pressure
    raises the tolerance to attainable_tol (8 eps) and keeps CG to the range of A, so it returns
    a pressure whose true residual (float64-evaluated) is at float32's level (measured with the
    right-hand sides of seeds 1-5: 3.8e-7 to 7.0e-7 after 19-20 iterations; bound 1e-5). Plain
    jax CG on the same system, tolerance and preconditioner runs on past that level and breaks
    down (measured: relative residual 2.2 to 12 or NaN, the iterate's mean drifting to 4e7-4e8;
    bound: above 0.1 or not finite)."""
    from jax.scipy.sparse.linalg import cg

    A = jax.tree_util.tree_map(
        lambda v: v.astype(jnp.float32) if v.dtype == jnp.float64 else v, _matrix(channel))
    free = ~np.asarray(A.unit)
    w, nbr = np.asarray(A.w, np.float64), np.asarray(A.nbr)

    def true_residual(p, b):
        p = np.asarray(p, np.float64)
        # a broken-down iterate may hold infinities (measured once: -inf and NaN under XLA's
        # backend at optimisation level 0): the residual is then NaN, not a warning
        with np.errstate(invalid="ignore", over="ignore"):
            ap = np.where(free, np.sum(w * (p[:, None] - p[nbr]), axis=1), p)
            return np.linalg.norm(np.asarray(b, np.float64) - ap) / np.linalg.norm(b)

    rng = np.random.default_rng(1)
    b = rng.standard_normal(channel.case.n)
    b[~free] = 0.0
    b[free] -= b[free].mean()
    b = jnp.asarray(b, jnp.float32)
    x0 = jnp.zeros_like(b)
    p, _ = ppe.solve_pressure(A, b, x0, 1e-12, 1000)
    assert np.all(np.isfinite(np.asarray(p))) and true_residual(p, b) < 1e-5
    raw, _ = cg(lambda x: ppe.ppe_matvec(A, x), b, x0=x0, tol=1e-12, atol=0.0, maxiter=1000,
                M=ppe.jacobi_preconditioner(A))
    bad = true_residual(raw, b)
    assert not np.isfinite(bad) or bad > 0.1, bad


def test_row_layout_overflow_is_flagged(channel):
    """Rows wider than the ELL width are reported (overflow), never silently truncated."""
    counts = np.bincount(np.asarray(channel.pairs.i)[
        np.asarray(channel.pairs.mask & channel.active[channel.pairs.i]
                   & channel.active[channel.pairs.j])], minlength=channel.case.n)
    k = int(counts.max())
    assert not bool(ppe.assemble_ppe(channel.pairs, channel.weights, channel.active, k).overflow)
    assert bool(ppe.assemble_ppe(channel.pairs, channel.weights, channel.active, k - 1).overflow)


def test_cg_solution_residual(channel):
    rng = np.random.default_rng(3)
    div_u = jnp.asarray(rng.standard_normal(channel.case.n))
    b = ppe.ppe_rhs(div_u, 1e-3, channel.psi, channel.a, channel.active)
    tol = 1e-8
    p, res = ppe.solve_pressure(_matrix(channel), b, jnp.zeros(channel.case.n), tol, 1000)
    # CG stops at |r| <= tol |b| (measured 5.2e-9 after 24 iterations)
    assert float(res) <= tol
    true = float(jnp.linalg.norm(_apply(channel, p) - b) / jnp.linalg.norm(b))
    # the reported residual is the true one, recomputed (same rounding, so 1e-3 relative agreement)
    assert abs(true - float(res)) <= 1e-3 * tol + 1e-15
    act = np.asarray(channel.active)
    p = np.asarray(p)
    assert np.all(p[~act] == 0.0)
    assert abs(p[act].mean()) <= 1e-12 * np.abs(p).max()  # pressure level fixed to zero mean
    # against a dense least-squares solve with the same zero mean: the error is bounded by
    # kappa * tol = 2.4e-7 with kappa = lambda_max / lambda_2 = 24 (measured 5.6e-9), so 1e-6
    ref = np.linalg.lstsq(channel.dense, np.asarray(b), rcond=None)[0]
    ref = np.where(act, ref - ref[act].mean(), 0.0)
    assert np.abs(p - ref).max() <= 1e-6 * np.abs(ref).max()


def _random_system(channel, seed):
    """(A, b, zeros) of the channel's PPE with the source of a random divergence field."""
    rng = np.random.default_rng(seed)
    b = ppe.ppe_rhs(jnp.asarray(rng.standard_normal(channel.case.n)), 1e-3, channel.psi,
                    channel.a, channel.active)
    return _matrix(channel), b, jnp.zeros(channel.case.n)


def test_unpreconditioned_cg_reaches_the_same_solution(channel):
    """Numerics(cg_precond='none') solves the same system: with both solves at |r| <= 1e-10 |b|
    and kappa = 24 (test above) the two solutions differ by at most about 2 kappa 1e-10 = 5e-9
    of |p|; 1e-8 allows for rounding."""
    A, b, z = _random_system(channel, 5)
    p1, r1 = ppe.solve_pressure(A, b, z, 1e-10, 1000)
    p2, r2 = ppe.solve_pressure(A, b, z, 1e-10, 1000, jacobi=False)
    assert float(r1) <= 1e-10 and float(r2) <= 1e-10
    assert float(jnp.abs(p1 - p2).max()) <= 1e-8 * float(jnp.abs(p1).max())


def test_cg_warm_start_from_solution(channel):
    rng = np.random.default_rng(4)
    b = ppe.ppe_rhs(jnp.asarray(rng.standard_normal(channel.case.n)), 1e-3, channel.psi,
                    channel.a, channel.active)
    A = _matrix(channel)
    p, _ = ppe.solve_pressure(A, b, jnp.zeros(channel.case.n), 1e-10, 1000)
    k = int(ppe.count_cg_iterations(A, b, p, 1e-8, 1000))
    k0 = int(ppe.count_cg_iterations(A, b, jnp.zeros(channel.case.n), 1e-8, 1000))
    # starting from a solution accurate to 1e-10 the 1e-8 criterion holds at once
    assert k == 0 and k0 > 5


def test_tangent_and_cotangent_solves_do_not_start_from_the_warm_start(channel):
    """Derivatives of a warm-started solve: the tangent system's right-hand side has nothing to
    do with p0, and where it is exactly zero (a parameter that has not reached the flow yet) jax's
    cg(x0=p0) ran on from p0 toward |r| <= 0 and broke down (before 2026-12-18: this test's
    zero-tangent case gave tangents up to 3072 after 1000 iterations where the exact one is 0;
    calibrate_repulsion's slope in tests/test_gradients.py came out NaN under another order of
    the pairs in a row). Linearity gives the exact tangent: d/dtheta of
    A^-1 (theta b) is A^-1 b, to the solves' tolerances (kappa 24 x 1e-8, so 1e-6 of |p|)."""
    A, b, z = _random_system(channel, 6)
    p_ref, _ = ppe.solve_pressure(A, b, z, 1e-10, 1000)
    rng = np.random.default_rng(7)
    warm = 0.9 * p_ref + 0.1 * jnp.abs(p_ref).max() * jnp.asarray(rng.standard_normal(b.shape))
    warm = jnp.where(channel.active, warm, 0.0)
    one = jnp.asarray(1.0)

    def scaled(theta):
        return ppe.solve_pressure(A, theta * b, warm, 1e-8, 1000)[0]

    def untouched(theta):
        return ppe.solve_pressure(A, b + 0.0 * theta, warm, 1e-8, 1000)[0]

    p, dp = jax.jvp(scaled, (one,), (one,))
    scale = float(jnp.abs(p_ref).max())
    assert float(jnp.abs(dp - p_ref).max()) <= 1e-6 * scale
    _, dz = jax.jvp(untouched, (one,), (one,))
    assert bool(jnp.all(dz == 0.0)), "a zero tangent right-hand side must give a zero tangent"
    # reverse mode: d/dtheta sum(c p(theta)) = c . A^-1 b
    c = jnp.asarray(rng.standard_normal(b.shape))
    g = float(jax.grad(lambda th: jnp.vdot(c, scaled(th)))(one))
    assert abs(g - float(jnp.vdot(c, p_ref))) <= 1e-6 * float(jnp.sum(jnp.abs(c))) * scale
    assert float(jax.grad(lambda th: jnp.vdot(c, untouched(th)))(one)) == 0.0


def test_refinement_continues_an_unconverged_solve_and_costs_nothing_after_a_converged_one(
        channel):
    """solve_pressure(refine=k): CG on the true residual after the first CG (Numerics.cg_refine,
    for float32 at large N). Here the first CG is cut off at 6 iterations (far above tol): two
    passes of at most 6 more each must lower the true residual, and the counted iterations grow
    by the passes' own (at most 12). Measured: 7.2e-2 after the first CG, 6.0e-3 and 7.2e-4
    after one and two passes, 18 iterations in all; the bound asked is a factor 10 (every CG
    restart that makes progress gives it here). After a converged first solve a pass takes no
    iteration.
    The corrections carry no derivative, so the gradient equals that of the plain solve."""
    A, b, z = _random_system(channel, 6)
    _, r0 = ppe.solve_pressure(A, b, z, 1e-10, 6)
    _, r2 = ppe.solve_pressure(A, b, z, 1e-10, 6, refine=2)
    assert float(r0) > 1e-4 and float(r2) < 0.1 * float(r0), (r0, r2)
    k0 = int(ppe.count_cg_iterations(A, b, z, 1e-10, 6))
    k2 = int(ppe.count_cg_iterations(A, b, z, 1e-10, 6, refine=2))
    assert k0 == 6 and 6 < k2 <= 18, (k0, k2)
    assert (int(ppe.count_cg_iterations(A, b, z, 1e-8, 1000, refine=1))
            == int(ppe.count_cg_iterations(A, b, z, 1e-8, 1000)))

    def loss(bb, refine):
        p, _ = ppe.solve_pressure(A, bb, z, 1e-10, 1000, refine=refine)
        return jnp.sum(jnp.sin(p))

    g0, g1 = jax.grad(loss)(b, 0), jax.grad(loss)(b, 1)
    assert float(jnp.abs(g1 - g0).max()) <= 1e-9 * float(jnp.abs(g0).max())


def test_projection_in_poiseuille_steps():
    """Ten ISPH steps of the Poiseuille start-up: the corrected velocity is nearly solenoidal.

    div_max (max |div u^{n+1}| over fluid, units U/H) grows from 0 to a measured 2.6e-5 at step 10
    (the corrected gradient (13) and the Laplacian (15) are not exactly adjoint, so div is not
    rounding-level); 1e-4 leaves a 4x margin and is still 1e-4 of the velocity scale U/H = 1.
    """
    case = channels.poiseuille(resolution=RESOLUTION)
    st = make_stepper(case)
    s0 = st.init(case.params)
    nbrs = st.allocate(s0)
    roll = jax.jit(make_rollout(st, 10, checkpoint=False))
    (s, nbrs), d = roll(s0, nbrs, case.params)
    assert bool(jnp.all(d.finite)) and not bool(jnp.any(d.overflow))
    assert int(jnp.sum(d.n_escaped)) == 0
    assert float(jnp.max(d.div_max)) < 1e-4
    # the PPE is solved to the requested tolerance every step (measured max 3.1e-7 with the
    # default cg_tol = 1e-6, 7.7e-9 with 1e-8)
    assert float(jnp.max(d.cg_residual)) < st.numerics.cg_tol
    # the flow has really started, so the small divergence is not trivial (u_max ~ 0.3 at t = 0.044)
    assert float(jnp.max(jnp.abs(s.u[:, 0]))) > 0.1


def test_projection_of_manufactured_field():
    """One projection (eqs 22-25) of u+ = (sin 2 pi x cos 2 pi y, 0) in a fully periodic unit box.

    Its Helmholtz split is exact: the gradient part is (sin kx cos ky, cos kx sin ky) / 2, so the
    projected field must be u_sol = (sin kx cos ky, -cos kx sin ky) / 2. The SPH projection is
    approximate (div of the corrected gradient (13) is not the Laplacian (15); both smooth the mode
    by O((kh)^2), kh = 0.52 at 16 particles per wavelength): measured max |div u| falls to 0.18 of
    its initial value and |u - u_sol| = 0.087 (|u+| <= 1); at 24 particles these are 0.085 and
    0.042, second order, so the bounds 0.25 and 0.12 check the projection works without
    demanding more than the discretisation gives.
    """
    case = build_box("periodic", 1.0, 1.0, 1.0 / 16, 1.0,
                     sides={s: "periodic" for s in ("left", "right", "bottom", "top")})
    st = make_stepper(case)
    s0 = st.init(case.params)
    nbrs = st.allocate(s0)
    pairs = pair_geometry(s0.r, nbrs.idx, st.displacement, st.h)
    n = case.n
    psi = operators.number_density(pairs, n, st.h)
    a = operators.correction_tensor(pairs, psi)
    a_inv = operators.invert_2x2(a)
    active = jnp.ones(n, bool)
    k = 2.0 * np.pi
    x, y = s0.r[:, 0], s0.r[:, 1]
    u = jnp.stack([jnp.sin(k * x) * jnp.cos(k * y), jnp.zeros(n)], axis=-1)
    u_sol = 0.5 * jnp.stack([jnp.sin(k * x) * jnp.cos(k * y), -jnp.cos(k * x) * jnp.sin(k * y)],
                            axis=-1)
    dt = 1e-3
    div0 = operators.divergence(pairs, u, psi, a_inv)
    rho_plus = 1.0 - dt * div0  # eq (23) with rho = 1
    w = ppe.ppe_weights(pairs, psi, rho_plus, active)
    b = ppe.ppe_rhs(div0, dt, psi, a, active)
    p, res = ppe.solve_pressure(ppe.assemble_ppe(pairs, w, active), b, jnp.zeros(n), 1e-10, 2000)
    assert float(res) <= 1e-10
    u1 = u - dt * operators.gradient(pairs, p, psi, a_inv) / rho_plus[:, None]  # eq (25)
    div1 = operators.divergence(pairs, u1, psi, a_inv)
    assert float(jnp.abs(div1).max()) < 0.25 * float(jnp.abs(div0).max())
    assert float(jnp.abs(u1 - u_sol).max()) < 0.12


def test_a_row_coupled_only_at_the_support_edge_is_cut_loose(channel):
    """A fluid particle whose pairs all carry weights of 1e-30 (as at the very edge of the kernel
    support; DDD1 at d/dp 8 had one of 5e-33): assemble_ppe makes it an identity row and drops
    its pairs both ways, so the solve stays well posed. Kept coupled, that row's pressure is of
    order b_i / w (-9e10 in DDD1) and its rounding spoils the residual."""
    act = np.asarray(channel.active)
    i, j = np.asarray(channel.pairs.i), np.asarray(channel.pairs.j)
    k = int(np.flatnonzero(act)[len(np.flatnonzero(act)) // 2])
    touch = (i == k) | (j == k)
    w = jnp.where(jnp.asarray(touch), 1e-30 * channel.weights, channel.weights)
    A = ppe.assemble_ppe(channel.pairs, w, channel.active)
    assert bool(A.unit[k]) and bool(A.active[k])
    assert not np.any(np.asarray(A.nbr)[~np.asarray(A.unit)] == k)  # nobody couples to k
    rng = np.random.default_rng(3)
    b = jnp.where(channel.active, jnp.asarray(rng.standard_normal(channel.case.n)), 0.0)
    p, res = ppe.solve_pressure(A, b, jnp.zeros(channel.case.n), 1e-8, 1000)
    assert float(res) <= 1e-7  # 10x the tolerance: the reported residual is the true one
    assert float(jnp.max(jnp.abs(p))) < 1e3 * float(jnp.max(jnp.abs(b)))
