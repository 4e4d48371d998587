"""Corrected SPH operators (jsph.operators, eqs 13-17) on Cartesian lattices.

A 28 x 28 lattice (dp = 1, h = 1.33 dp as in Numerics) sits in a periodic jax-md box padded by more
than the cutoff, so nothing wraps: the lattice has free edges. "inner" particles have their whole
support 3h inside the lattice (enough for the gradient, exact anyway); "deep" particles also have
complete supports around every neighbour, so the psi_j in eqs (15) and (17) take the bulk value:
a and the Laplacian need that (measured: a_xx moves from 1.00087 to 1.00097 one support from an
edge, and to 1.002 at an inner corner). Quadratic test fields need that (they are not
periodic). All fields share one lattice size, so eager JAX compiles each primitive only once.
"""

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
import pytest

from jsph import kernels, operators
from jsph.pairs import make_neighbor_fns, make_space, pair_geometry

DP = 1.0
H = 1.33 * DP
M = 28  # particles per side
SUPPORT = kernels.QUINTIC_SUPPORT * H
PAD = SUPPORT + 2.0 * DP
BOX = np.array([M * DP + 2 * PAD, M * DP + 2 * PAD])


class Geo(NamedTuple):
    pos: np.ndarray
    pairs: object
    psi: jnp.ndarray
    a: jnp.ndarray
    a_inv: jnp.ndarray
    inner: np.ndarray
    deep: np.ndarray


def _lattice():
    g = PAD + (np.arange(M) + 0.5) * DP
    x, y = np.meshgrid(g, g)
    return np.stack([x.ravel(), y.ravel()], axis=-1)


def _geometry(pos):
    displacement, _ = make_space(BOX, (True, True))
    fns = make_neighbor_fns(displacement, BOX, SUPPORT, 0.5 * DP)
    nbrs = fns.allocate(jnp.asarray(pos))
    assert not bool(nbrs.did_buffer_overflow)
    pairs = pair_geometry(jnp.asarray(pos), nbrs.idx, displacement, H)
    n = pos.shape[0]
    psi = operators.number_density(pairs, n, H)
    a = operators.correction_tensor(pairs, psi)
    return pairs, psi, a, operators.invert_2x2(a)


def _interior(pos, margin=SUPPORT):
    lo, hi = PAD + margin, PAD + M * DP - margin
    return np.all((pos > lo) & (pos < hi), axis=1)


@pytest.fixture(scope="module")
def lattice():
    pos = _lattice()
    pairs, psi, a, a_inv = _geometry(pos)
    inner = _interior(pos)
    assert inner.sum() == 20 * 20  # rows 4..23: centres (k + 1/2) dp farther than 3h = 3.99 dp
    deep = _interior(pos, 2 * SUPPORT)
    assert deep.sum() == 12 * 12  # rows 8..19: farther than 6h = 7.98 dp
    return Geo(pos, pairs, psi, a, a_inv, inner, deep)


@pytest.fixture(scope="module")
def perturbed():
    rng = np.random.default_rng(42)
    pos = _lattice() + rng.uniform(-0.25 * DP, 0.25 * DP, (M * M, 2))
    pairs, psi, a, a_inv = _geometry(pos)
    return Geo(pos, pairs, psi, a, a_inv, _interior(pos), _interior(pos, 2 * SUPPORT))


def test_number_density_is_lattice_density(lattice):
    pos, pairs, psi, a, a_inv, inner, deep = lattice
    # sum_j W_ij on a lattice is a midpoint rule for int W dA = 1 at spacing dp = h / 1.33:
    # measured psi dp^2 = 1 - 1.0e-5 in the interior, so 1e-4.
    np.testing.assert_allclose(np.asarray(psi)[inner] * DP**2, 1.0, atol=1e-4)


