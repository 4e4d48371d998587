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
