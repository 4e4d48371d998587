"""Rigid bodies: rigidity constraint (eqs 9-12), inter-body repulsion (eq 27), body-wall contact.

Contract: body reductions are ``jax.ops.segment_sum`` over the body id (id B = "no body" is dropped),
so any number of bodies costs the same code. Lever arms use the periodic displacement function.

Two and three dimensions, one code: in 2-D the angular velocity of a body is a scalar (about z),
its moment of inertia a scalar and its orientation the rotation angle; in 3-D they are a 3-vector,
a 3x3 inertia tensor I = sum_j V_j (|r|^2 1 - r r^T) (omega = I^-1 L) and a unit quaternion
(w, x, y, z), advanced by exact rotations. The dimension is read from the last axis of the
positions (or lever arms).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from jsph.pairs import Pairs, at_i, pair_dot
from jsph.phases import SOLID, WALL


def cross2(a, b):
    """z-component of a x b for 2-vectors, (..., 2) x (..., 2) -> (...)."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def perp(omega, r):
    """omega z_hat x r for scalar omega (...), r (..., 2)."""
    return jnp.stack([-omega * r[..., 1], omega * r[..., 0]], axis=-1)


def cross(a, b):
    """a x b: its z-component (...) for 2-vectors, the vector (..., 3) for 3-vectors."""
    if a.shape[-1] == 2:
        return cross2(a, b)
    return jnp.cross(a, b)


def omega_cross(omega, r):
    """omega x r: omega a scalar (...) about z in 2-D or a vector (..., 3) in 3-D; r (..., d)."""
    if r.shape[-1] == 2:
        return perp(omega, r)
    return jnp.cross(omega, r)


def _sinc_terms(theta2):
    """(sin t / t, (1 - cos t) / t^2) of t = sqrt(theta2), with their Taylor series near 0 (finite
    values and gradients at t = 0, double-where)."""
    small = theta2 < 1e-8
    t2 = jnp.where(small, 1.0, theta2)
    t = jnp.sqrt(t2)
    s1 = jnp.where(small, 1.0 - theta2 / 6.0, jnp.sin(t) / t)
    s2 = jnp.where(small, 0.5 - theta2 / 24.0, (1.0 - jnp.cos(t)) / t2)
    return s1, s2


def rotate_vector(v, phi):
    """Rotate 3-vectors v (N, 3) by rotation vectors phi (N, 3) (axis phi / |phi|, angle |phi|;
    Rodrigues' formula v + s1 phi x v + s2 phi x (phi x v))."""
    s1, s2 = _sinc_terms(jnp.sum(phi * phi, axis=-1))
    pv = jnp.cross(phi, v)
    return v + s1[..., None] * pv + s2[..., None] * jnp.cross(phi, pv)


def quaternion_from_rotation(phi):
    """Unit quaternion (w, x, y, z) of the rotation vector phi (..., 3)."""
    theta2 = jnp.sum(phi * phi, axis=-1)
    small = theta2 < 1e-8
    t = jnp.sqrt(jnp.where(small, 1.0, theta2))
    half_sinc = jnp.where(small, 0.5 - theta2 / 48.0, jnp.sin(0.5 * t) / t)  # sin(t/2) / t
    w = jnp.where(small, 1.0 - theta2 / 8.0, jnp.cos(0.5 * t))
    return jnp.concatenate([w[..., None], half_sinc[..., None] * phi], axis=-1)


def quaternion_multiply(p, q):
    """Hamilton product p q of quaternions (..., 4): the rotation q followed by p."""
    pw, pv = p[..., :1], p[..., 1:]
    qw, qv = q[..., :1], q[..., 1:]
    w = pw * qw - jnp.sum(pv * qv, axis=-1, keepdims=True)
    v = pw * qv + qw * pv + jnp.cross(pv, qv)
    return jnp.concatenate([w, v], axis=-1)