def test_correction_tensor_is_identity_on_lattice(lattice):
    pos, pairs, psi, a, a_inv, inner, deep = lattice
    a = np.asarray(a)[deep]
    # the lattice sum of r_ji (x) grad_i W / psi_j approximates int (-s) (x) grad W(s) ds = I (by
    # parts); the midpoint-rule error at h = 1.33 dp is measured 8.7e-4 on the diagonal, so 2e-3.
    np.testing.assert_allclose(a[:, 0, 0], 1.0, atol=2e-3)
    np.testing.assert_allclose(a[:, 1, 1], 1.0, atol=2e-3)
    # off-diagonal terms cancel exactly by the lattice's mirror symmetry: rounding only
    assert np.abs(a[:, 0, 1]).max() < 1e-12
    assert np.abs(a[:, 1, 0]).max() < 1e-12
    # x <-> y symmetry of the square lattice: a_xx = a_yy to rounding, equal at all deep particles
    assert np.abs(a[:, 0, 0] - a[:, 1, 1]).max() < 1e-12
    assert np.ptp(a[:, 0, 0]) < 1e-12


@pytest.mark.parametrize("geom", ["lattice", "perturbed"])
def test_gradient_exact_on_linear_fields(geom, request):
    pos, pairs, psi, a, a_inv, inner, deep = request.getfixturevalue(geom)
    g = np.array([0.7, -1.9])
    f = jnp.asarray(3.0 + pos @ g)
    grad = np.asarray(operators.gradient(pairs, f, psi, a_inv))
    # The correction a^{-T} makes eq (13) exact for linear fields on any particle arrangement: the
    # error is rounding in sums of ~50 terms of size |g| x ~ 30 (measured 7e-15), so 1e-10.
    np.testing.assert_allclose(grad[inner], np.broadcast_to(g, grad[inner].shape), rtol=0,
                               atol=1e-10)
    # the correction is built per particle, so it is exact at the free edges too (a is invertible
    # there; only the neighbours are one-sided)
    np.testing.assert_allclose(grad, np.broadcast_to(g, grad.shape), rtol=0, atol=1e-10)


@pytest.mark.parametrize("geom", ["lattice", "perturbed"])
def test_velocity_gradient_and_divergence_exact_on_linear_fields(geom, request):
    pos, pairs, psi, a, a_inv, inner, deep = request.getfixturevalue(geom)
    grad_u = np.array([[0.3, -1.1], [2.0, 0.45]])  # G^{mk} = du^m / dx^k
    u = jnp.asarray(np.array([0.5, -0.2]) + pos @ grad_u.T)
    g = np.asarray(operators.velocity_gradient(pairs, u, psi, a_inv))
    div = np.asarray(operators.divergence(pairs, u, psi, a_inv))
    # exact for linear fields, as for the scalar gradient: rounding only (measured 3e-15)
    np.testing.assert_allclose(g[inner], np.broadcast_to(grad_u, g[inner].shape), atol=1e-10)
    np.testing.assert_allclose(div[inner], np.trace(grad_u), atol=1e-10)


def _quadratic(pos):
    x, y = pos[:, 0] - BOX[0] / 2, pos[:, 1] - BOX[1] / 2
    f = 1.0 + 0.3 * x - 0.2 * y + 0.5 * x * x + 0.8 * x * y + 1.5 * y * y
    return jnp.asarray(f), 2 * 0.5 + 2 * 1.5  # field and its exact Laplacian (= 4)


def test_scalar_laplacian_of_quadratic(lattice):
    pos, pairs, psi, a, a_inv, inner, deep = lattice
    f, exact = _quadratic(pos)
    n = pos.shape[0]
    lap = np.asarray(operators.scalar_laplacian(pairs, f, jnp.ones(n), psi, a))[deep]
    # On a lattice eq (15) with the constant 8 gives 2 alpha / (1 + alpha) tr(H) exactly for a
    # quadratic (alpha = a_xx): the relative error is (1 - alpha) / (1 + alpha), measured 4.36e-4
    # (alpha = 1.00087); 1e-3 relative. A wrong constant (e.g. 4 or 2 dim) would be off by >= 50 %.
    np.testing.assert_allclose(lap, exact, rtol=1e-3)
    alpha = np.asarray(a)[deep, 0, 0]
    # and the identity itself holds to rounding (the cross term 0.8 xy has no lattice moment)
    np.testing.assert_allclose(lap, 2 * alpha / (1 + alpha) * exact, rtol=1e-10)


