"""Wall boundaries: fixed dummy-particle layers with extrapolated no-slip velocity.

Contract: the paper uses the multiple boundary tangent method; we use the documented equivalent of
Adami et al. (2012): several layers of fixed wall particles whose velocity each step is
u_w = 2 U_wall - u_tilde, with u_tilde the Shepard average of the fluid velocity around the wall
particle, so the no-slip condition holds on the wall surface. The wall pressure is zero-gradient
(the paper) or extrapolated (``Numerics.wall_pressure``, ``jsph.ppe.wall_pressure_rhs``).
Validated by the Poiseuille and Couette start-up tests.
"""

from __future__ import annotations

import jax.numpy as jnp

from jsph.pairs import Pairs, pair_dot, pair_sum
from jsph.phases import WALL


def flow_average(pairs: Pairs, u, kind, prescribed):
    """u_tilde: the Shepard average of the fluid and solid velocity around each wall particle
    (``prescribed`` where none is in reach). (N, d); only the wall rows are meaningful."""
    n = kind.shape[0]
    from_flow = (kind[pairs.j] != WALL).astype(u.dtype) * pairs.w
    return _shepard(pair_dot(pairs, from_flow, u[pairs.j], n), pair_sum(pairs, from_flow, n),
                    prescribed)


def _shepard(num, den, fallback):
    """num / den per row, ``fallback`` where den = 0 (no flow particle in reach)."""
    u_tilde = num / jnp.where(den > 0, den, 1.0)[:, None]
    return jnp.where((den > 0)[:, None], u_tilde, fallback)


def flow_average_rows(pairs: Pairs, u, kind, prescribed, rows):
    """:func:`flow_average` on the particles ``rows`` (R,) only (the wall particles), for pairs
    in the row layout: their rows of the pair buffer are gathered and summed, so the cost is
    that of R rows, not N. (R, d)."""
    w = pairs.width
    n = kind.shape[0]
    j = pairs.j.reshape(n, w)[rows]
    from_flow = (kind[j] != WALL).astype(u.dtype) * pairs.w.reshape(n, w)[rows]
    ones = jnp.ones((w,), u.dtype)
    num = jnp.einsum("rwk,w->rk", from_flow[:, :, None] * u[j], ones)
    return _shepard(num, from_flow @ ones, prescribed[rows])


def wall_velocity(pairs: Pairs, u, kind, prescribed, rows=None):
    """Extrapolated no-slip velocity of the wall particles, 2 U_wall - u_tilde; other particles
    keep u. (N, d). ``rows`` (optional, (R,) the indices of every wall particle, row layout
    only): the average is computed on those rows alone (:func:`flow_average_rows`; on the
    20k-particle channel, 17 % wall particles, the same values at a fraction of the cost)."""
    if rows is not None and pairs.width is not None:
        u_tilde = flow_average_rows(pairs, u, kind, prescribed, rows)
        return u.at[rows].set(2.0 * prescribed[rows] - u_tilde)
    u_wall = 2.0 * prescribed - flow_average(pairs, u, kind, prescribed)
    return jnp.where((kind == WALL)[:, None], u_wall, u)
