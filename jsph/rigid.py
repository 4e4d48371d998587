"""Rigid bodies: rigidity constraint (eqs 9-12), inter-body repulsion (eq 27), body-wall contact.

Contract: body reductions are ``jax.ops.segment_sum`` over the body id (id B = "no body" is dropped),
so any number of bodies costs the same code. Lever arms use the periodic displacement function.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from jsph.pairs import Pairs, pair_sum
from jsph.phases import SOLID, WALL


def cross2(a, b):
    """z-component of a x b for 2-vectors, (..., 2) x (..., 2) -> (...)."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def perp(omega, r):
    """omega z_hat x r for scalar omega (...), r (..., 2)."""
    return jnp.stack([-omega * r[..., 1], omega * r[..., 0]], axis=-1)


def body_sum(values, body, n_bodies):
    """sum over the particles of each body, (N, ...) -> (B, ...); particles with body = B dropped."""
    return jax.ops.segment_sum(values, body, num_segments=n_bodies)


def body_centroids(positions, psi, body, n_bodies, reference, displacement):
    """Volume-weighted centre of each body, r_s = sum_j r_j / psi_j / M_s (with M_s of eq 12).

    ``reference`` (B, 2) is a point near each body (its previous centre): lever arms are taken
    relative to it with the minimum image, so a body straddling a periodic side stays whole.
    """
    ref_j = reference[jnp.minimum(body, n_bodies - 1)]
    d = jax.vmap(displacement)(positions, ref_j)
    vol = 1.0 / psi
    m = body_sum(vol, body, n_bodies)
    mean_d = body_sum(vol[:, None] * d, body, n_bodies) / m[:, None]
    return reference + mean_d


def rigid_body_velocities(positions, u, psi, body, n_bodies, centroid, displacement):
    """Translational and angular velocity of each body (eqs 9, 10, 12).

    u_t = (1/M_s) sum_j u_j / psi_j;  omega = (1/I_s) sum_j (r_js x u_j) / psi_j,
    M_s = sum_j 1/psi_j, I_s = sum_j |r_js|^2 / psi_j. Returns (B, 2), (B,), lever arms (N, 2).
    """
    c_j = centroid[jnp.minimum(body, n_bodies - 1)]
    r_js = jax.vmap(displacement)(positions, c_j)
    vol = 1.0 / psi
    m = body_sum(vol, body, n_bodies)
    inertia = body_sum(vol * jnp.sum(r_js**2, axis=-1), body, n_bodies)
    u_t = body_sum(vol[:, None] * u, body, n_bodies) / m[:, None]
    omega = body_sum(vol * cross2(r_js, u), body, n_bodies) / inertia
    return u_t, omega, r_js


def exact_inertia_velocities(positions, u, psi, body, n_bodies, centroid, displacement,
                             body_u_old, body_omega_old, uniform_acc, dt, volume, inertia):
    """Body velocities of eqs (9)-(10) as if the body had its shape's exact volume and moment of
    inertia (beyond the paper; ``Numerics(body_inertia='exact')``).

    Over a step the particles' velocity changes by the fluid and contact forces per unit mass
    plus ``uniform_acc`` (N, 2) (body force and the reduced gravity (1 - 1/rho) g, which do not
    depend on the volume). The part of the body's change that is not the volume-weighted mean of
    ``uniform_acc`` dt is a force over the particle mass rho sum 1/psi, so it is rescaled by
    (sum 1/psi) / ``volume``; the change of omega, a torque over rho sum |r|^2/psi, by
    (sum |r|^2/psi) / ``inertia``. Returns (u_t, omega, lever arms r_js)."""
    u_t, omega, r_js = rigid_body_velocities(positions, u, psi, body, n_bodies, centroid,
                                             displacement)
    vol = 1.0 / psi
    v_part = body_sum(vol, body, n_bodies)
    i_part = body_sum(vol * jnp.sum(r_js**2, axis=-1), body, n_bodies)
    a_mean = body_sum(vol[:, None] * uniform_acc, body, n_bodies) / v_part[:, None]
    kept = body_u_old + dt * a_mean
    u_t = kept + (u_t - kept) * (v_part / volume)[:, None]
    omega = body_omega_old + (omega - body_omega_old) * (i_part / inertia)
    return u_t, omega, r_js


