"""Corrected SPH differential operators (paper eqs 13-17) and particle shifting (eq 20).

Contract: every function takes a :class:`jsph.pairs.Pairs` and per-particle arrays of length N and
returns per-particle arrays; sums run over pairs with :func:`jsph.pairs.pair_sum` (a row sum in
the time step's row layout, ``segment_sum`` otherwise). Every operator works in two and three
dimensions: vectors are (N, d) and tensors (N, d, d), d read from the pairs (``Pairs.dim``).
"""

from __future__ import annotations

import jax.numpy as jnp

from jsph import kernels
from jsph.pairs import Pairs, at_i, pair_dot, pair_outer, pair_sum, vdot


def laplacian_constant(dim: int) -> float:
    """2 (d + 2): 8 in 2-D (eqs 14-15, PARAMETERS.md), 10 in 3-D.

    Taylor-expanding f_j about r_i, the pair sum of eq (15) picks up the Hessian contracted with
    the fourth kernel moment sum_j x^k x^l x^m x^n F_ij / (psi_j r^2); modelled as isotropic,
    (a^kl d^mn + a^km d^ln + a^kn d^lm) / (d + 2) up to sign, it gives the sum
    div(grad f) (2 + a^kk) / (2 (d + 2)), hence the factor of :func:`laplacian_factor`. On a
    lattice (a = alpha 1) the result for a quadratic field is exact to rounding in 2-D and 3-D
    (tests)."""
    return 2.0 * (dim + 2)


def number_density(pairs: Pairs, n: int, h):
    """psi_i = sum_j W_ij including the self term W(0) (section 2.2, below eq 6). Shape (N,)."""
    return pair_sum(pairs, pairs.w, n) + kernels.quintic_w(0.0, h, pairs.dim)


def correction_tensor(pairs: Pairs, psi):
    """a_i^{kl} = sum_j r_ji^k dW_ij/dx_i^l / psi_j (eq 17, built with r_ji so a = I on a lattice).

    Returns (N, d, d).
    """
    n = psi.shape[0]  # grad W = F x_ij, so the pair term is -F / psi_j x_ij x_ij^T
    return pair_outer(pairs, pairs.x_ij, pairs.x_ij, -pairs.f_ij / psi[pairs.j], n)


def invert_2x2(a):
    """Inverse of a stack of 2x2 matrices, (N, 2, 2); falls back to identity where singular."""
    det = a[:, 0, 0] * a[:, 1, 1] - a[:, 0, 1] * a[:, 1, 0]
    ok = jnp.abs(det) > 1e-8
    det = jnp.where(ok, det, 1.0)
    inv = jnp.stack(
        [
            jnp.stack([a[:, 1, 1], -a[:, 0, 1]], axis=-1),
            jnp.stack([-a[:, 1, 0], a[:, 0, 0]], axis=-1),
        ],
        axis=-2,
    ) / det[:, None, None]
    eye = jnp.broadcast_to(jnp.eye(2, dtype=a.dtype), a.shape)
    return jnp.where(ok[:, None, None], inv, eye)


def invert_3x3(a):
    """Inverse of a stack of 3x3 matrices by the adjugate, (N, 3, 3); identity where singular."""
    c0 = jnp.cross(a[:, 1], a[:, 2])  # rows of the cofactor matrix (transposed adjugate)
    c1 = jnp.cross(a[:, 2], a[:, 0])
    c2 = jnp.cross(a[:, 0], a[:, 1])
    det = jnp.sum(a[:, 0] * c0, axis=-1)
    ok = jnp.abs(det) > 1e-8
    det = jnp.where(ok, det, 1.0)
    inv = jnp.stack([c0, c1, c2], axis=-1) / det[:, None, None]
    eye = jnp.broadcast_to(jnp.eye(3, dtype=a.dtype), a.shape)
    return jnp.where(ok[:, None, None], inv, eye)


def invert_correction(a):
    """Inverse of the correction tensors of eq (17), (N, d, d) for d = 2 or 3 (closed forms)."""
    d = a.shape[-1]
    if d == 2:
        return invert_2x2(a)
    if d == 3:
        return invert_3x3(a)
    raise ValueError(f"correction tensors must be 2x2 or 3x3, got {d}x{d}")


def gradient(pairs: Pairs, f, psi, a_inv, pair_weight=None):
    """Corrected gradient of a scalar field (eq 13): (grad f)_i = a_i^{-T} sum_j (f_j - f_i) grad W / psi_j.

    f: (N,); a_inv: (N, d, d); optional pair_weight (P,) multiplies each pair (0 drops it, which
    is how walls impose zero normal gradient of pressure). Returns (N, d).
    """
    n = f.shape[0]
    df = (f[pairs.j] - at_i(pairs, f)) / psi[pairs.j] * pairs.f_ij
    if pair_weight is not None:
        df = df * pair_weight
    b = pair_dot(pairs, df, pairs.x_ij, n)  # b^l = sum_j df_ij F_ij x_ij^l
    return jnp.einsum("nl,nlk->nk", b, a_inv)


