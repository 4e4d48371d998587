"""Every named case builds through the CLI resolver and runs a few steps (smoke tests), and the
particle layouts follow the paper's recipes (section 3.1, 3.5)."""

import math

import jax
import numpy as np
import pytest

from jsph.cases import CASES
from jsph.cli import _resolve
from jsph.geometry import disc_particles, ellipse_particles
from jsph.phases import SOLID
from jsph.step import make_rollout, make_stepper

SMALL = {
    "sdd": ["resolution=6", "height=8", "y0=5", "body_inertia=exact"],
    "ddd1": ["resolution=6", "height=10", "y_upper=7", "width=6"],
    "ddd2": ["resolution=6", "height=10", "y_upper=7", "width=6", "time_scheme=midpoint",
             "body_inertia=exact", "wall_repulsion=10"],
    "sdr": ["resolution=5", "re=10"],
    "sdm": ["resolution=5", "length=8", "re=10"],
    "sed": ["resolution=34", "height=8", "y0_fraction=0.6"],
    "suspension": ["n_bodies=4", "columns=2", "resolution=6"],
    "poiseuille": ["resolution=10"],
    "couette": ["resolution=10"],
    "taylor_green": ["resolution=16", "time_scheme=midpoint"],
    "cavity": ["resolution=16", "time_scheme=midpoint", "wall_pressure=extrapolated"],
    "duct": ["resolution=10"],
    "taylor_green_3d": ["resolution=16"],
    "sphere": ["width=2", "height=2.5", "z0=1.25", "body_inertia=exact"],
}


def test_every_case_has_a_smoke_test():
    assert set(SMALL) == set(CASES)


@pytest.mark.parametrize("name", sorted(SMALL))
def test_case_runs_three_steps(name):
    builder, case_kw, numerics, _, _ = _resolve(name, None, SMALL[name])
    case = builder(**case_kw, numerics=numerics)
    st = make_stepper(case, numerics)
    s0 = st.init(case.params)
    nb = st.allocate(s0)
    (s, _), d = jax.jit(make_rollout(st, 3, checkpoint=False))(s0, nb, case.params)
    assert bool(np.all(d.finite)) and int(np.max(d.n_escaped)) == 0
    assert not bool(np.any(d.overflow))
    assert float(np.max(d.cg_residual)) <= 10 * numerics.cg_tol


def test_disc_layout_concentric_rings():
    dp = 0.1
    pts = disc_particles((0.0, 0.0), 0.5, dp)
    rad = np.round(np.linalg.norm(pts, axis=1), 12)
    rings = np.unique(rad)
    assert len(rings) == 5  # r / dp rings at uniform radial spacing dp
    np.testing.assert_allclose(np.diff(rings), dp, rtol=1e-10)
    for rk in rings:  # spacing along each ring close to dp (within 10 %)
        m = np.sum(rad == rk)
        assert abs(2 * math.pi * rk / m - dp) < 0.1 * dp or m == 1


def test_ellipse_layout_innermost_on_major_axis():
    # the paper's SED resolution: 100 particles across W = 4 sqrt(2), 7 concentric ellipses
    dp = 4 * math.sqrt(2) / 100
    a, b = math.sqrt(2) / 2, 1 / math.sqrt(2) / 2
    pts = ellipse_particles((0.0, 0.0), a, b, 0.0, dp)
    on_axis = np.abs(pts[:, 1]) < 1e-12
    inner = pts[on_axis & (np.abs(pts[:, 0]) < a - 6 * dp)]
    assert len(inner) > 3  # the innermost "ellipse" is a row on the major axis
    # every particle inside the ellipse; the closest pair (0.38 dp) is where the thin sixth
    # ellipse (semi-minor 0.76 dp) closes onto the axis row near its ends
    assert np.all((pts[:, 0] / a) ** 2 + (pts[:, 1] / b) ** 2 < 1)
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1) + np.eye(len(pts))
    assert d.min() > 0.35 * dp
    rot = ellipse_particles((1.0, 2.0), a, b, math.pi / 4, dp)
    assert rot.shape == pts.shape