def rigid_velocity(u_t, omega, r_js, body, n_bodies):
    """u_i = u_t + omega x r_is for each body particle (eq 11). (N, 2), garbage off bodies."""
    b = jnp.minimum(body, n_bodies - 1)
    return u_t[b] + perp(omega[b], r_js)


def apply_rigidity(positions, u, psi, kind, body, n_bodies, centroid, displacement):
    """Impose eqs (9)-(11) on the solid particles; returns (u, u_t, omega)."""
    u_t, omega, r_js = rigid_body_velocities(
        positions, u, psi, body, n_bodies, centroid, displacement
    )
    u_rigid = rigid_velocity(u_t, omega, r_js, body, n_bodies)
    u_new = jnp.where((kind == SOLID)[:, None], u_rigid, u)
    return u_new, u_t, omega


def rotate(v, angle):
    """Rotate 2-vectors v (N, 2) by angles (N,)."""
    c, s = jnp.cos(angle), jnp.sin(angle)
    return jnp.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]], axis=-1)


def _colour_weighted_push(pairs: Pairs, kind, partner, ratio, coefficient, dp):
    """c ratio_i sum_j x_ij / dp over the pairs of ``partner`` (P,) bool within the colour support,
    on the solid particles (the form of eq 27). (N, 2)."""
    n = kind.shape[0]
    sel = partner & (pairs.wc > 0)
    s = pair_sum(pairs, jnp.where(sel[:, None], pairs.x_ij, 0.0), n) / dp
    return jnp.where((kind == SOLID)[:, None], coefficient * ratio[:, None] * s, 0.0)


def repulsive_force(pairs: Pairs, kind, body, own_color, other_color, dp, c_r):
    """Particle-level repulsion between bodies (eq 27):

    f_i = c_r (c^beta_i / c^alpha_i) sum_j x_ij c_hat^beta_j / dp for particle i of body alpha,
    summed over the particles j of other bodies within the colour support (2h). With several
    neighbouring bodies the colour ratio uses the summed colour of all other bodies.
    Zero unless c^beta_i > 0. Returns (N, 2) (force per unit volume, dimensionless).
    """
    other = ((kind[pairs.i] == SOLID) & (kind[pairs.j] == SOLID)
             & (body[pairs.i] != body[pairs.j]))
    ratio = other_color / jnp.where(own_color > 0, own_color, 1.0)
    return _colour_weighted_push(pairs, kind, other, ratio, c_r, dp)


def wall_contact_force(pairs: Pairs, kind, own_color, wall_colour, dp, c_w):
    """Body-wall contact force of the eq-(27) kind (beyond the paper, which has none):

    f_i = c_w (c^w_i / c^alpha_i) sum_j x_ij / dp for a solid particle i of body alpha, over the
    wall particles j within the colour support (2h); c^w is the wall colour
    (:func:`jsph.phases.wall_color`). It pushes a body away from a wall it comes within about
    2h of, as eq (27) pushes bodies apart, and is zero farther away. (N, 2), per unit volume."""
    walls = (kind[pairs.i] == SOLID) & (kind[pairs.j] == WALL)
    ratio = wall_colour / jnp.where(own_color > 0, own_color, 1.0)
    return _colour_weighted_push(pairs, kind, walls, ratio, c_w, dp)


def contact_acceleration(force, rho, psi, body, n_bodies):
    """Largest body acceleration |sum_i f_i V_i| / sum_i rho_i V_i (V_i = 1/psi_i) of the contact
    forces ``force`` (N, 2) over the bodies: the rigid response that the eq-(18) force limit
    bounds (the particles of a body move together, so its own acceleration sets the step)."""
    vol = 1.0 / psi
    total = body_sum(vol[:, None] * force, body, n_bodies)
    mass = body_sum(vol * rho, body, n_bodies)
    s2 = jnp.sum(total * total, axis=-1)
    acc = jnp.where(s2 > 0, jnp.sqrt(jnp.where(s2 > 0, s2, 1.0)), 0.0) / mass  # finite gradient
    return jnp.max(acc) if n_bodies else jnp.zeros((), force.dtype)