def test_scalar_laplacian_scales_with_constant_phi(lattice):
    pos, pairs, psi, a, a_inv, inner, deep = lattice
    f, exact = _quadratic(pos)
    n = pos.shape[0]
    base = operators.scalar_laplacian(pairs, f, jnp.ones(n), psi, a)
    scaled = operators.scalar_laplacian(pairs, f, jnp.full(n, 7.5), psi, a)
    # harmonic mean of equal values is that value, so div(7.5 grad f) = 7.5 lap f to rounding
    np.testing.assert_allclose(np.asarray(scaled), 7.5 * np.asarray(base), rtol=1e-12, atol=1e-12)


def test_scalar_laplacian_of_linear_field_vanishes(lattice):
    pos, pairs, psi, a, a_inv, inner, deep = lattice
    f = jnp.asarray(2.0 + pos @ np.array([1.3, -0.4]))
    n = pos.shape[0]
    lap = np.asarray(operators.scalar_laplacian(pairs, f, jnp.ones(n), psi, a))[deep]
    # (f_i - f_j) is odd in x_ij and the lattice is symmetric, so the sum cancels: rounding of
    # terms ~ |grad f| 4 dp / dp^2 ~ 5, measured 6e-15, so 1e-10.
    assert np.abs(lap).max() < 1e-10


def test_vector_laplacian_of_quadratic(lattice):
    pos, pairs, psi, a, a_inv, inner, deep = lattice
    x, y = pos[:, 0] - BOX[0] / 2, pos[:, 1] - BOX[1] / 2
    u = jnp.asarray(np.stack([x * x - 0.5 * x * y + 2.0, 0.25 * y * y + 3.0 * x * x - y], axis=-1))
    exact = np.array([2.0, 0.5 + 6.0])
    n = pos.shape[0]
    lap = np.asarray(operators.vector_laplacian(pairs, u, jnp.ones(n), psi, a))[deep]
    # component-wise eq (15): same 2 alpha / (1 + alpha) factor, so the same 1e-3 relative bound
    np.testing.assert_allclose(lap, np.broadcast_to(exact, lap.shape), rtol=1e-3)
    # and each component equals the scalar operator applied to it (rounding)
    for m in range(2):
        s = np.asarray(operators.scalar_laplacian(pairs, u[:, m], jnp.ones(n), psi, a))[deep]
        np.testing.assert_allclose(lap[:, m], s, rtol=1e-12, atol=1e-12)


def test_central_vector_laplacian_of_divergence_free_quadratic(lattice, perturbed):
    """Eq (14) central form: lap u + 2 grad div u; for div u = 0 it is the Laplacian."""
    for geom in (lattice, perturbed):
        pos, pairs, psi, a, a_inv, inner, deep = geom
        x, y = pos[:, 0] - BOX[0] / 2, pos[:, 1] - BOX[1] / 2
        u = jnp.asarray(np.stack([x * x + y * y, x * x - 2.0 * x * y], axis=-1))  # div u = 0
        n = pos.shape[0]
        lap = np.asarray(operators.vector_laplacian_central(pairs, u, jnp.ones(n), psi, a_inv))
        lap = lap[deep].mean(axis=0)
        # exact (4, 2). The fourth kernel moment is not isotropic on the square lattice: measured
        # (4.22, 1.89), i.e. 5.5 % off per component; 8 % bounds it on the lattice and with the
        # 0.25 dp perturbation (mean over the deep interior).
        np.testing.assert_allclose(lap, [4.0, 2.0], rtol=0.08)