def rotation_matrix(q):
    """Rotation matrices (..., 3, 3) of unit quaternions q (..., 4) = (w, x, y, z)."""
    w, x, y, z = (q[..., k] for k in range(4))
    return jnp.stack([
        jnp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        jnp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        jnp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def initial_orientation(n_bodies: int, dim: int, dtype):
    """Orientation at t = 0: angles 0 (B,) in 2-D, identity quaternions (B, 4) in 3-D."""
    if dim == 2:
        return jnp.zeros((n_bodies,), dtype)
    return jnp.tile(jnp.asarray([1.0, 0.0, 0.0, 0.0], dtype), (n_bodies, 1))


def advance_orientation(orientation, rotation):
    """The orientation after a rotation by ``rotation`` (the angle (B,) in 2-D, the rotation
    vector (B, 3) in 3-D, about a fixed axis in the world frame): the angle added, or the
    quaternion q(rotation) q, renormalised (the product of unit quaternions is one to
    rounding; the renormalisation keeps it so over many steps)."""
    if orientation.ndim == 1:
        return orientation + rotation
    q = quaternion_multiply(quaternion_from_rotation(rotation), orientation)
    return q / jnp.linalg.norm(q, axis=-1, keepdims=True)


def particle_inertia(vol, r_js, body, n_bodies):
    """Moment of inertia of each body from its particles (eq 10, per unit density):
    sum_j V_j |r_js|^2 (B,) in 2-D, sum_j V_j (|r_js|^2 1 - r_js r_js^T) (B, 3, 3) in 3-D."""
    r2 = jnp.sum(r_js * r_js, axis=-1)
    if r_js.shape[-1] == 2:
        return body_sum(vol * r2, body, n_bodies)
    eye = jnp.eye(3, dtype=r_js.dtype)
    t = r2[:, None, None] * eye - r_js[:, :, None] * r_js[:, None, :]
    return body_sum(vol[:, None, None] * t, body, n_bodies)


def angular_velocity(inertia, angular_momentum):
    """omega = I^-1 L: a division in 2-D, a 3x3 solve per body in 3-D."""
    if inertia.ndim == 1:
        return angular_momentum / inertia
    return jnp.linalg.solve(inertia, angular_momentum[..., None])[..., 0]


def world_inertia(inertia0, orientation):
    """The exact inertia of each body in the world frame: the scalar (B,) in 2-D; in 3-D
    R I_0 R^T with I_0 (B, 3, 3) the tensor at t = 0 and R the rotation since then."""
    if inertia0.ndim == 1:
        return inertia0
    r = rotation_matrix(orientation)
    return jnp.einsum("bij,bjk,blk->bil", r, inertia0, r)


def body_sum(values, body, n_bodies):
    """sum over the particles of each body, (N, ...) -> (B, ...); particles with body = B dropped."""
    return jax.ops.segment_sum(values, body, num_segments=n_bodies)


def body_centroids(positions, psi, body, n_bodies, reference, displacement):
    """Volume-weighted centre of each body, r_s = sum_j r_j / psi_j / M_s (with M_s of eq 12).

    ``reference`` (B, d) is a point near each body (its previous centre): lever arms are taken
    relative to it with the minimum image, so a body straddling a periodic side stays whole.
    """
    return reference + centroid_frame(positions, psi, body, n_bodies, reference, displacement)[1]


def centre_velocities(u, vol, r_jc, m, body, n_bodies):
    """Eqs (9)-(10) about the volume-weighted centre: u_c = sum_j V_j u_j / M_s and
    omega = I_s^-1 sum_j V_j r_jc x u_j, I_s of :func:`particle_inertia`. Returns
    (u_c (B, d), omega, I_s)."""
    inertia = particle_inertia(vol, r_jc, body, n_bodies)
    u_c = body_sum(vol[:, None] * u, body, n_bodies) / m[:, None]
    ang = cross(r_jc, u)
    omega = angular_velocity(inertia, body_sum(vol.reshape(vol.shape + (1,) * (ang.ndim - 1))
                                                * ang, body, n_bodies))
    return u_c, omega, inertia


def centroid_frame(positions, psi, body, n_bodies, reference, displacement):
    """Each body's volume-weighted centre of eq (12) with the current weights 1/psi, as an offset
    from its reference point: returns (lever arms from the reference (N, d), that offset (B, d),
    lever arms from the centre (N, d), volumes 1/psi (N,), M_s (B,)).

    The reference point moves rigidly with the body's particles, but the weights change as the
    fluid around the body rearranges, so the two points drift apart by a fraction of dp; eqs
    (9)-(10) are taken about the centre, where sum_j r_js / psi_j = 0.
    """
    b = jnp.minimum(body, n_bodies - 1)
    d = jax.vmap(displacement)(positions, reference[b])
    vol = 1.0 / psi
    m = body_sum(vol, body, n_bodies)
    shift = body_sum(vol[:, None] * d, body, n_bodies) / m[:, None]
    return d, shift, d - shift[b], vol, m


def rigid_body_velocities(positions, u, psi, body, n_bodies, centroid, displacement):
    """Translational and angular velocity of each body (eqs 9, 10, 12).

    u_c = (1/M_s) sum_j u_j / psi_j;  omega = I_s^-1 sum_j (r_jc x u_j) / psi_j,
    M_s = sum_j 1/psi_j, I_s = sum_j |r_jc|^2 / psi_j in 2-D (the tensor of
    :func:`particle_inertia` in 3-D), with r_jc the lever arm from the volume-weighted centre c of
    the current weights (:func:`centroid_frame`). ``centroid`` (B, d) is the body's reference
    point (its centre at t = 0, carried rigidly since); the returned u_t is the velocity of that
    point, u_c + omega x (reference - c), so that a rigid field is returned unchanged whatever
    the weights (about the reference point itself the moment sum_j r_js / psi_j would add a
    spurious M_s (c - reference) x u_c to the angular momentum every step). Returns u_t (B, d),
    omega (B,) in 2-D or (B, 3) in 3-D, lever arms from the reference point (N, d).
    """
    r_js, shift, r_jc, vol, m = centroid_frame(positions, psi, body, n_bodies, centroid,
                                               displacement)
    u_c, omega, _ = centre_velocities(u, vol, r_jc, m, body, n_bodies)
    return u_c - omega_cross(omega, shift), omega, r_js


def exact_inertia_velocities(positions, u, psi, body, n_bodies, centroid, displacement,
                             body_u_old, body_omega_old, uniform_acc, dt, volume, inertia,
                             orientation=None):
    """Body velocities of eqs (9)-(10) as if the body had its shape's exact volume and moment of
    inertia (beyond the paper; ``Numerics(body_inertia='exact')``).

    Over a step the particles' velocity changes by the fluid and contact forces per unit mass
    plus ``uniform_acc`` (N, d) (body force and the reduced gravity (1 - 1/rho) g, which do not
    depend on the volume). The part of the body's change that is not the volume-weighted mean of
    ``uniform_acc`` dt is a force over the particle mass rho sum 1/psi, so it is rescaled by
    (sum 1/psi) / ``volume``; the change of omega, a torque over rho sum |r|^2/psi, by
    (sum |r|^2/psi) / ``inertia``. In 3-D the change of angular momentum I_part (omega - omega_old)
    is divided by the exact tensor instead: omega = omega_old + I^-1 I_part (omega - omega_old),
    with ``inertia`` (B, 3, 3) the exact tensor at t = 0 turned by ``orientation`` (B, 4) to the
    world frame. Returns (u_t, omega, lever arms r_js)."""
    r_js, shift, r_jc, vol, v_part = centroid_frame(positions, psi, body, n_bodies, centroid,
                                                    displacement)
    u_c, omega, i_part = centre_velocities(u, vol, r_jc, v_part, body, n_bodies)
    a_mean = body_sum(vol[:, None] * uniform_acc, body, n_bodies) / v_part[:, None]
    # the old rigid motion's velocity at the centre, plus the volume-independent part
    kept = body_u_old + omega_cross(body_omega_old, shift) + dt * a_mean
    u_c = kept + (u_c - kept) * (v_part / volume)[:, None]
    if i_part.ndim == 1:
        omega = body_omega_old + (omega - body_omega_old) * (i_part / inertia)
    else:
        d_ang = jnp.einsum("bij,bj->bi", i_part, omega - body_omega_old)
        omega = body_omega_old + angular_velocity(world_inertia(inertia, orientation), d_ang)
    return u_c - omega_cross(omega, shift), omega, r_js


def rigid_velocity(u_t, omega, r_js, body, n_bodies):
    """u_i = u_t + omega x r_is for each body particle (eq 11). (N, d), garbage off bodies."""
    b = jnp.minimum(body, n_bodies - 1)
    return u_t[b] + omega_cross(omega[b], r_js)


def apply_rigidity(positions, u, psi, kind, body, n_bodies, centroid, displacement):
    """Impose eqs (9)-(11) on the solid particles; returns (u, u_t, omega)."""
    u_t, omega, r_js = rigid_body_velocities(
        positions, u, psi, body, n_bodies, centroid, displacement
    )
    u_rigid = rigid_velocity(u_t, omega, r_js, body, n_bodies)
    u_new = jnp.where((kind == SOLID)[:, None], u_rigid, u)
    return u_new, u_t, omega


def rotate(v, angle):
    """Rotate 2-vectors v (N, 2) by angles (N,), or 3-vectors v (N, 3) by rotation vectors
    (N, 3) (:func:`rotate_vector`)."""
    if v.shape[-1] == 3:
        return rotate_vector(v, angle)
    c, s = jnp.cos(angle), jnp.sin(angle)
    return jnp.stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1]], axis=-1)