def velocity_gradient(pairs: Pairs, u, psi, a_inv):
    """Corrected velocity gradient G_i^{mk} = du^m/dx^k (eq 13 applied per component). (N, d, d)."""
    n = u.shape[0]
    du = u[pairs.j] - at_i(pairs, u)
    b = pair_outer(pairs, du, pairs.x_ij, pairs.f_ij / psi[pairs.j], n)  # B^{ml}
    return jnp.einsum("nml,nlk->nmk", b, a_inv)


def divergence(pairs: Pairs, u, psi, a_inv):
    """Corrected velocity divergence (eq 13 contracted): trace of :func:`velocity_gradient`. (N,)."""
    g = velocity_gradient(pairs, u, psi, a_inv)
    return jnp.trace(g, axis1=1, axis2=2)


def harmonic_mean(phi_i, phi_j):
    """phi_ij = 2 phi_i phi_j / (phi_i + phi_j) (eq 16)."""
    return 2.0 * phi_i * phi_j / (phi_i + phi_j)


def laplacian_factor(a):
    """2 (d + 2) / (2 + a^kk) of eq (15) (8 / (2 + a^kk) in 2-D), shape (N,)."""
    return laplacian_constant(a.shape[-1]) / (2.0 + jnp.trace(a, axis1=1, axis2=2))


def scalar_laplacian(pairs: Pairs, f, phi, psi, a):
    """div(phi grad f) for a scalar field (eq 15 with eq 16):

    div(phi grad f)_i [2 + a^kk] = 8 sum_j phi_ij / psi_j (f_i - f_j) x_ij . grad W_ij / r_ij^2.
    f, phi, psi: (N,); a: (N, d, d). Returns (N,).
    """
    n = f.shape[0]
    phi_ij = harmonic_mean(at_i(pairs, phi), phi[pairs.j])
    terms = phi_ij / psi[pairs.j] * (at_i(pairs, f) - f[pairs.j]) * pairs.f_ij
    return laplacian_factor(a) * pair_sum(pairs, terms, n)


def vector_laplacian(pairs: Pairs, u, phi, psi, a, pair_weight=None):
    """div(phi grad u^m) for each velocity component m (eqs 14-15).

    The printed eq (14) lost its index structure in extraction; we apply the scalar form (15)
    component by component, which is exact for quadratic fields on a lattice (tests) and reduces
    to the viscous term of eq (21) for incompressible flow with piecewise-constant viscosity.
    ``pair_weight`` (P,) multiplies each pair: the stepper passes 0 for pairs inside one rigid body
    (see :func:`rigid_pair_weight`). u: (N, d) -> (N, d).
    """
    n = u.shape[0]
    phi_ij = harmonic_mean(at_i(pairs, phi), phi[pairs.j])
    coef = phi_ij / psi[pairs.j] * pairs.f_ij
    if pair_weight is not None:
        coef = coef * pair_weight
    return laplacian_factor(a)[:, None] * pair_dot(pairs, coef, at_i(pairs, u) - u[pairs.j], n)


def vector_laplacian_central(pairs: Pairs, u, phi, psi, a_inv, pair_weight=None):
    """Viscous term in the central pair form of eq (14) as printed:

    L_i^m a_i^{ml} = 8 sum_j phi_ij / psi_j ((u_i - u_j) . r_ij) / r_ij^2 dW_ij/dx_i^l.

    Each pair force lies along r_ij, so the form conserves angular momentum, exerts nothing on
    rigid relative motion and, summed over particles, is the divergence of a symmetric stress: with
    variable phi it is consistent with div(phi (grad u + grad u^T)) for div u = 0 (the Laplacian
    plus 2 grad div u with constant phi). On a Cartesian lattice its fourth kernel moment is not
    isotropic, an error of about 5 % on the lattice (tests). The 8 is 2 (d + 2) in d dimensions
    (:func:`laplacian_constant`). u: (N, d); a_inv: (N, d, d). Returns (N, d).
    """
    n = u.shape[0]
    phi_ij = harmonic_mean(at_i(pairs, phi), phi[pairs.j])
    coef = laplacian_constant(pairs.dim) * phi_ij / psi[pairs.j] * pairs.f_ij / pairs.r**2
    if pair_weight is not None:
        coef = coef * pair_weight
    proj = vdot(at_i(pairs, u) - u[pairs.j], pairs.x_ij)
    b = pair_dot(pairs, coef * proj, pairs.x_ij, n)  # b^l
    return jnp.einsum("nl,nlm->nm", b, a_inv)