def test_central_vector_laplacian_annuls_rigid_motion_and_conserves_angular_momentum(perturbed):
    pos, pairs, psi, a, a_inv, inner, deep = perturbed
    n = pos.shape[0]
    c = np.asarray(BOX) / 2
    rel = pos - c
    rigid = jnp.asarray(np.stack([0.3 - 0.7 * rel[:, 1], -1.1 + 0.7 * rel[:, 0]], axis=-1))
    phi = jnp.asarray(1.0 + 99.0 * (np.hypot(rel[:, 0], rel[:, 1]) < 5.0))  # a viscosity jump
    lap = np.asarray(operators.vector_laplacian_central(pairs, rigid, phi, psi, jnp.broadcast_to(
        jnp.eye(2), (n, 2, 2))))
    # every pair term carries (u_i - u_j) . r_ij = 0 for a rigid motion: zero up to rounding
    assert np.abs(lap).max() < 1e-9
    # any field: with a = I the pair forces are central, so the volume-weighted torque of the
    # term vanishes (up to the 1/psi_j asymmetry of the pair weights; scaled to psi_j = psi_i here)
    rng = np.random.default_rng(1)
    u = jnp.asarray(rng.normal(size=(n, 2)))
    psi1 = jnp.full(n, float(psi.mean()))
    f = np.asarray(operators.vector_laplacian_central(
        pairs, u, phi, psi1, jnp.broadcast_to(jnp.eye(2), (n, 2, 2)))) / float(psi.mean())
    torque = np.sum(rel[:, 0] * f[:, 1] - rel[:, 1] * f[:, 0])
    scale = np.sum(np.abs(rel[:, 0] * f[:, 1]) + np.abs(rel[:, 1] * f[:, 0]))
    assert abs(torque) < 1e-12 * scale
    # while the per-component form (15) does not annul a rigid rotation across the jump
    comp = np.asarray(operators.vector_laplacian(pairs, rigid, phi, psi, a))
    assert np.abs(comp).max() > 1.0


def test_hybrid_viscous_term_is_the_row_selection_of_the_two_forms(perturbed):
    """One pass (vector_laplacian_hybrid) equals computing both forms and selecting per row,
    bit for bit: every row's pair terms and their order of summation are the same."""
    pos, pairs, psi, a, a_inv, inner, deep = perturbed
    n = pos.shape[0]
    rng = np.random.default_rng(5)
    u = jnp.asarray(rng.normal(size=(n, 2)))
    phi = jnp.asarray(1.0 + 99.0 * rng.random(n))
    pw = jnp.asarray((rng.random(pairs.i.shape[0]) > 0.2).astype(float))
    rows = jnp.asarray(rng.random(n) > 0.5)
    both = np.where(np.asarray(rows)[:, None],
                    operators.vector_laplacian_central(pairs, u, phi, psi, a_inv, pair_weight=pw),
                    operators.vector_laplacian(pairs, u, phi, psi, a, pair_weight=pw))
    one = operators.vector_laplacian_hybrid(pairs, u, phi, psi, a, a_inv, rows, pair_weight=pw)
    np.testing.assert_array_equal(np.asarray(one), both)