def _colour_weighted_push(pairs: Pairs, kind, partner, ratio, coefficient, dp):
    """c ratio_i sum_j x_ij / dp over the pairs of ``partner`` (P,) bool within the colour support,
    on the solid particles (the form of eq 27). (N, d)."""
    n = kind.shape[0]
    sel = partner & (pairs.wc > 0)
    s = pair_dot(pairs, sel.astype(pairs.x_ij.dtype), pairs.x_ij, n) / dp
    return jnp.where((kind == SOLID)[:, None], coefficient * ratio[:, None] * s, 0.0)


def repulsive_force(pairs: Pairs, kind, body, own_color, other_color, dp, c_r):
    """Particle-level repulsion between bodies (eq 27):

    f_i = c_r (c^beta_i / c^alpha_i) sum_j x_ij c_hat^beta_j / dp for particle i of body alpha,
    summed over the particles j of other bodies within the colour support (2h). With several
    neighbouring bodies the colour ratio uses the summed colour of all other bodies.
    Zero unless c^beta_i > 0. Returns (N, d) (force per unit volume, dimensionless).
    """
    other = ((at_i(pairs, kind) == SOLID) & (kind[pairs.j] == SOLID)
             & (at_i(pairs, body) != body[pairs.j]))
    ratio = other_color / jnp.where(own_color > 0, own_color, 1.0)
    return _colour_weighted_push(pairs, kind, other, ratio, c_r, dp)


