"""Rigid bodies: rigidity constraint (eqs 9-12), repulsion (eq 27), colour (eq 6), geometry errors."""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jsph import operators, phases, rigid
from jsph.cases.box import build_box
from jsph.config import Numerics
from jsph.pairs import pair_geometry
from jsph.phases import FLUID, SOLID, WALL
from jsph.step import (case_arrays, make_rollout, make_stepper, reflect_at_walls,
                        step_context)

WALLS = {s: "wall" for s in ("left", "right", "bottom", "top")}


def _pairs(case, numerics=Numerics()):
    """Stepper, initial state and pairs (built by one compiled program: op by op it is slow)."""
    st = make_stepper(case, numerics)
    s = st.init(case.params)
    nb = st.allocate(s)
    geometry = jax.jit(lambda r, idx: pair_geometry(r, idx, st.displacement, st.h))
    return st, s, geometry(s.r, nb.idx)


def test_segment_sum_matches_loop_many_bodies():
    """Body reductions of eqs (9)-(12) by segment_sum equal a plain per-body loop, 24 bodies."""
    rng = np.random.default_rng(0)
    nb, n = 24, 2000
    body = rng.integers(0, nb + 1, n)  # id nb = no body, must be dropped
    r = rng.uniform(0, 10, (n, 2))
    u = rng.normal(size=(n, 2))
    psi = rng.uniform(50, 70, n)
    # the volume-weighted centroid (eq 12's M_s weights), about which eq (10) is taken
    centre = np.stack([np.average(r[body == b], axis=0, weights=1 / psi[body == b])
                       for b in range(nb)])
    disp = lambda a, b: a - b  # noqa: E731
    u_t, om, _ = rigid.rigid_body_velocities(jnp.asarray(r), jnp.asarray(u), jnp.asarray(psi),
                                             jnp.asarray(body), nb, jnp.asarray(centre), disp)
    for b in range(nb):
        m = body == b
        vol = 1 / psi[m]
        rs = r[m] - centre[b]
        ut_ref = (vol[:, None] * u[m]).sum(0) / vol.sum()
        om_ref = (vol * (rs[:, 0] * u[m, 1] - rs[:, 1] * u[m, 0])).sum() / (vol * (rs**2).sum(1)).sum()
        # 1e-12: the two differ only by summation order in float64
        np.testing.assert_allclose(np.asarray(u_t[b]), ut_ref, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(float(om[b]), om_ref, rtol=1e-12, atol=1e-13)


def test_rigid_motion_about_an_off_centre_reference_is_recovered():
    """Eqs (9)-(11) return a rigid field unchanged when the body's reference point is not the
    centroid of the current weights 1/psi (as after the fluid around a body has rearranged):
    12 bodies, reference points up to 0.2 off their weighted centroids."""
    rng = np.random.default_rng(3)
    nb, n = 12, 1200
    body = rng.integers(0, nb + 1, n)
    r = rng.uniform(0, 10, (n, 2))
    psi = rng.uniform(50, 70, n)
    centre = np.stack([np.average(r[body == b], axis=0, weights=1 / psi[body == b])
                       for b in range(nb)])
    ref = centre + rng.uniform(-0.2, 0.2, centre.shape)
    u_t, omega = rng.normal(size=(nb, 2)), rng.normal(size=nb)
    b = np.minimum(body, nb - 1)
    lever = r - ref[b]
    u = u_t[b] + omega[b, None] * np.stack([-lever[:, 1], lever[:, 0]], 1)
    got_t, got_om, _ = rigid.rigid_body_velocities(jnp.asarray(r), jnp.asarray(u),
                                                   jnp.asarray(psi), jnp.asarray(body), nb,
                                                   jnp.asarray(ref), lambda a, c: a - c)
    # exact algebra: float64 rounding only (1e-12); about the reference point itself the
    # angular momentum would carry M_s (c - ref) x u_t, an O(0.1) error in omega here
    np.testing.assert_allclose(np.asarray(got_om), omega, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.asarray(got_t), u_t, rtol=0, atol=1e-12)


def test_imposed_rotation_is_recovered_exactly():
    """A velocity field that is a solid-body motion is left unchanged by eqs (9)-(11)."""
    case = build_box("rot", 4.0, 4.0, 1 / 8, 10.0, WALLS,
                     bodies=({"shape": "disc", "center": (2.0, 2.0), "radius": 0.5},))
    st, s, pairs = _pairs(case)
    omega, ut = 0.7, np.array([0.3, -0.2])
    lever = np.asarray(s.r) - np.asarray(s.body_x[0])
    u = ut + omega * np.stack([-lever[:, 1], lever[:, 0]], axis=1)
    psi = operators.number_density(pairs, case.n, st.h)
    u_new, bu, bo = rigid.apply_rigidity(s.r, jnp.asarray(u), psi, jnp.asarray(case.kind),
                                         jnp.asarray(case.body), 1, s.body_x, st.displacement)
    sol = case.kind == SOLID
    # 1e-12: exact algebra, float64 roundoff only
    np.testing.assert_allclose(float(bo[0]), omega, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(bu[0]), ut, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(u_new)[sol], u[sol], atol=1e-12)


def test_rigid_particles_keep_distances_in_shear():
    """A disc in Couette shear translates and rotates; its particles keep their distances."""
    num = Numerics()
    case = build_box("shear", 4.0, 4.0, 1 / 8, 5.0,
                     {"left": "periodic", "right": "periodic", "bottom": "wall", "top": "wall"},
                     wall_speed={"bottom": -0.5, "top": 0.5},
                     bodies=({"shape": "disc", "center": (2.0, 1.8), "radius": 0.5, "V": 100.0,
                              "D": 1.0},),
                     initial_velocity=lambda p: np.stack([p[:, 1] / 4 - 0.5, 0 * p[:, 1]], 1))
    st = make_stepper(case, num)
    s0 = st.init(case.params)
    nb = st.allocate(s0)
    roll = jax.jit(make_rollout(st, 50, checkpoint=False))
    (s, nb), d = roll(s0, nb, case.params)
    (s, nb), d2 = roll(s, nb, case.params)
    sol = case.kind == SOLID
    r0 = np.asarray(s0.r)[sol]
    r1 = np.asarray(s.r)[sol]
    d0 = np.linalg.norm(r0[:, None] - r0[None], axis=-1)
    d1 = np.linalg.norm(r1[:, None] - r1[None], axis=-1)
    off = d0 > 0
    rel = np.max(np.abs(d1[off] - d0[off]) / d0[off])
    assert int(s.step) == 100
    assert abs(float(s.body_omega[0])) > 1e-3  # it does rotate
    assert rel < 1e-10, rel  # the rigid update (26) is an exact rotation: roundoff only


def test_neutrally_buoyant_disc_stays_at_rest():
    """D = 1 under gravity in quiescent fluid: no net force, the disc and the fluid stay at rest."""
    case = build_box("rest", 4.0, 4.0, 1 / 8, 39.1, WALLS, gravity=(0.0, -1.0),
                     bodies=({"shape": "disc", "center": (2.0, 2.0), "radius": 0.5, "V": 100.0,
                              "D": 1.0},))
    st = make_stepper(case)
    s0 = st.init(case.params)
    nb = st.allocate(s0)
    (s, _), _ = jax.jit(make_rollout(st, 20, checkpoint=False))(s0, nb, case.params)
    # exactly zero forcing, so only roundoff can appear
    assert float(jnp.max(jnp.abs(s.u))) < 1e-12
    np.testing.assert_allclose(np.asarray(s.body_x), np.asarray(s0.body_x), atol=1e-12)


def test_heavy_disc_accelerates_downwards_at_the_buoyancy_rate():
    """From rest the disc starts with du/dt close to -(1 - 1/D) g reduced by added mass (0 < a)."""
    d_ratio = 2.0
    case = build_box("sink", 6.0, 6.0, 1 / 8, 39.1, WALLS, gravity=(0.0, -1.0),
                     bodies=({"shape": "disc", "center": (3.0, 3.0), "radius": 0.5, "V": 100.0,
                              "D": d_ratio},))
    st = make_stepper(case, Numerics(dt_max=0.01))
    s0 = st.init(case.params)
    nb = st.allocate(s0)
    (s, _), d = jax.jit(make_rollout(st, 5, checkpoint=False))(s0, nb, case.params)
    acc = -float(s.body_u[0, 1]) / float(s.t)
    g_net = 1 - 1 / d_ratio
    # potential-flow added mass of a cylinder (mass ratio D, added mass 1): a = g_net D / (D + 1)
    a_added = g_net * d_ratio / (d_ratio + 1)
    assert 0.6 * a_added < acc < 1.05 * g_net, (acc, a_added, g_net)


def test_colour_function_profile():
    """Colour (eq 6) is 1 deep inside the body, 0 far outside and about 0.5 on its surface."""
    case = build_box("col", 4.0, 4.0, 1 / 16, 10.0, WALLS,
                     bodies=({"shape": "disc", "center": (2.0, 2.0), "radius": 0.75},))
    st, s, pairs = _pairs(case)
    c = np.asarray(phases.color_function(pairs, jnp.asarray((case.kind == SOLID) * 1.0), st.h))
    dist = np.linalg.norm(np.asarray(s.r) - 2.0, axis=1)
    assert np.all(np.abs(c[dist < 0.75 - 2 * st.h - 1e-9] - 1) < 1e-12)
    assert np.all(np.abs(c[dist > 0.75 + 2 * st.h + 1e-9]) < 1e-12)
    ring = np.abs(dist - 0.75) < 0.5 / 16
    # the surface lies half-way between the outer ring and the first fluid layer: 0.5 +- 0.1
    assert abs(np.mean(c[ring]) - 0.5) < 0.1, np.mean(c[ring])


def _two_discs(gap):
    num = Numerics()
    case = build_box("two", 6.0, 6.0, 1 / 10, 10.0, WALLS,
                     bodies=({"shape": "disc", "center": (3.0, 3.0 - 0.5 - gap / 2), "radius": 0.5},
                             {"shape": "disc", "center": (3.0, 3.0 + 0.5 + gap / 2), "radius": 0.5}))
    st, s, pairs = _pairs(case, num)
    kind, body = jnp.asarray(case.kind), jnp.asarray(case.body)
    own, oth = phases.body_colors(pairs, kind, body, st.h)
    f = rigid.repulsive_force(pairs, kind, body, own, oth, case.dp, 1.0)
    fb = np.asarray(rigid.body_sum(f, body, 2))
    return case, st, np.asarray(f), fb


def test_repulsion_range_and_symmetry():
    """Eq (27): zero when the discs are farther apart than the colour support, otherwise the total
    forces on two mirror-image discs are equal and opposite and push them apart."""
    case, st, f, fb = _two_discs(gap=2 * 1.33 / 10 * 2 + 0.05)  # gap beyond 2h between surfaces
    assert np.all(f == 0.0)
    case, st, f, fb = _two_discs(gap=0.1)
    assert fb[0, 1] < 0 < fb[1, 1]  # lower disc pushed down, upper pushed up
    # mirror symmetry about y = 3: equal and opposite to roundoff
    np.testing.assert_allclose(fb[0], -fb[1], rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize(
    "bodies, message",
    [
        (({"shape": "disc", "center": (2.0, 2.0), "radius": 0.5},
          {"shape": "disc", "center": (2.5, 2.0), "radius": 0.5}), "overlap"),
        (({"shape": "disc", "center": (0.3, 2.0), "radius": 0.5},), "crosses a wall"),
        (({"shape": "disc", "center": (2.0, 2.0), "radius": 0.2},), "rings"),
    ],
)
def test_bad_bodies_are_rejected(bodies, message):
    with pytest.raises(ValueError, match=message):
        build_box("bad", 4.0, 4.0, 1 / 8, 10.0, WALLS, bodies=bodies)


def test_twenty_bodies_step():
    """24 discs settle for a few steps: no NaN, every body moves down, nobody is lost."""
    centres = [(0.75 + 1.5 * i, 1.5 + 1.5 * j) for i in range(6) for j in range(4)]
    bodies = tuple({"shape": "disc", "center": c, "radius": 0.5, "V": 100.0, "D": 1.5}
                   for c in centres)
    case = build_box("many", 9.0, 8.0, 1 / 6, 20.0, WALLS, gravity=(0.0, -1.0), bodies=bodies,
                     repulsion=1.0)
    st = make_stepper(case)
    s0 = st.init(case.params)
    nb = st.allocate(s0)
    (s, _), d = jax.jit(make_rollout(st, 5, checkpoint=False))(s0, nb, case.params)
    assert case.n_bodies == 24
    assert bool(jnp.all(d.finite))
    assert np.all(np.asarray(s.body_u[:, 1]) < 0)


def test_free_disc_in_couette_turns_at_half_the_shear_rate():
    """SDR at Rep = 0.1 (section 3.3): a free disc in shear rotates at omega ~ -G/2 (Jeffery, the
    low-Rep limit; code convention counter-clockwise positive, walls turn it clockwise).

    r/dp = 4, H/r = 6, t = 0.25 (2.5 viscous times r^2/nu: the rotation has settled). Measured
    omega/G = 0.47 here with the default hybrid viscous form; the per-component form (15) gives
    the wrong sign (experiments/sdr). The band 0.40-0.55 allows the coarse-resolution and
    confinement offset, and fails for any spurious torque of order V omega.
    """
    from jsph.cases.shear import build_sdr

    num = Numerics()
    case = build_sdr(resolution=4.0, re=0.1, height=6.0, length=6.0, numerics=num)
    st = make_stepper(case, num)
    nb = st.allocate()
    s = st.init(case.params, nb)
    roll = jax.jit(make_rollout(st, 100, checkpoint=False))
    while float(s.t) < 0.25:
        (s, nb), d = roll(s, nb, case.params)
        assert bool(np.all(d.finite)) and not bool(np.any(d.overflow))
    w = -float(s.body_omega[0])
    assert 0.40 < w < 0.55, w
    assert abs(float(s.body_x[0, 1]) - 3.0) < 0.01  # stays on the centreline (symmetry)


def test_wall_contact_force_range_and_direction():
    """The body-wall contact force (eq-27 kind): zero beyond the colour support, pushing the body
    away from the wall (up, from the bottom) inside it, and linear in c_w."""
    def body_force(gap, c_w):
        case = build_box("wc", 3.0, 3.0, 1 / 10, 39.1, WALLS,
                         bodies=({"shape": "disc", "center": (1.5, 0.5 + gap), "radius": 0.5,
                                  "V": 100.0, "D": 1.5},))
        st, s, pairs = _pairs(case)
        own, _ = phases.body_colors(pairs, jnp.asarray(case.kind), jnp.asarray(case.body), st.h)
        wall_c = phases.wall_color(pairs, jnp.asarray(case.kind), st.h)
        f = rigid.wall_contact_force(pairs, jnp.asarray(case.kind), own, wall_c, case.dp, c_w)
        psi = operators.number_density(pairs, case.n, st.h)
        return np.asarray(jnp.sum(f / psi[:, None], axis=0))

    far = body_force(2 * 1.33 / 10 * 2 + 0.05, 10.0)  # surface farther than 2h from the wall
    assert np.all(far == 0.0)
    near = body_force(0.06, 10.0)
    # up; sideways only the ring layout's asymmetry (measured 7e-8 of the vertical force)
    assert near[1] > 0 and abs(near[0]) < 1e-5 * near[1]
    np.testing.assert_allclose(body_force(0.06, 30.0), 3.0 * near, rtol=1e-12,
                               atol=1e-12 * near[1])


def test_wall_contact_keeps_a_settling_disc_out_of_the_bottom_and_enters_the_time_step():
    """A heavy disc (D 2.5) released 2 dp above the bottom wall: without the contact force it
    sinks into the wall layers within 40 steps (measured: surface 1.0 dp below the wall, a fluid
    particle pushed out of the domain); with c_w = 100 its surface stays at least 0.5 dp above
    the wall (measured 0.58 dp). The contact acceleration of the last step bounds the next
    step (eq 18 force limit): from a state whose a_contact is 1e4 the step is
    gamma sqrt(h / (a_buoyancy + 1e4)).

    Zero-gradient walls: with the default extrapolated wall pressure the disc comes to 0.38 dp
    (c_w 100) and, without Numerics.wall_reflection, the single fluid row under it is squeezed
    into the wall (3 particles past 0.5 dp inside it in 40 steps; c_w 300: 0.66 dp, 2; c_w 1000:
    0.94 dp, 1): the test below."""
    dp = 1 / 8
    case = build_box("wallc", 2.0, 2.0, dp, 39.1, WALLS, gravity=(0.0, -1.0),
                     bodies=({"shape": "disc", "center": (1.0, 0.5 + 2 * dp), "radius": 0.5,
                              "V": 100.0, "D": 2.5},))
    st = make_stepper(case, Numerics(wall_pressure="zero_gradient"))
    s0 = st.init(case.params)
    nb = st.allocate(s0)
    roll = jax.jit(make_rollout(st, 40, checkpoint=False))

    def run(c_w, state=s0):
        p = eqx.tree_at(lambda q: q.wall_repulsion, case.params, jnp.asarray(c_w))
        (s, _), d = roll(state, nb, p)
        return (np.asarray(d.body_x)[:, 0, 1] - 0.5) / dp, d

    gap0, d0 = run(0.0)
    assert gap0.min() < 0.0 or int(d0.n_escaped.max()) > 0  # nothing else keeps it out
    gap, d = run(100.0)
    assert gap.min() >= 0.5 and int(d.n_escaped.max()) == 0, gap.min()
    assert not bool(d.overflow.any())
    _, d_stiff = run(100.0, eqx.tree_at(lambda s: s.a_contact, s0, jnp.asarray(1e4)))
    expect = Numerics().gamma * np.sqrt(st.h / ((1 - 1 / 2.5) + 1e4))
    np.testing.assert_allclose(float(d_stiff.dt[0]), expect, rtol=1e-12)


def test_reflection_puts_back_the_fluid_row_a_body_squeezes_into_a_wall():
    """The known limit of the wall pressure (Numerics.wall_reflection): the D 2.5 disc of the test
    above, released 2 dp above the bottom with c_w = 100 and the default extrapolated walls,
    squeezes the fluid row under it into the wall: without the reflection 3 fluid particles were
    more than 0.5 dp inside it by step 28 of 40 (measured), with it none left the domain and
    every fluid particle ends inside the box (measured: 30 reflections from step 22 on).
    reflect_at_walls itself: a fluid particle 0.2 dp below the bottom wall's surface and one
    0.3 dp above the top's are mirrored with their velocity into the wall removed; one 0.7 dp
    inside (past the escape line) and a solid particle are left alone."""
    dp = 1 / 8
    case = build_box("wallr", 2.0, 2.0, dp, 39.1, WALLS, gravity=(0.0, -1.0), wall_repulsion=100.0,
                     bodies=({"shape": "disc", "center": (1.0, 0.5 + 2 * dp), "radius": 0.5,
                              "V": 100.0, "D": 2.5},))
    fluid = case.kind == FLUID
    for reflect in (True, False):
        st = make_stepper(case, Numerics(wall_reflection=reflect))
        s0 = st.init(case.params)
        (s, _), d = jax.jit(make_rollout(st, 40, checkpoint=False))(s0, st.allocate(s0),
                                                                     case.params)
        assert not bool(d.overflow.any()) and bool(d.finite.all())
        if reflect:
            assert int(d.n_escaped.max()) == 0 and int(d.n_reflected.sum()) > 0
            y = np.asarray(s.r)[fluid, 1]
            assert y.min() >= 0.0 and y.max() <= 2.0
        else:
            assert int(d.n_escaped.max()) > 0 and int(d.n_reflected.sum()) == 0
    ctx = step_context(case, Numerics(), case_arrays(case))
    idx = np.flatnonzero(fluid)[:3]
    sol = int(np.flatnonzero(case.kind == SOLID)[0])
    assert not np.any(case.kind[idx] == WALL)
    r = np.array(case.positions)
    u = np.zeros_like(r)
    r[idx] = [[0.4, -0.2 * dp], [0.9, 2.0 + 0.3 * dp], [1.3, -0.7 * dp]]
    u[idx] = [[0.1, -1.0], [0.2, 1.0], [0.0, -1.0]]
    r[sol], u[sol] = [1.0, -0.1 * dp], [0.0, -1.0]
    r2, u2, n = (np.asarray(x) for x in reflect_at_walls(ctx, jnp.asarray(r), jnp.asarray(u)))
    assert int(n) == 2
    np.testing.assert_allclose(r2[idx[:2]], [[0.4, 0.2 * dp], [0.9, 2.0 - 0.3 * dp]], atol=1e-14)
    np.testing.assert_allclose(u2[idx[:2]], [[0.1, 0.0], [0.2, 0.0]], atol=0)
    np.testing.assert_array_equal(r2[[idx[2], sol]], r[[idx[2], sol]])
    np.testing.assert_array_equal(u2[[idx[2], sol]], u[[idx[2], sol]])


@pytest.mark.parametrize("res", [6, 8, 11, 18])
def test_exact_inertia_gives_the_body_its_shapes_mass_and_moment(res):
    """Numerics(body_inertia='exact') at d/dp 6, 8, 11, 18: a disc's particle volume sum 1/psi
    differs from pi r^2 (measured +4.8 %, +0.8 %, -2.6 %, -0.1 %), so a force F on the
    particles accelerates the body by F / (rho sum 1/psi); the exact-inertia reduction turns
    that into F / (rho pi r^2), and a torque T into T / (rho pi r^4 / 2), leaving the uniform
    (gravity) part alone. Checked on the disc's own psi at each resolution."""
    dp = 1.0 / res
    case = build_box("vol", 2.0, 2.0, dp, 39.1, WALLS,
                     bodies=({"shape": "disc", "center": (1.0, 1.0), "radius": 0.5, "V": 100.0,
                              "D": 1.5},))
    st, s, pairs = _pairs(case)
    psi = jax.jit(operators.number_density, static_argnums=(1, 2))(pairs, case.n, st.h)
    body = jnp.asarray(case.body)
    on = np.asarray(case.body) == 0
    v_part = float(np.sum(1.0 / np.asarray(psi)[on]))
    v_exact, i_exact = math.pi / 4, math.pi / 32
    assert v_exact == pytest.approx(case.body_volume[0]) and i_exact == pytest.approx(
        case.body_inertia[0])
    assert abs(v_part / v_exact - 1) > 1e-4  # the particle volume is not exact
    centre = s.body_x
    lever = np.asarray(s.r) - np.asarray(centre[0])
    i_part = float(np.sum((lever**2).sum(1)[on] / np.asarray(psi)[on]))
    dt, rho = 0.01, 1.5
    force, torque, g_acc = np.array([0.3, -0.7]), 0.2, np.array([0.0, -1.0 / 3.0])
    u_old, om_old = np.array([[0.1, -0.2]]), np.array([0.05])
    # particle velocities after a step: old rigid motion + uniform part + force and torque over
    # the particle mass and moment
    du = dt * (g_acc + force / (rho * v_part))
    dom = dt * torque / (rho * i_part)
    u = (u_old[0] + du + rigid.perp(om_old[0] + dom, jnp.asarray(lever)))
    u = jnp.where(jnp.asarray(on)[:, None], u, 0.0)
    u_t, om, _ = rigid.exact_inertia_velocities(
        s.r, u, psi, body, 1, centre, st.displacement, jnp.asarray(u_old), jnp.asarray(om_old),
        jnp.broadcast_to(jnp.asarray(g_acc), s.r.shape), dt, jnp.asarray(case.body_volume),
        jnp.asarray(case.body_inertia))
    np.testing.assert_allclose(np.asarray(u_t[0]),
                               u_old[0] + dt * (g_acc + force / (rho * v_exact)), rtol=1e-10)
    np.testing.assert_allclose(float(om[0]), om_old[0] + dt * torque / (rho * i_exact),
                               rtol=1e-10)