def test_viscous_diagonals_are_the_diagonals_of_the_operators(perturbed):
    """vector_laplacian(_central)_diagonal (the implicit viscous step's Jacobi preconditioner)
    against the operator applied to unit vectors, with a random viscosity and pair weights."""
    import jax

    pos, pairs, psi, a, a_inv, inner, deep = perturbed
    n = pos.shape[0]
    rng = np.random.default_rng(3)
    phi = jnp.asarray(1.0 + 99.0 * rng.random(n))
    pw = jnp.asarray((rng.random(pairs.i.shape[0]) > 0.2).astype(float))
    # probe particles 9 dp apart (> 2 supports): a unit tangent on all of them at once gives
    # each probe its own diagonal entry, untouched by the other probes
    g = np.arange(2, M, 9)
    probes = (g[:, None] * M + g[None, :]).ravel()
    for m in (0, 1):
        e = jnp.zeros((n, 2)).at[probes, m].set(1.0)
        for op, diag in (
            (lambda u: operators.vector_laplacian(pairs, u, phi, psi, a, pair_weight=pw),
             operators.vector_laplacian_diagonal(pairs, phi, psi, a, pair_weight=pw)),
            (lambda u: operators.vector_laplacian_central(pairs, u, phi, psi, a_inv,
                                                          pair_weight=pw),
             operators.vector_laplacian_central_diagonal(pairs, phi, psi, a_inv,
                                                         pair_weight=pw))):
            col = np.asarray(jax.jvp(op, (jnp.zeros((n, 2)),), (e,))[1])[probes, m]
            want = np.asarray(diag)[probes, m]
            assert np.all(want < 0)  # a dissipative operator: negative diagonal
            np.testing.assert_allclose(want, col, rtol=1e-12)


def test_harmonic_mean():
    a = jnp.asarray([1.0, 1.0, 100.0, 0.3, 2.0])
    b = jnp.asarray([1.0, 100.0, 1.0, 0.3, 5.0])
    hm = np.asarray(operators.harmonic_mean(a, b))
    # eq (16) by hand; same arithmetic, so 1e-15 relative
    np.testing.assert_allclose(hm, 2 * np.asarray(a * b) / np.asarray(a + b), rtol=1e-15)
    # symmetric, equal to phi for equal values, and dominated by the smaller value (viscosity
    # ratio V = 100: phi_ij = 200 / 101, within a factor 2 of the smaller one)
    np.testing.assert_allclose(hm, np.asarray(operators.harmonic_mean(b, a)), rtol=1e-15)
    np.testing.assert_allclose(hm[[0, 3]], [1.0, 0.3], rtol=1e-15)
    np.testing.assert_allclose(hm[1], 200.0 / 101.0, rtol=1e-15)
    lo = np.minimum(np.asarray(a), np.asarray(b))
    assert np.all(hm >= lo * (1 - 1e-15)) and np.all(hm <= 2 * lo * (1 + 1e-15))
    assert np.all(hm <= 0.5 * np.asarray(a + b) * (1 + 1e-15))  # HM <= AM


def test_invert_2x2():
    rng = np.random.default_rng(3)
    a = rng.standard_normal((20, 2, 2)) + 2 * np.eye(2)
    inv = np.asarray(operators.invert_2x2(jnp.asarray(a)))
    np.testing.assert_allclose(inv, np.linalg.inv(a), rtol=1e-12, atol=1e-12)
    # singular input falls back to the identity (documented), rather than inf
    sing = np.asarray(operators.invert_2x2(jnp.zeros((1, 2, 2))))
    np.testing.assert_array_equal(sing, np.eye(2)[None])


def test_shifting_vanishes_on_lattice_interior(lattice):
    pos, pairs, psi, a, a_inv, inner, deep = lattice
    n = pos.shape[0]
    movable = jnp.asarray(np.arange(n) % 2 == 0)
    dr = np.asarray(operators.shifting_displacement(pairs, n, 1.0, 0.1, 0.05, movable))
    # sum_j x_ij / r_ij^3 cancels by symmetry on a uniform lattice (rounding, measured ~1e-16)
    assert np.abs(dr[inner]).max() < 1e-12
    # edge particles are pushed outwards (away from the crowded side), and only movable ones
    assert np.all(dr[~np.asarray(movable)] == 0.0)
    edge = (~inner) & np.asarray(movable)
    centre = BOX / 2
    outward = np.sum(dr[edge] * (pos[edge] - centre), axis=1)
    # rounding-level tangential leftovers (~1e-16 dp) times a lever of ~14 dp may come out negative
    assert np.all(outward >= -1e-12)
    assert np.abs(dr[edge]).max() > 1e-3  # and the push is real, not rounding
