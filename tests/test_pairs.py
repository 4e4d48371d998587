"""Neighbour pairs (jsph.pairs): the jax-md sparse list against brute force on a periodic box."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jsph import kernels
from jsph.pairs import make_neighbor_fns, make_space, pair_geometry, pair_sum

BOX = np.array([2.0, 1.6])  # unequal sides: a swapped axis would show up
H = 0.1
CUTOFF = kernels.QUINTIC_SUPPORT * H
SKIN = 0.05
N = 300  # ~ 26 neighbours each within 3h (pi 9 h^2 N / area): every cell holds particles


def _brute_force(pos, box, cutoff):
    """Ordered pairs (i, j), i != j, with minimum-image distance < cutoff, and their x_ij."""
    d = pos[:, None, :] - pos[None, :, :]
    d = d - box * np.round(d / box)
    r = np.sqrt(np.sum(d * d, axis=-1))
    ii, jj = np.nonzero((r < cutoff) & ~np.eye(len(pos), dtype=bool))
    return ii, jj, d[ii, jj]


def _listed(pairs):
    m = np.asarray(pairs.mask)
    i, j = np.asarray(pairs.i)[m], np.asarray(pairs.j)[m]
    return i, j, np.asarray(pairs.x_ij)[m], np.asarray(pairs.r)[m]


@pytest.fixture(scope="module")
def setup():
    rng = np.random.default_rng(1234)
    pos = rng.random((N, 2)) * BOX
    displacement, shift = make_space(BOX, (True, True))
    fns = make_neighbor_fns(displacement, BOX, CUTOFF, SKIN)
    nbrs = fns.allocate(jnp.asarray(pos))
    return pos, displacement, shift, nbrs


def _check_against_brute_force(pos, pairs):
    ii, jj, xb = _brute_force(pos, BOX, CUTOFF)
    i, j, x, r = _listed(pairs)
    # the same set of ordered pairs, each exactly once (a duplicate would double a segment sum)
    listed = set(zip(i.tolist(), j.tolist()))
    assert len(listed) == len(i), "a pair is listed twice"
    assert listed == set(zip(ii.tolist(), jj.tolist()))
    # pair vectors: minimum image r_i - r_j; same subtraction up to one wrap, so 1e-12 of the box
    order_b = np.lexsort((jj, ii))
    order = np.lexsort((j, i))
    np.testing.assert_allclose(x[order], xb[order_b], rtol=0, atol=1e-12)
    np.testing.assert_allclose(r[order], np.linalg.norm(xb[order_b], axis=1), rtol=0, atol=1e-12)


def test_pairs_match_brute_force(setup):
    pos, displacement, _, nbrs = setup
    assert not bool(nbrs.did_buffer_overflow)
    pairs = pair_geometry(jnp.asarray(pos), nbrs.idx, displacement, H)
    _check_against_brute_force(pos, pairs)


def test_pairs_after_update(setup):
    """After moving the particles (within and beyond skin / 2) ``update`` still lists every pair."""
    pos, displacement, shift, nbrs = setup
    rng = np.random.default_rng(7)
    for step in (0.2 * SKIN, 2.0 * SKIN):  # below the rebuild threshold, then forcing a rebuild
        new = np.mod(pos + rng.uniform(-step, step, pos.shape), BOX)
        nb2 = nbrs.update(jnp.asarray(new))
        assert not bool(nb2.did_buffer_overflow)
        _check_against_brute_force(new, pair_geometry(jnp.asarray(new), nb2.idx, displacement, H))


def test_masked_pairs_contribute_zero(setup):
    pos, displacement, _, nbrs = setup
    pairs = pair_geometry(jnp.asarray(pos), nbrs.idx, displacement, H)
    off = ~np.asarray(pairs.mask)
    assert off.any()  # the list has padding and skin pairs, so this is a real check
    for field in (pairs.w, pairs.dw, pairs.wc, pairs.grad_w, pairs.f_ij, pairs.x_ij):
        assert np.all(np.asarray(field)[off] == 0.0)
    # kernel values on listed pairs are those of jsph.kernels at the listed distance
    m = ~off
    np.testing.assert_allclose(np.asarray(pairs.w)[m],
                               np.asarray(kernels.quintic_w(pairs.r, H))[m], rtol=1e-14)


def test_pair_sum_matches_loop(setup):
    """segment_sum over Pairs.i equals a plain double loop over the brute-force pairs."""
    pos, displacement, _, nbrs = setup
    pairs = pair_geometry(jnp.asarray(pos), nbrs.idx, displacement, H)
    got = np.asarray(pair_sum(pairs, pairs.w, N))
    ii, jj, xb = _brute_force(pos, BOX, CUTOFF)
    want = np.zeros(N)
    np.add.at(want, ii, np.asarray(kernels.quintic_w(jnp.asarray(np.linalg.norm(xb, axis=1)), H)))
    # sums of ~26 positive terms in a different order: 1e-12 relative
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_gradient_finite_for_coincident_particles():
    """Two particles at the same point (r = 0) and padded pairs give finite position gradients."""
    box = np.array([1.0, 1.0])
    displacement, _ = make_space(box, (True, True))
    pos = jnp.asarray([[0.5, 0.5], [0.5, 0.5], [0.55, 0.5], [0.1, 0.9]])
    idx = jnp.asarray([[0, 1, 0, 2, 4, 1], [1, 0, 2, 0, 4, 2]])  # r = 0 pairs and one padded pair

    def energy(p):
        pairs = pair_geometry(p, idx, displacement, H)
        return jnp.sum(pairs.w) + jnp.sum(pairs.dw) + jnp.sum(pairs.f_ij)

    g = jax.jit(jax.grad(energy))(pos)  # jit: one compilation instead of many eager ones
    assert np.all(np.isfinite(np.asarray(g)))
    pairs = pair_geometry(pos, idx, displacement, H)
    # r = 0 and padded pairs are masked out; (0, 2) and (1, 2) are real neighbours (r = 0.05 < 3h)
    assert np.asarray(pairs.mask).tolist() == [False, False, True, True, False, True]


def test_compacted_pairs_match_brute_force(setup):
    """The stepper's path: in-support pairs compacted into a static buffer (``capacity``).

    The compacted list must hold the same pairs, keep i non-decreasing (pair_sum then tells
    segment_sum the indices are sorted, which XLA trusts without checking), and flag overflow when
    the buffer is too small.
    """
    from jsph.pairs import support_capacity  # imported here: only this test needs the option

    pos, displacement, _, nbrs = setup
    cap = support_capacity(int(nbrs.idx.shape[1]), H, SKIN)
    pairs = pair_geometry(jnp.asarray(pos), nbrs.idx, displacement, H, capacity=cap)
    assert not bool(pairs.overflow)
    _check_against_brute_force(pos, pairs)
    i = np.asarray(pairs.i)
    assert np.all(np.diff(i) >= 0), "compacted pairs are not sorted by i"
    got = np.asarray(pair_sum(pairs, pairs.mask.astype(float), N))
    uncompacted = pair_geometry(jnp.asarray(pos), nbrs.idx, displacement, H)
    want = np.asarray(pair_sum(uncompacted, uncompacted.mask.astype(float), N))
    np.testing.assert_array_equal(got, want)  # neighbour counts: integers, exact
    n_in = int(np.sum(np.asarray(pairs.mask)))
    small = pair_geometry(jnp.asarray(pos), nbrs.idx, displacement, H, capacity=n_in - 1)
    assert bool(small.overflow)


def test_row_layout_operators_match_list_layout(setup):
    """Every operator of eqs 13-17 and 20, the wall average and the PPE weights give the same
    values in the time step's row layout (contractions over the row axis, ``at_i`` broadcasts,
    wall rows only) as on jax-md's list (segment sums): the same pairs summed in another order,
    so equal to 1e-11 relative to the largest value (sums of about 26 terms of mixed sign)."""
    from jsph import operators, ppe, walls
    from jsph.pairs import at_i, pair_dot, pair_outer, row_width, support_capacity, vdot

    pos, displacement, _, nbrs = setup
    r = jnp.asarray(pos)
    width = row_width(support_capacity(int(nbrs.idx.shape[1]), H, SKIN), N)
    rows = pair_geometry(r, nbrs.idx, displacement, H, width=width)
    flat = pair_geometry(r, nbrs.idx, displacement, H)
    assert not bool(rows.overflow)
    rng = np.random.default_rng(7)
    u = jnp.asarray(rng.normal(size=(N, 2)))
    f = jnp.asarray(rng.normal(size=N))
    phi = jnp.asarray(rng.uniform(0.5, 2.0, size=N))
    kind = jnp.asarray(rng.integers(0, 2, size=N))  # fluid 0 / wall 1
    central = jnp.asarray(rng.random(N) < 0.5)
    prescribed = jnp.asarray(rng.normal(size=(N, 2)))

    def close(a, b):
        a, b = np.asarray(a), np.asarray(b)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-11 * max(1.0, np.max(np.abs(b))))

    def both(fn):
        return fn(rows), fn(flat)

    psi = operators.number_density(flat, N, H)
    a = operators.correction_tensor(flat, psi)
    a_inv = operators.invert_correction(a)
    close(*both(lambda p: operators.number_density(p, N, H)))
    close(*both(lambda p: operators.correction_tensor(p, psi)))
    close(*both(lambda p: operators.gradient(p, f, psi, a_inv)))
    close(*both(lambda p: operators.velocity_gradient(p, u, psi, a_inv)))
    close(*both(lambda p: operators.vector_laplacian(p, u, phi, psi, a)))
    close(*both(lambda p: operators.vector_laplacian_central(p, u, phi, psi, a_inv)))
    close(*both(lambda p: operators.vector_laplacian_hybrid(p, u, phi, psi, a, a_inv, central)))
    close(*both(lambda p: operators.vector_laplacian_central_diagonal(p, phi, psi, a_inv)))
    close(*both(lambda p: operators.scalar_laplacian(p, f, phi, psi, a)))
    close(*both(lambda p: operators.shifting_displacement(p, N, 1.0, 0.01, 0.05,
                                                            jnp.ones(N, bool), cap=0.05)))
    close(*both(lambda p: walls.wall_velocity(p, u, kind, prescribed)))
    wall_index = jnp.asarray(np.nonzero(np.asarray(kind) == 1)[0])
    close(walls.wall_velocity(rows, u, kind, prescribed, wall_index),
          walls.wall_velocity(flat, u, kind, prescribed))
    w_rows = ppe.ppe_weights(rows, psi, phi, kind == 0, wall_unknowns=True)
    w_flat = ppe.ppe_weights(flat, psi, phi, kind == 0, wall_unknowns=True)
    close(pair_sum(rows, w_rows, N), pair_sum(flat, w_flat, N))
    close(pair_dot(rows, rows.w, u[rows.j], N), pair_dot(flat, flat.w, u[flat.j], N))
    close(pair_outer(rows, rows.x_ij, u[rows.j], rows.w, N),
          pair_outer(flat, flat.x_ij, u[flat.j], flat.w, N))
    np.testing.assert_array_equal(np.asarray(at_i(rows, f)), np.asarray(f)[np.asarray(rows.i)])
    np.testing.assert_allclose(np.asarray(vdot(u, prescribed)),
                               np.sum(np.asarray(u) * np.asarray(prescribed), axis=1), rtol=1e-15)