def test_case_bodies_marked_solid():
    builder, kw, num, _, _ = _resolve("ddd2", None, SMALL["ddd2"])
    case = builder(**kw, numerics=num)
    assert case.n_bodies == 2
    assert set(np.unique(case.body[case.kind == SOLID])) == {0, 1}


def _cavity_lattice(res, layers=5):
    """Unit-square lattice (i + 1/2) / res with ``layers`` wall layers around it."""
    dx = 1.0 / res
    xs = (np.arange(-layers, res + layers) + 0.5) * dx
    r = np.stack([a.ravel() for a in np.meshgrid(xs, xs)], 1)
    return r, (r.min(1) > 0) & (r.max(1) < 1), dx


def test_ghia_sampling_of_a_linear_field_and_the_deviation():
    """jsph.reference_data's cavity measure (used by experiments/cavity and benchmarks/peers):
    the quintic Shepard average (h = 1.33 dx) of a linear field on a uniform lattice with complete
    support is exact only at the lattice's symmetry points; elsewhere the lattice sum's first
    moment leaves an error proportional to dx (measured 7.5e-6 times the slope at 20 across,
    3.7e-6 at 40). Asserted: below 1e-5 times the slope at 20 across and halving with dx (within
    10 %), i.e. a sampling error far below any deviation compared (>= 0.0137). ghia_deviation of
    Ghia's own values is 0 and of values shifted by 0.01 is 0.01."""
    from jsph import reference_data as ref

    errs = []
    for res in (20, 40):
        r, _, dx = _cavity_lattice(res)
        u = np.stack([r[:, 1], -2.0 * r[:, 0]], 1)  # linear, carried by wall particles too
        gu, gv = ref.ghia_centrelines(r, u, 1.33 * dx)
        errs.append(max(np.max(np.abs(gu - ref.GHIA_Y)), np.max(np.abs(gv + 2.0 * ref.GHIA_X)) / 2))
    assert errs[0] < 1e-5 and abs(errs[0] / errs[1] - 2.0) < 0.2, errs
    assert ref.ghia_deviation(100, ref.GHIA_U[100], ref.GHIA_V[100]) == (0.0, 0.0)
    du, dv = ref.ghia_deviation(400, ref.GHIA_U[400] + 0.01, ref.GHIA_V[400] - 0.01)
    assert abs(du - 0.01) < 1e-12 and abs(dv - 0.01) < 1e-12


def test_peer_cavity_measure_on_couette_flow():
    """benchmarks/peers/_common.cavity_errors with walls at their prescribed velocity (0, lid 1)
    and the Adami extrapolation: for the exact Couette field u = y its u-centreline deviation
    from u = y stays below 1e-3 lid speeds at 20 and 40 across (measured 4.7e-4 / 2.3e-4; the
    bias comes from the side walls, whose prescribed 0 does not continue u = y). 1e-3 is a 16th
    of the smallest peer error compared (0.016), so the measure cannot decide a comparison."""
    import importlib.util
    import os

    from jsph import reference_data as ref

    path = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                        "benchmarks", "peers", "_common.py")
    spec = importlib.util.spec_from_file_location("_peers_common", path)
    common = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(common)
    for res in (20, 40):
        r, fluid, dx = _cavity_lattice(res)
        u = np.stack([r[:, 1], np.zeros(len(r))], 1)
        u_wall = np.where((r[:, 1] > 1)[:, None], [1.0, 0.0], [0.0, 0.0])
        e = common.cavity_errors(r[fluid], u[fluid], r[~fluid], u_wall[~fluid], dx)
        dev = np.abs(np.asarray(e["u_centreline"]) - ref.GHIA_Y)[1:-1].max()
        assert dev < 1e-3, (res, dev)
        assert np.max(np.abs(e["v_centreline"])) < 1e-12