def wall_contact_force(pairs: Pairs, kind, own_color, wall_colour, dp, c_w):
    """Body-wall contact force of the eq-(27) kind (beyond the paper, which has none):

    f_i = c_w (c^w_i / c^alpha_i) sum_j x_ij / dp for a solid particle i of body alpha, over the
    wall particles j within the colour support (2h); c^w is the wall colour
    (:func:`jsph.phases.wall_color`). It pushes a body away from a wall it comes within about
    2h of, as eq (27) pushes bodies apart, and is zero farther away. (N, d), per unit volume."""
    walls = (at_i(pairs, kind) == SOLID) & (kind[pairs.j] == WALL)
    ratio = wall_colour / jnp.where(own_color > 0, own_color, 1.0)
    return _colour_weighted_push(pairs, kind, walls, ratio, c_w, dp)


def contact_acceleration(force, rho, psi, body, n_bodies):
    """Largest body acceleration |sum_i f_i V_i| / sum_i rho_i V_i (V_i = 1/psi_i) of the contact
    forces ``force`` (N, d) over the bodies: the rigid response that the eq-(18) force limit
    bounds (the particles of a body move together, so its own acceleration sets the step)."""
    vol = 1.0 / psi
    total = body_sum(vol[:, None] * force, body, n_bodies)
    mass = body_sum(vol * rho, body, n_bodies)
    s2 = jnp.sum(total * total, axis=-1)
    acc = jnp.where(s2 > 0, jnp.sqrt(jnp.where(s2 > 0, s2, 1.0)), 0.0) / mass  # finite gradient
    return jnp.max(acc) if n_bodies else jnp.zeros((), force.dtype)
