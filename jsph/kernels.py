"""SPH smoothing kernels in two and three dimensions (paper section 2.2-2.3).

Contract: pure functions of the pair distance ``r`` (any shape), the smoothing length ``h`` and
the space dimension ``dim`` (2 or 3, static; default 2, the paper's); they return zero outside the
support and are safe to differentiate at ``r = 0`` (double-``where``). Only the normalisation
depends on ``dim``: the radial shapes are the same in every dimension.
"""

from __future__ import annotations

import math

import jax.numpy as jnp

QUINTIC_SUPPORT = 3.0  # support radius of the quintic spline, in units of h
CUBIC_SUPPORT = 2.0  # support radius of the cubic spline, in units of h


DIMENSIONS = (2, 3)


def _check_dim(dim):
    if dim not in DIMENSIONS:
        raise ValueError(f"dim = {dim!r}: the kernels are normalised for dim 2 or 3")


def quintic_norm(h, dim: int = 2):
    """Normalisation of the quintic spline (Morris, Fox & Zhu 1997): 7 / (478 pi h^2) in 2-D,
    1 / (120 pi h^3) in 3-D (both checked by quadrature in the tests)."""
    _check_dim(dim)
    if dim == 2:
        return 7.0 / (478.0 * math.pi * h * h)
    return 1.0 / (120.0 * math.pi * h * h * h)


def cubic_norm(h, dim: int = 2):
    """Normalisation of the cubic spline (Monaghan & Lattanzio 1985): 10 / (7 pi h^2) in 2-D,
    1 / (pi h^3) in 3-D."""
    _check_dim(dim)
    if dim == 2:
        return 10.0 / (7.0 * math.pi * h * h)
    return 1.0 / (math.pi * h * h * h)


def quintic_w(r, h, dim: int = 2):
    """Quintic spline W(r, h), support 3h; used for every derivative operator (eqs 13-17).

    W = n (3-q)^5 - 6 (2-q)^5 + 15 (1-q)^5 with the brackets active where positive, q = r/h.
    """
    q = r / h
    t3 = jnp.maximum(3.0 - q, 0.0)
    t2 = jnp.maximum(2.0 - q, 0.0)
    t1 = jnp.maximum(1.0 - q, 0.0)
    return quintic_norm(h, dim) * (t3**5 - 6.0 * t2**5 + 15.0 * t1**5)


def quintic_dw(r, h, dim: int = 2):
    """Radial derivative dW/dr of the quintic spline (negative inside the support)."""
    q = r / h
    t3 = jnp.maximum(3.0 - q, 0.0)
    t2 = jnp.maximum(2.0 - q, 0.0)
    t1 = jnp.maximum(1.0 - q, 0.0)
    return -quintic_norm(h, dim) / h * (5.0 * t3**4 - 30.0 * t2**4 + 75.0 * t1**4)


def cubic_w(r, h, dim: int = 2):
    """Cubic spline W(r, h), support 2h; used for the colour function (eq 6)."""
    q = r / h
    inner = 1.0 - 1.5 * q**2 + 0.75 * q**3
    outer = 0.25 * jnp.maximum(2.0 - q, 0.0) ** 3
    return cubic_norm(h, dim) * jnp.where(q < 1.0, inner, outer)


def cubic_dw(r, h, dim: int = 2):
    """Radial derivative dW/dr of the cubic spline."""
    q = r / h
    inner = -3.0 * q + 2.25 * q**2
    outer = -0.75 * jnp.maximum(2.0 - q, 0.0) ** 2
    return cubic_norm(h, dim) / h * jnp.where(q < 1.0, inner, outer)
