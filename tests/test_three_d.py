"""The dimension-generic core in three dimensions (issue 17, single phase).

Operators (eqs 13-17) on an 18^3 Cartesian lattice with free edges, as tests/test_operators.py does
in 2-D; then whole runs of the stepper: the plane Poiseuille start-up extruded along a periodic z
against the 2-D run of the same resolution and the analytic series, the Taylor-Green vortex
extruded along z (w stays zero, nothing depends on z) and a 3-D run through ``jsph.runner`` to
HDF5/XDMF. float64 (tests/conftest.py).
"""

import h5py
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jsph import analytic, kernels, operators
from jsph.cases import channels, three_d
from jsph.cases.box3d import build_box3d
from jsph.config import Numerics
from jsph.pairs import make_neighbor_fns, make_space, pair_geometry
from jsph.phases import FLUID
from jsph.runner import run_case
from jsph.step import make_rollout, make_stepper

DP = 1.0
H = 1.33 * DP
M = 18  # particles per side: 8 "deep" particles per axis direction pair (see below)
SUPPORT = kernels.QUINTIC_SUPPORT * H
PAD = SUPPORT + 2.0 * DP
BOX = np.full(3, M * DP + 2 * PAD)


def _geometry(pos):
    displacement, _ = make_space(BOX, (True, True, True))
    fns = make_neighbor_fns(displacement, BOX, SUPPORT, 0.5 * DP)
    nbrs = fns.allocate(jnp.asarray(pos))
    assert not bool(nbrs.did_buffer_overflow)
    pairs = pair_geometry(jnp.asarray(pos), nbrs.idx, displacement, H)
    psi = operators.number_density(pairs, pos.shape[0], H)
    a = operators.correction_tensor(pairs, psi)
    return pairs, psi, a, operators.invert_correction(a)


def _interior(pos, margin):
    return np.all((pos > PAD + margin) & (pos < PAD + M * DP - margin), axis=1)


@pytest.fixture(scope="module")
def lattice3():
    g = PAD + (np.arange(M) + 0.5) * DP
    pos = np.stack([c.ravel() for c in np.meshgrid(g, g, g, indexing="ij")], axis=-1)
    rng = np.random.default_rng(3)
    shaken = pos + rng.uniform(-0.2 * DP, 0.2 * DP, pos.shape)
    inner = _interior(pos, SUPPORT)  # whole support inside the lattice: 10^3
    deep = _interior(pos, 2 * SUPPORT)  # every neighbour's support too: 2^3
    assert inner.sum() == 10**3 and deep.sum() == 2**3
    return pos, _geometry(pos), shaken, _geometry(shaken), inner, deep


def test_lattice_density_and_correction_tensor_3d(lattice3):
    pos, (pairs, psi, a, a_inv), *_, inner, deep = lattice3
    assert pairs.dim == 3 and a.shape == (M**3, 3, 3)
    # psi dp^3 is a midpoint rule for int W dV = 1 at h = 1.33 dp (the 3-D norm 1 / (120 pi h^3)):
    # measured psi dp^3 = 1 - 1.2e-4 in the interior, so 5e-4 (a wrong norm is off by > 1 %)
    np.testing.assert_allclose(np.asarray(psi)[inner] * DP**3, 1.0, atol=5e-4)
    ad = np.asarray(a)[deep]
    # a = alpha I on the cubic lattice: diagonal within the 2e-3 of the 2-D test, equal on the
    # three axes and zero off the diagonal by the lattice's symmetries (rounding)
    diag = np.einsum("nkk->nk", ad)
    np.testing.assert_allclose(diag, 1.0, atol=2e-3)
    assert np.ptp(diag) < 1e-12
    assert np.abs(ad - diag[:, :1, None] * np.eye(3)).max() < 1e-12


