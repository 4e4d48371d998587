"""Pressure Poisson equation (eq 24), matrix-free and symmetric, solved with CG.

Contract: ``ppe_weights`` computes the pair coefficients once per step; ``ppe_apply`` is the
symmetric positive semi-definite operator (a weighted graph Laplacian on the non-wall particles,
identity on wall rows); ``solve_pressure`` calls ``jax.scipy.sparse.linalg.cg`` (implicitly
differentiated) with a Jacobi preconditioner and a warm start, and reports the true residual.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax.scipy.sparse.linalg import cg

from jsph import operators
from jsph.pairs import Pairs, pair_sum


def ppe_weights(pairs: Pairs, psi, rho_plus, active):
    """Symmetric pair weights w_ij >= 0 of the scaled eq (24).

    Multiplying row i of eq (15) (with phi = 1/rho+) by -(2 + a^kk_i) / (8 psi_i) gives
    sum_j w_ij (p_i - p_j) with w_ij = -phi_ij F_ij / (psi_i psi_j), symmetric in i, j because
    phi_ij (eq 16) and F_ij are. Pairs touching a wall get w = 0: that is the zero-gradient
    (Neumann) wall condition of the paper, p_wall = p_i. Returns (P,).
    """
    phi = 1.0 / rho_plus
    phi_ij = operators.harmonic_mean(phi[pairs.i], phi[pairs.j])
    both = active[pairs.i] & active[pairs.j] & pairs.mask
    w = -phi_ij * pairs.f_ij / (psi[pairs.i] * psi[pairs.j])
    return jnp.where(both, w, 0.0)


def ppe_apply(pairs: Pairs, weights, active, p):
    """A p: sum_j w_ij (p_i - p_j) on active rows, p_i on wall rows. (N,) -> (N,)."""
    n = p.shape[0]
    lap = pair_sum(pairs, weights * (p[pairs.i] - p[pairs.j]), n)
    return jnp.where(active, lap, p)


def ppe_diagonal(pairs: Pairs, weights, active):
    """diag(A), for the Jacobi preconditioner. (N,)."""
    n = active.shape[0]
    d = pair_sum(pairs, weights, n)
    return jnp.where(active & (d > 0), d, 1.0)


def ppe_rhs(div_u, dt, psi, a, active):
    """Right-hand side of the scaled eq (24): b_i = -(2 + a^kk_i) / (8 psi_i) div(u+)_i / dt.

    With all-Neumann walls (or periodic sides) A has the constants as null space; the mean of b over
    the active particles is removed so the system is consistent.
    """
    b = -div_u / dt / (operators.laplacian_factor(a) * psi)
    b = jnp.where(active, b, 0.0)
    nact = jnp.maximum(jnp.sum(active), 1)
    mean = jnp.sum(b) / nact
    return jnp.where(active, b - mean, 0.0)


def solve_pressure(pairs: Pairs, weights, active, b, p0, tol, maxiter, jacobi: bool = True):
    """Solve A p = b with CG from ``p0``, Jacobi-preconditioned unless ``jacobi`` is False;
    returns (p, relative residual).

    The pressure is returned with zero mean over the active particles (the level is arbitrary).
    """

    def matvec(x):
        return ppe_apply(pairs, weights, active, x)

    diag = ppe_diagonal(pairs, weights, active)

    def precond(x):
        return x / diag

    p0 = jnp.where(active, p0, 0.0)
    p, _ = cg(matvec, b, x0=p0, tol=tol, atol=0.0, maxiter=maxiter,
              M=precond if jacobi else None)
    nact = jnp.maximum(jnp.sum(active), 1)
    p = jnp.where(active, p - jnp.sum(jnp.where(active, p, 0.0)) / nact, 0.0)
    res = jax.lax.stop_gradient(b - matvec(p))
    bnorm = jnp.linalg.norm(jax.lax.stop_gradient(b))
    rel = jnp.linalg.norm(res) / jnp.where(bnorm > 0, bnorm, 1.0)
    return p, rel


def count_cg_iterations(pairs: Pairs, weights, active, b, p0, tol, maxiter, jacobi: bool = True):
    """Iterations the preconditioned CG of :func:`solve_pressure` takes (diagnostics, benchmarks).

    ``jax.scipy.sparse.linalg.cg`` does not report its iteration count; this replica of its
    algorithm (same stopping rule |r| <= tol |b|) counts them. Not used in the time step.
    """
    diag = ppe_diagonal(pairs, weights, active) if jacobi else jnp.ones_like(b)

    def matvec(x):
        return ppe_apply(pairs, weights, active, x)

    x = jnp.where(active, p0, 0.0)
    r = b - matvec(x)
    z = r / diag
    d = z
    rz = jnp.vdot(r, z)
    atol2 = (tol * jnp.linalg.norm(b)) ** 2

    def cond(c):
        x, r, d, rz, k = c
        return (jnp.vdot(r, r) > atol2) & (k < maxiter)

    def body(c):
        x, r, d, rz, k = c
        ad = matvec(d)
        alpha = rz / jnp.vdot(d, ad)
        x = x + alpha * d
        r = r - alpha * ad
        z = r / diag
        rz_new = jnp.vdot(r, z)
        d = z + (rz_new / rz) * d
        return x, r, d, rz_new, k + 1

    *_, k = jax.lax.while_loop(cond, body, (x, r, d, rz, 0))
    return k
