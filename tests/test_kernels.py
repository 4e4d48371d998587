"""Smoothing kernels (jsph.kernels): normalisation, derivative against autodiff, compact support.

All checks are on scalar functions, so they run eagerly in well under a second.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jsph import kernels

H = 0.37  # deliberately not 1, so a wrong power of h in a norm or derivative shows up

KERNELS = {
    "quintic": (kernels.quintic_w, kernels.quintic_dw, kernels.QUINTIC_SUPPORT),
    "cubic": (kernels.cubic_w, kernels.cubic_dw, kernels.CUBIC_SUPPORT),
}


def _radial_integral(w, support, h, dim=2, n_gauss=8):
    """int W dV over the support: 2 pi int W r dr (2-D) or 4 pi int W r^2 dr (3-D), by
    Gauss-Legendre on each polynomial piece [k h, (k+1) h].

    On each piece r^(dim-1) W(r) is a polynomial of degree <= 7, which an 8-point rule integrates
    exactly, so the only error left is rounding (~1e-15).
    """
    x, wt = np.polynomial.legendre.leggauss(n_gauss)
    total = 0.0
    for k in range(int(support)):
        a, b = k * h, (k + 1) * h
        r = 0.5 * (b - a) * x + 0.5 * (a + b)
        total += 0.5 * (b - a) * np.sum(wt * r ** (dim - 1) * np.asarray(w(jnp.asarray(r), h, dim)))
    return (2.0 if dim == 2 else 4.0) * np.pi * total


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("name", KERNELS)
def test_normalisation_radial_quadrature(name, dim):
    w, _, support = KERNELS[name]
    # Exact quadrature of a piecewise polynomial: 1e-12 leaves a wide margin over rounding (measured
    # |I - 1| ~ 1e-16) and is far inside the 1e-6 the normalisation constants must meet.
    assert abs(_radial_integral(w, support, H, dim) - 1.0) < 1e-12


def test_dimension_outside_two_and_three_is_refused():
    with pytest.raises(ValueError, match="dim = 4"):
        kernels.quintic_w(jnp.asarray(0.5), H, 4)


@pytest.mark.parametrize("name", KERNELS)
def test_normalisation_plane_sum(name):
    """int W dA over the plane as a midpoint sum on a Cartesian grid of spacing h / 40.

    The kernel is C^2 (cubic) or C^4 (quintic) with compact support, so the midpoint sum converges
    faster than any low power of the spacing; measured |sum - 1| < 1e-9 for both kernels, and the
    1e-6 bound is the normalisation accuracy the task asks for.
    """
    w, _, support = KERNELS[name]
    d = H / 40.0
    m = int(np.ceil(support * H / d)) + 2
    g = (np.arange(-m, m) + 0.5) * d
    x, y = np.meshgrid(g, g)
    total = float(jnp.sum(w(jnp.asarray(np.hypot(x, y)), H))) * d * d
    assert abs(total - 1.0) < 1e-6


@pytest.mark.parametrize("name", KERNELS)
def test_derivative_matches_autodiff(name):
    w, dw, support = KERNELS[name]
    # points in every polynomial piece, near the knots, and outside the support
    q = np.array([0.05, 0.3, 0.77, 0.999, 1.001, 1.4, 1.9, 2.2, 2.6, 2.95, 3.4])
    q = q[q < support + 0.5]
    r = jnp.asarray(q * H)
    auto = jax.vmap(jax.grad(lambda s: w(s, H)))(r)
    scale = float(jnp.max(jnp.abs(dw(r, H))))
    # Same polynomial differentiated by hand and by autodiff: they agree to rounding (measured
    # ~1e-16 relative); 1e-12 of the largest |dW/dr| is a safe bound.
    np.testing.assert_allclose(np.asarray(dw(r, H)), np.asarray(auto), rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize("name", KERNELS)
def test_zero_outside_support(name):
    w, dw, support = KERNELS[name]
    r = jnp.asarray(np.array([1.0 + 1e-9, 1.2, 2.0, 10.0]) * support * H)
    # exactly zero beyond the support: the brackets are clipped at zero, so nothing leaks through
    assert np.all(np.asarray(w(r, H)) == 0.0)
    assert np.all(np.asarray(dw(r, H)) == 0.0)
    # at r = support * h itself, q = r / h may round to 3 - 1e-16 and leave (1e-16)^n: allow a
    # rounding-level value (measured 6e-79 for the quintic) but nothing of the kernel's scale
    edge = jnp.asarray(support * H)
    assert abs(float(w(edge, H))) < 1e-12 * float(w(0.0, H))
    assert abs(float(dw(edge, H))) < 1e-12 * float(w(0.0, H)) / H
    # and positive (W) / non-positive (dW/dr) inside, as a smoothing kernel must be
    r_in = jnp.asarray(np.linspace(0.0, 0.999, 50) * support * H)
    assert np.all(np.asarray(w(r_in, H)) > 0.0)
    assert np.all(np.asarray(dw(r_in, H)) <= 0.0)


@pytest.mark.parametrize("name", KERNELS)
def test_continuity_at_knots(name):
    w, dw, support = KERNELS[name]
    eps = 1e-7 * H
    for k in range(1, int(support) + 1):
        lo, hi = jnp.asarray(k * H - eps), jnp.asarray(k * H + eps)
        # W and dW/dr are continuous (C^1 at least): a jump would be O(W(0)); across a gap of
        # 2e-7 h a continuous function changes by < 1e-6 of its scale (|dW/dr| h ~ W(0)).
        w0 = float(w(0.0, H))
        assert abs(float(w(hi, H) - w(lo, H))) < 1e-6 * w0
        assert abs(float(dw(hi, H) - dw(lo, H))) < 1e-6 * w0 / H


@pytest.mark.parametrize("name", KERNELS)
def test_gradient_finite_at_origin(name):
    w, dw, _ = KERNELS[name]
    g = jax.grad(lambda s: w(s, H))(jnp.asarray(0.0))
    g2 = jax.grad(lambda s: dw(s, H))(jnp.asarray(0.0))
    assert np.isfinite(float(g)) and np.isfinite(float(g2))
    # the kernels are smooth maxima at r = 0, so dW/dr(0) = 0 (exactly, up to rounding of the
    # bracket sum 5*81 - 30*16 + 75 = 0 for the quintic)
    assert abs(float(g)) < 1e-12 * float(w(0.0, H)) / H
    assert abs(float(dw(0.0, H))) < 1e-12 * float(w(0.0, H)) / H


@pytest.mark.parametrize("name", KERNELS)
def test_scaling_with_h(name):
    w, dw, support = KERNELS[name]
    q = jnp.asarray(np.linspace(0.0, support, 31))
    # W(r, h) = W(r/h, 1) / h^2 and dW/dr(r, h) = dW/dr(r/h, 1) / h^3 in 2-D: same arithmetic,
    # different rounding, so 1e-12 relative.
    np.testing.assert_allclose(np.asarray(w(q * H, H)), np.asarray(w(q, 1.0)) / H**2,
                               rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(np.asarray(dw(q * H, H)), np.asarray(dw(q, 1.0)) / H**3,
                               rtol=1e-12, atol=1e-14)