def test_invert_3x3_against_numpy():
    rng = np.random.default_rng(0)
    a = rng.normal(size=(50, 3, 3)) + 3 * np.eye(3)
    # the adjugate formula against LAPACK: rounding of well-conditioned 3x3 inverses, 1e-12
    np.testing.assert_allclose(np.asarray(operators.invert_3x3(jnp.asarray(a))),
                               np.linalg.inv(a), rtol=0, atol=1e-12)
    sing = np.asarray(operators.invert_correction(jnp.zeros((2, 3, 3))))
    assert np.array_equal(sing, np.broadcast_to(np.eye(3), (2, 3, 3)))  # the singular fallback


@pytest.mark.parametrize("which", ["lattice", "shaken"])
def test_gradient_and_divergence_exact_on_linear_fields_3d(lattice3, which):
    pos, geo, shaken, geo_s, inner, deep = lattice3
    x, (pairs, psi, a, a_inv) = (pos, geo) if which == "lattice" else (shaken, geo_s)
    g = np.array([0.7, -1.9, 0.4])
    grad = np.asarray(operators.gradient(pairs, jnp.asarray(3.0 + x @ g), psi, a_inv))
    # the a^-T correction makes eq (13) exact for linear fields on any arrangement, at the free
    # edges too: rounding in sums of ~300 terms of size ~ |g| x ~ 60 (measured 8e-15 for the
    # gradient and 4e-15 for the divergence), so 1e-10
    np.testing.assert_allclose(grad, np.broadcast_to(g, grad.shape), rtol=0, atol=1e-10)
    gu = np.array([[0.5, 1.0, -2.0], [0.3, -0.2, 0.1], [1.5, 0.0, -0.7]])
    u = jnp.asarray(x @ gu.T + 1.0)
    div = np.asarray(operators.divergence(pairs, u, psi, a_inv))
    np.testing.assert_allclose(div, np.trace(gu), rtol=0, atol=1e-10)


def test_scalar_laplacian_of_quadratic_3d(lattice3):
    pos, (pairs, psi, a, a_inv), *_, inner, deep = lattice3
    c = pos - BOX / 2
    f = jnp.asarray(c[:, 0] ** 2 + 2.0 * c[:, 1] ** 2 - 0.5 * c[:, 2] ** 2
                    + 0.8 * c[:, 0] * c[:, 2])
    exact = 2.0 + 4.0 - 1.0
    n = pos.shape[0]
    lap = np.asarray(operators.scalar_laplacian(pairs, f, jnp.ones(n), psi, a))[deep]
    alpha = np.asarray(a)[deep, 0, 0]
    # eq (15) with 2 (d + 2) = 10 and [2 + a^kk] gives 5 alpha / (2 + 3 alpha) tr(H) exactly for a
    # quadratic on the lattice (rounding): this pins both constants in 3-D (the 2-D form with 8
    # would be off by 20 %) ...
    np.testing.assert_allclose(lap, 5 * alpha / (2 + 3 * alpha) * exact, rtol=1e-10)
    # ... and the value is within 1e-3 of tr(H) (alpha - 1 ~ 1e-3, error 0.4 (alpha - 1))
    np.testing.assert_allclose(lap, exact, rtol=1e-3)
    vdiag = np.asarray(operators.vector_laplacian_diagonal(pairs, jnp.ones(n), psi, a))
    assert vdiag.shape == (n, 3) and np.all(vdiag[:, 0] == vdiag[:, 2])


def _run_to(case, t_end, steps=10):
    st = make_stepper(case, Numerics())
    state = st.init(case.params)
    nbrs = st.allocate(state)
    roll = jax.jit(make_rollout(st, steps, checkpoint=False))
    while float(state.t) < t_end:
        (state, nbrs), d = roll(state, nbrs, case.params)
        assert not bool(np.any(d.overflow)) and bool(np.all(d.finite))
    f = case.kind == FLUID
    return float(state.t), np.asarray(state.r)[f], np.asarray(state.u)[f]