def vector_laplacian_hybrid(pairs: Pairs, u, phi, psi, a, a_inv, central_rows,
                            pair_weight=None):
    """Row i of :func:`vector_laplacian_central` where ``central_rows`` (N,) bool, of
    :func:`vector_laplacian` elsewhere, in one pass over the pairs: each row takes one form, so
    the pair terms of the other form are zeroed before the two contractions (the same values as
    the two functions give, to rounding). u: (N, d) -> (N, d)."""
    n = u.shape[0]
    phi_ij = harmonic_mean(at_i(pairs, phi), phi[pairs.j])
    coef = phi_ij / psi[pairs.j] * pairs.f_ij
    coef_c = laplacian_constant(pairs.dim) * phi_ij / psi[pairs.j] * pairs.f_ij / pairs.r**2
    if pair_weight is not None:
        coef = coef * pair_weight
        coef_c = coef_c * pair_weight
    du = at_i(pairs, u) - u[pairs.j]
    proj = vdot(du, pairs.x_ij)
    central_i = at_i(pairs, central_rows)
    b = (pair_dot(pairs, jnp.where(central_i, coef_c * proj, 0.0), pairs.x_ij, n)
         + pair_dot(pairs, jnp.where(central_i, 0.0, coef), du, n))
    return jnp.where(central_rows[:, None], jnp.einsum("nl,nlm->nm", b, a_inv),
                     laplacian_factor(a)[:, None] * b)


def vector_laplacian_diagonal(pairs: Pairs, phi, psi, a, pair_weight=None):
    """d L_i^m / d u_i^m of :func:`vector_laplacian` (the same for every component). (N, d).

    Only the explicit u_i of the pair differences; a neighbour whose own value depends on u_i
    (an extrapolated wall velocity) is not counted. Used to precondition the implicit viscous
    solve (``jsph.step``)."""
    n = psi.shape[0]
    coef = harmonic_mean(at_i(pairs, phi), phi[pairs.j]) / psi[pairs.j] * pairs.f_ij
    if pair_weight is not None:
        coef = coef * pair_weight
    d = laplacian_factor(a) * pair_sum(pairs, coef, n)
    return jnp.broadcast_to(d[:, None], (n, pairs.dim))


def vector_laplacian_central_diagonal(pairs: Pairs, phi, psi, a_inv, pair_weight=None):
    """d L_i^m / d u_i^m of :func:`vector_laplacian_central`:
    sum_l (8 sum_j phi_ij / psi_j F_ij / r_ij^2 x_ij^m x_ij^l) a_inv_i^{lm}. (N, d). Same caveat
    as :func:`vector_laplacian_diagonal`."""
    n = psi.shape[0]
    coef = (laplacian_constant(pairs.dim) * harmonic_mean(at_i(pairs, phi), phi[pairs.j])
            / psi[pairs.j] * pairs.f_ij / pairs.r**2)
    if pair_weight is not None:
        coef = coef * pair_weight
    s = pair_outer(pairs, pairs.x_ij, pairs.x_ij, coef, n)  # (N, m, l): sum coef x^m x^l
    return jnp.einsum("nml,nlm->nm", s, a_inv)


def rigid_pair_weight(pairs: Pairs, is_solid, body):
    """0 for pairs of two particles of the same rigid body, 1 otherwise. Shape (P,).

    Eq (14) as printed is a central pair form, (u_i - u_j) . r_ij, which vanishes pair by pair for
    the rigid relative motion u_i - u_j = omega x r_ij that the constraint (9-12) imposes inside a
    body: a rigid body exerts no viscous force on itself. The per-component form (15) does not
    vanish for a rotating pair; summed over the body it is a spurious internal torque of order
    V omega that brakes the rotation (SDR gave omega/G of the wrong sign, experiments/sdr). Giving
    same-body pairs weight 0 restores the property of eq (14) exactly while keeping the isotropic,
    quadratic-exact form (15) for every fluid and fluid-solid pair.
    """
    same = at_i(pairs, is_solid) & is_solid[pairs.j] & (at_i(pairs, body) == body[pairs.j])
    return jnp.where(same, 0.0, 1.0).astype(pairs.r.dtype)


def shifting_displacement(pairs: Pairs, n: int, u_max, dt, zeta, movable, cap=None):
    """Artificial particle displacement (eq 20, Xu et al. 2009):

    dr_i = zeta * max_k |u_k| * sum_j (x_ij / r_ij^3) r_av,i^2 * dt, with r_av,i = sum_j r_ij / J_n,
    applied only where ``movable`` (fluid particles). The same form is used in 3-D.
    Returns (N, d).

    ``cap`` (optional, beyond the paper): |dr_i| is bounded by ``cap * r_av,i``. The sum grows as
    1 / r^3 when two particles approach, so on a disordered set a few particles get shifts of
    several spacings (17.8 dp measured on a lattice perturbed by 0.2 dp); the bound keeps the
    shift a small, dt-independent fraction of the spacing where the formula is singular.
    """
    m = pairs.mask.astype(pairs.r.dtype)
    count = pair_sum(pairs, m, n)
    r_av = pair_sum(pairs, m * pairs.r, n) / jnp.maximum(count, 1.0)
    s = pair_dot(pairs, m / pairs.r**3, pairs.x_ij, n)
    dr = zeta * u_max * dt * (r_av**2)[:, None] * s
    if cap is not None:
        mag2 = vdot(dr, dr)
        lim = cap * r_av
        big = mag2 > lim * lim
        scale = lim / jnp.sqrt(jnp.where(big, mag2, 1.0))  # double-where: finite gradient at 0
        dr = jnp.where(big[:, None], dr * scale[:, None], dr)
    return jnp.where(movable[:, None], dr, 0.0)
