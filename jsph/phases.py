"""Phase bookkeeping: colour function (eq 6) and density/viscosity interpolation (eqs 7-8).

Contract: particles carry ``kind`` (FLUID, WALL, SOLID) and ``body`` (0..B-1, B = no body). Phase
properties are smoothed with the cubic spline over pairs, so no (N, B) arrays are ever formed.
"""

from __future__ import annotations

import jax.numpy as jnp

from jsph import kernels
from jsph.pairs import Pairs, at_i, pair_sum

FLUID, WALL, SOLID = 0, 1, 2


def color_function(pairs: Pairs, indicator, h):
    """Smoothed colour c_i = (1 / psi_i) sum_j c_hat_j W_ij with the cubic spline (eq 6).

    indicator: (N,) c_hat in {0, 1}; the sum includes the particle itself. Returns (N,).
    """
    n = indicator.shape[0]
    w0 = kernels.cubic_w(0.0, h, pairs.dim)
    num = pair_sum(pairs, pairs.wc * indicator[pairs.j], n) + w0 * indicator
    den = pair_sum(pairs, pairs.wc, n) + w0
    return num / den


def particle_phase_values(kind, body, fluid_value, body_values):
    """The unsmoothed property of each particle's own phase, (N,). Walls take the fluid value."""
    nb = body_values.shape[0]
    per_body = jnp.concatenate([body_values, jnp.asarray([fluid_value], body_values.dtype)])
    solid_val = per_body[jnp.minimum(body, nb)]
    return jnp.where(kind == SOLID, solid_val, fluid_value)


def interpolate_property(pairs: Pairs, values, h, scheme: str):
    """Colour-weighted property of each particle (eqs 7-8), (N,).

    WAM (eq 7): phi_i = sum_alpha phi_alpha c^alpha_i;
    WHM (eq 8): 1/phi_i = sum_alpha c^alpha_i / phi_alpha.
    Summing over phases alpha of colours built with eq (6) equals one kernel-weighted average of
    the per-particle phase values, which is what is computed here.
    """
    if scheme == "wam":
        return color_function(pairs, values, h)
    if scheme == "whm":
        return 1.0 / color_function(pairs, 1.0 / values, h)
    raise ValueError(f"interpolation scheme must be 'whm' or 'wam', got {scheme!r}")


def body_colors(pairs: Pairs, kind, body, h):
    """Own-body colour c^alpha_i and other-bodies colour sum_{beta != alpha} c^beta_i, both (N,).

    For a fluid or wall particle the own-body colour is 0 and "other" is the total solid colour.
    """
    n = kind.shape[0]
    w0 = kernels.cubic_w(0.0, h, pairs.dim)
    solid_j = kind[pairs.j] == SOLID
    same = solid_j & (body[pairs.j] == at_i(pairs, body)) & (at_i(pairs, kind) == SOLID)
    other = solid_j & ~same
    den = pair_sum(pairs, pairs.wc, n) + w0
    own = (pair_sum(pairs, pairs.wc * same, n) + w0 * (kind == SOLID)) / den
    oth = pair_sum(pairs, pairs.wc * other, n) / den
    return own, oth


def wall_color(pairs: Pairs, kind, h):
    """Colour of the wall particles at each particle, sum_j W_ij [j wall] / (sum_j W_ij + W(0))
    with the cubic kernel (the normalisation of :func:`body_colors`). (N,)."""
    n = kind.shape[0]
    den = pair_sum(pairs, pairs.wc, n) + kernels.cubic_w(0.0, h, pairs.dim)
    return pair_sum(pairs, pairs.wc * (kind[pairs.j] == WALL), n) / den
