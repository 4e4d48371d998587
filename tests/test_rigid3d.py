"""Rigid bodies in three dimensions (issue 17, item 2): eqs (9)-(12) with the inertia tensor,
quaternion orientation advanced by exact rotations, spheres and ellipsoids with exact volume and
inertia. float64 (tests/conftest.py)."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jsph import geometry, rigid
from jsph.cases.box3d import build_box3d, shape_volume_and_inertia_3d
from jsph.config import Numerics
from jsph.phases import SOLID
from jsph.step import make_rollout, make_stepper

PERIODIC = {f: "periodic" for f in ("x-", "x+", "y-", "y+", "z-", "z+")}


def _disp(a, b):
    return a - b


def _bodies(nb=5, n=1500, seed=0):
    rng = np.random.default_rng(seed)
    body = rng.integers(0, nb + 1, n)  # id nb = no body, dropped by the segment sums
    r = rng.uniform(0, 10, (n, 3))
    psi = rng.uniform(150, 250, n)
    # the volume-weighted centroid (eq 12's M_s weights), about which eq (9) is the body velocity
    centre = np.stack([np.average(r[body == b], axis=0, weights=1 / psi[body == b])
                       for b in range(nb)])
    return rng, body, r, psi, centre


def test_segment_sums_match_a_loop_in_3d():
    """u_t, the inertia tensor and omega = I^-1 L by segment sums against a per-body loop."""
    rng, body, r, psi, centre = _bodies()
    u = rng.normal(size=r.shape)
    u_t, om, _ = rigid.rigid_body_velocities(jnp.asarray(r), jnp.asarray(u), jnp.asarray(psi),
                                             jnp.asarray(body), 5, jnp.asarray(centre), _disp)
    for b in range(5):
        s = body == b
        v, x = 1.0 / psi[s], r[s] - centre[b]
        inertia = np.einsum("j,jkl->kl", v, np.einsum("j,kl->jkl", np.sum(x * x, 1), np.eye(3))
                            - x[:, :, None] * x[:, None, :])
        ang = np.sum(v[:, None] * np.cross(x, u[s]), axis=0)
        # the same sums in another order and a 3x3 solve: rounding, 1e-12 relative
        np.testing.assert_allclose(np.asarray(u_t)[b], (v[:, None] * u[s]).sum(0) / v.sum(),
                                   rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(np.asarray(om)[b], np.linalg.solve(inertia, ang), rtol=1e-10,
                                   atol=1e-13)


def test_imposed_rigid_motion_is_recovered_exactly_in_3d():
    rng, body, r, psi, centre = _bodies(seed=1)
    u_t = rng.normal(size=(5, 3))
    om = rng.normal(size=(5, 3))
    b = np.minimum(body, 4)
    # about the weighted centroid, and about a reference point 0.3 away from it (the body's
    # carried reference point once the weights 1/psi have changed)
    for ref in (centre, centre + rng.uniform(-0.3, 0.3, centre.shape)):
        u = u_t[b] + np.cross(om[b], r - ref[b])
        got_t, got_om, _ = rigid.rigid_body_velocities(jnp.asarray(r), jnp.asarray(u),
                                                       jnp.asarray(psi), jnp.asarray(body), 5,
                                                       jnp.asarray(ref), _disp)
        # eqs (9)-(10) with the full tensor invert a rigid field exactly (rounding: 1e-11)
        np.testing.assert_allclose(np.asarray(got_t), u_t, rtol=0, atol=1e-11)
        np.testing.assert_allclose(np.asarray(got_om), om, rtol=0, atol=1e-11)


def test_rotations_quaternions_and_their_composition():
    rng = np.random.default_rng(2)
    phi = rng.normal(size=(6, 3))
    v = rng.normal(size=(6, 3))
    q = rigid.quaternion_from_rotation(jnp.asarray(phi))
    mat = np.asarray(rigid.rotation_matrix(q))
    # Rodrigues against the quaternion's matrix, and both orthonormal: rounding, 1e-12
    np.testing.assert_allclose(np.asarray(rigid.rotate_vector(jnp.asarray(v), jnp.asarray(phi))),
                               np.einsum("nij,nj->ni", mat, v), atol=1e-12)
    np.testing.assert_allclose(np.einsum("nij,nkj->nik", mat, mat),
                               np.broadcast_to(np.eye(3), mat.shape), atol=1e-12)
    # two successive rotations: q(phi2) q(phi1) is R(phi2) R(phi1)
    phi2 = rng.normal(size=(6, 3))
    q12 = rigid.advance_orientation(q, jnp.asarray(phi2))
    r2 = np.asarray(rigid.rotation_matrix(rigid.quaternion_from_rotation(jnp.asarray(phi2))))
    np.testing.assert_allclose(np.asarray(rigid.rotation_matrix(q12)),
                               np.einsum("nij,njk->nik", r2, mat), atol=1e-12)
    # at zero rotation the series branch: identity, and a finite gradient
    zero = jnp.zeros((1, 3))
    np.testing.assert_allclose(np.asarray(rigid.rotate_vector(jnp.asarray(v[:1]), zero)), v[:1])
    g = jax.grad(lambda p: jnp.sum(rigid.rotate_vector(jnp.asarray(v[:1]), p)))(zero)
    np.testing.assert_allclose(np.asarray(g), np.cross(v[:1], np.ones((1, 3))), atol=1e-12)


def test_gradient_through_the_3d_rigid_reduction_matches_finite_differences():
    """d/ds of a scalar of (u_t, omega) for velocities u0 + s u1: reverse mode against central
    differences (the reduction is smooth: a linear map solved with the particle tensor)."""
    rng, body, r, psi, centre = _bodies(seed=3)
    u0, u1 = rng.normal(size=r.shape), rng.normal(size=r.shape)
    w = rng.normal(size=(5, 3))
    xi = rng.uniform(-0.5, 0.5, r.shape[0])

    def f(s, c):  # c reweights the particle volumes, so the inertia tensor depends on it too
        u = jnp.asarray(u0) + s * jnp.asarray(u1)
        ut, om, _ = rigid.rigid_body_velocities(jnp.asarray(r), u,
                                                jnp.asarray(psi) * (1.0 + c * jnp.asarray(xi)),
                                                jnp.asarray(body), 5, jnp.asarray(centre), _disp)
        return jnp.sum(w * om) + jnp.sum(w * ut**2)

    g_s, g_c = jax.grad(f, argnums=(0, 1))(0.3, 0.2)
    e = 1e-6
    fd_s = (f(0.3 + e, 0.2) - f(0.3 - e, 0.2)) / (2 * e)
    fd_c = (f(0.3, 0.2 + e) - f(0.3, 0.2 - e)) / (2 * e)
    assert abs(float(g_c)) > 1e-3  # the reweighting matters
    # central differences of a smooth function at step 1e-6: truncation ~1e-12, rounding ~1e-10
    assert float(g_s) == pytest.approx(float(fd_s), rel=1e-7)
    assert float(g_c) == pytest.approx(float(fd_c), rel=1e-7)


def test_exact_volume_and_inertia_of_sphere_and_ellipsoid():
    """The closed forms against a fine lattice quadrature of the same shapes (numpy)."""
    q = np.array([np.cos(0.4), np.sin(0.4) * 0.6, 0.0, np.sin(0.4) * 0.8])
    dp = 0.02
    for spec in ({"shape": "sphere", "center": (0, 0, 0), "radius": 0.5},
                 {"shape": "ellipsoid", "center": (0, 0, 0), "axes": (0.7, 0.55, 0.4),
                  "orientation": tuple(q)}):
        vol, inertia = shape_volume_and_inertia_3d(spec)
        if spec["shape"] == "sphere":
            pts = geometry.ellipsoid_particles((0, 0, 0), (0.5,) * 3, (1, 0, 0, 0), dp)
        else:
            pts = geometry.ellipsoid_particles((0, 0, 0), spec["axes"], q, dp)
        quad_i = dp**3 * (np.sum(pts * pts) * np.eye(3) - pts.T @ pts)
        # a cut lattice at dp = 0.02: volume and inertia to about 1 % (measured up to 0.8 % on
        # the sphere's inertia, the lattice's staircase surface), off-diagonal terms of the
        # turned ellipsoid included; a wrong factor (2/5, 1/5) would be off by tens of percent
        assert len(pts) * dp**3 == pytest.approx(vol, rel=1.5e-2)
        np.testing.assert_allclose(quad_i, inertia, atol=1.5e-2 * np.abs(inertia).max())


def test_sphere_shells_cover_the_volume():
    pts = geometry.sphere_particles((1.0, 2.0, 3.0), 0.5, 1 / 8)
    rad = np.linalg.norm(pts - (1.0, 2.0, 3.0), axis=1)
    assert np.all(rad < 0.5)
    # 4 shells at radii (k + 1/2) dr, each point covering about dp^2 of its shell: the count
    # times dp^3 is the ball's volume to within 5 % (measured -1.5 % at r / dp = 4)
    assert len(np.unique(np.round(rad, 10))) == 4
    assert len(pts) / 8**3 == pytest.approx(4 / 3 * np.pi * 0.125, rel=0.05)
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1) + np.eye(len(pts))
    assert d.min() > 0.6 / 8  # no two particles closer than 0.6 dp (measured 0.84 dp at r/dp 4)
    with pytest.raises(ValueError, match="shells"):
        geometry.sphere_particles((0, 0, 0), 0.2, 0.1)


@pytest.fixture(scope="module")
def spinning_ellipsoid():
    """An ellipsoid (184 particles) turned off its axes, spun about a skew axis in a periodic
    box of fluid (3386 particles, Re 10, V = 100), 10 steps of the default scheme."""
    q0 = np.array([np.cos(0.4), np.sin(0.4) * 0.6, 0.0, np.sin(0.4) * 0.8])
    case = build_box3d("spin", (2.5, 2.5, 2.5), 1 / 6, 10.0, PERIODIC,
                       bodies=({"shape": "ellipsoid", "center": (1.25, 1.25, 1.25),
                                "axes": (0.7, 0.55, 0.5), "orientation": tuple(q0), "V": 100.0,
                                "D": 1.0},))
    sol = case.kind == SOLID
    omega = np.array([0.3, -0.2, 1.0])
    vel = case.velocities.copy()
    vel[sol] = np.cross(omega, case.positions[sol] - case.positions[sol].mean(0))
    case = dataclasses.replace(case, velocities=vel)
    st = make_stepper(case, Numerics(body_inertia="exact"))
    s0 = st.init(case.params)
    (s, _), d = jax.jit(make_rollout(st, 10, checkpoint=False))(s0, st.allocate(s0),
                                                                 case.params)
    return case, s0, s, d, omega


def test_spinning_ellipsoid_keeps_its_shape_and_orientation(spinning_ellipsoid):
    case, s0, s, d, omega = spinning_ellipsoid
    assert bool(np.all(d.finite)) and not bool(np.any(d.overflow))
    sol = case.kind == SOLID
    # eqs (9)-(11) at t = 0 recover the imposed spin (its lever arms about the particle centroid)
    np.testing.assert_allclose(np.asarray(s0.body_omega)[0], omega, atol=1e-10)
    r0, r1 = np.asarray(s0.r)[sol], np.asarray(s.r)[sol]
    dist = lambda r: np.linalg.norm(r[:, None] - r[None], axis=-1)  # noqa: E731
    # solids move by exact rotations: every distance in the body kept to rounding (1e-10)
    assert np.abs(dist(r1) - dist(r0)).max() < 1e-10
    # the quaternion is unit and turns the initial lever arms into the current ones (1e-10)
    q = np.asarray(s.body_theta)[0]
    assert abs(np.linalg.norm(q) - 1.0) < 1e-12
    rot = np.asarray(rigid.rotation_matrix(jnp.asarray(q)))
    lev0 = r0 - np.asarray(s0.body_x)[0]
    lev1 = r1 - np.asarray(s.body_x)[0]
    assert np.abs(lev0 @ rot.T - lev1).max() < 1e-10
    assert 1.0 - abs(q[0]) > 1e-3  # it did turn


def test_spinning_ellipsoid_spins_down_at_the_viscous_rate(spinning_ellipsoid):
    case, s0, s, d, omega = spinning_ellipsoid
    om = np.asarray(d.body_omega)[:, 0]
    mag = np.linalg.norm(om, axis=1)
    # the fluid only brakes it: |omega| falls monotonically; over t = 0.25 at Re 10 a sphere of
    # the same volume would spin down with the Stokes torque on the time scale Re r^2 / 15 =
    # 0.23 (exp(-t / tau) = 0.34); measured |omega| / |omega_0| = 0.23 (the ellipsoid also sets
    # the fluid around it in motion): between 0.1 and 0.6
    assert np.all(np.diff(mag) < 0)
    ratio = mag[-1] / np.linalg.norm(omega)
    assert 0.1 < ratio < 0.6


def test_spheroid_in_shear_is_built_at_its_angle_and_jeffery_rate_gives_the_orbit_period():
    """``spheroid_shear`` puts the symmetry axis at the requested angle (principal axis of the
    body particles, to 1e-9 rad: the cut lattice is rotated with the body), rejects a box that
    does not clear it, and ``analytic.jeffery_rate`` integrates to Jeffery's period
    2 pi (a + 1/a) / G (Jeffery 1922) and to -1/2 for a sphere."""
    from jsph.analytic import jeffery_rate
    from jsph.cases.three_d import spheroid_shear
    case = spheroid_shear(resolution=3.0, angle=np.pi / 3)
    r = case.positions[case.kind == SOLID]
    r = r - r.mean(0)
    axis = np.linalg.eigh(r.T @ r)[1][:, -1]
    assert abs(np.arctan2(axis[1], axis[0]) % np.pi - np.pi / 3) < 1e-9
    assert abs(axis[2]) < 1e-9
    with pytest.raises(ValueError, match="lengths"):
        spheroid_shear(resolution=3.0, angle=np.pi / 2, lengths=(8.0, 4.5, 6.0))
    phi = np.linspace(0.0, 2 * np.pi, 20001)
    for a in (2.0, 5.0):
        period = np.trapezoid(1.0 / np.abs(jeffery_rate(phi, a)), phi)
        assert abs(period - 2 * np.pi * (a + 1 / a)) < 1e-6 * period
    assert np.allclose(jeffery_rate(phi, 1.0), -0.5)