def test_extruded_plane_poiseuille_matches_2d_run_and_series():
    """Plane Poiseuille start-up (Re 1, F = 8, walls y = 0 and 1) at 10 particles across in 2-D
    and extruded along a periodic z in 3-D (1800 particles), both to t = 0.2."""
    res = 10
    case2 = channels.poiseuille(resolution=res)
    faces = {"x-": "periodic", "x+": "periodic", "z-": "periodic", "z+": "periodic",
             "y-": "wall", "y+": "wall"}
    case3 = build_box3d("plane3d", (1.0, 1.0, 1.0), 1.0 / res, 1.0, faces,
                        body_force=(8.0, 0.0, 0.0))
    t2, r2, u2 = _run_to(case2, 0.2)
    t3, r3, u3 = _run_to(case3, 0.2)
    assert t2 == pytest.approx(t3, rel=1e-12)  # same eq-(18) steps: the viscous limit, same h
    # the 3-D flow stays plane: no spanwise or wall-normal velocity beyond the projection's
    # residual (measured 1.1e-5 of the peak), 1e-4
    assert np.abs(u3[:, 1:]).max() < 1e-4
    rows = lambda r: np.clip(np.floor(r[:, 1] * res).astype(int), 0, res - 1)  # noqa: E731
    prof2 = np.bincount(rows(r2), u2[:, 0], res) / np.bincount(rows(r2), None, res)
    prof3 = np.bincount(rows(r3), u3[:, 0], res) / np.bincount(rows(r3), None, res)
    def l2(r, u):
        exact = analytic.poiseuille_startup(r[:, 1], t3, 1.0, 8.0, 1.0)
        return np.sqrt(np.mean((u[:, 0] - exact) ** 2) / np.mean(exact**2))

    # 2-D and 3-D at equal resolution: measured L2 2.44 % for both against the series; the
    # row-mean profiles differ only through the 2-D and 3-D kernel lattice sums (measured
    # 2.0e-3 of the peak at most): 5e-3 of the peak, and both errors below 3 %
    assert np.abs(prof3 - prof2).max() < 5e-3 * np.abs(u2[:, 0]).max()
    assert l2(r2, u2) < 0.03 and l2(r3, u3) < 0.03


def test_extruded_taylor_green_stays_two_dimensional_and_decays():
    """Taylor-Green at Re 100, 16 across, depth 10 spacings (2560 particles), to t = 0.2."""
    case = three_d.taylor_green_3d(resolution=16, t_end=0.2)
    t, r, u = _run_to(case, 0.2, steps=5)
    # extruded along z, the flow has no reason to develop w or vary along z: rounding only
    assert np.abs(u[:, 2]).max() < 1e-10
    assert np.abs(r[:, 2] - case.positions[case.kind == FLUID][:, 2]).max() < 1e-10
    ex = analytic.taylor_green_velocity_3d(r, t, 100.0)
    speed0 = np.linalg.norm(case.velocities[case.kind == FLUID], axis=1).max()  # lattice peak
    peak = np.linalg.norm(u, axis=1).max() / speed0 / analytic.taylor_green_decay(t, 100.0)
    # against the exact decay exp(-8 pi^2 t / Re), measured at t = 0.23 (10 steps): peak speed
    # -0.35 % (2-D at 16 across: +1.1 %), kinetic energy ratio 0.959 (2-D 0.943), L2 field error
    # 5.3 % (2-D 6.1 %); bounds 2 %, 6 % and 8 %: a coarse case, but the 3-D core must do at least
    # as well as the 2-D one here
    assert abs(peak - 1.0) < 0.02
    assert abs(np.sum(u**2) / np.sum(ex**2) - 1.0) < 0.06
    assert np.sqrt(np.sum((u - ex) ** 2) / np.sum(ex**2)) < 0.08


def test_three_d_run_writes_hdf5_and_xdmf(tmp_path):
    case = three_d.taylor_green_3d(resolution=16, t_end=0.05)
    run_case(case, out_dir=tmp_path, steps_per_chunk=5, quiet=True)
    with h5py.File(tmp_path / "output.h5") as f:
        pos = f["frames/position"][()]
        assert pos.shape[1:] == (case.n, 3) and pos.shape[0] >= 2
        assert f["frames/velocity"].shape == pos.shape
    text = (tmp_path / "output.xdmf").read_text()
    assert 'GeometryType="XYZ"' in text and 'Name="w"' in text
