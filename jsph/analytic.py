"""Analytic reference solutions used by tests and experiments."""

from __future__ import annotations

import numpy as np


def poiseuille_startup(y, t, height, force, nu, n_terms=200):
    """Start-up of plane Poiseuille flow from rest between walls y = 0 and y = H.

    u(y, t) = F y (H - y) / (2 nu) - sum_n 4 F H^2 / (nu pi^3 (2n+1)^3) sin((2n+1) pi y / H)
              exp(-(2n+1)^2 pi^2 nu t / H^2)   (Morris et al. 1997, eq 21).
    """
    y = np.asarray(y, dtype=float)
    u = force * y * (height - y) / (2.0 * nu)
    for k in range(n_terms):
        m = 2 * k + 1
        u = u - (4.0 * force * height**2 / (nu * np.pi**3 * m**3)
                 * np.sin(m * np.pi * y / height) * np.exp(-(m**2) * np.pi**2 * nu * t / height**2))
    return u


def couette_startup(y, t, height, speed, nu, n_terms=200):
    """Start-up of plane Couette flow: wall y = H set moving at U at t = 0, wall y = 0 at rest.

    u(y, t) = U y / H + sum_n 2 U (-1)^n / (n pi) sin(n pi y / H) exp(-n^2 pi^2 nu t / H^2)
    (Morris et al. 1997, eq 22).
    """
    y = np.asarray(y, dtype=float)
    u = speed * y / height
    for k in range(1, n_terms + 1):
        u = u + (2.0 * speed * (-1) ** k / (k * np.pi) * np.sin(k * np.pi * y / height)
                 * np.exp(-(k**2) * np.pi**2 * nu * t / height**2))
    return u


def taylor_green_velocity(x, t, re):
    """Decaying Taylor-Green vortex in the unit periodic box (wavenumber k = 2 pi):

    u = -cos(k x) sin(k y) F(t), v = sin(k x) cos(k y) F(t),
    F = exp(-2 k^2 t / Re) = exp(-8 pi^2 t / Re)
    (exact solution of the incompressible Navier-Stokes equations; Taylor & Green 1937).
    x: (M, 2). Returns (M, 2).
    """
    x = np.asarray(x, dtype=float)
    k = 2.0 * np.pi
    f = np.exp(-2.0 * k * k * t / re)
    return f * np.stack([-np.cos(k * x[:, 0]) * np.sin(k * x[:, 1]),
                         np.sin(k * x[:, 0]) * np.cos(k * x[:, 1])], axis=-1)


def taylor_green_decay(t, re):
    """Peak-speed decay factor exp(-8 pi^2 t / Re) of :func:`taylor_green_velocity`."""
    return float(np.exp(-8.0 * np.pi**2 * t / re))


def duct_startup(y, z, t, width, height, force, nu, n_terms=80):
    """Start-up from rest of the flow along x in a rectangular duct [0, width] x [0, height] (y, z)
    with no-slip walls, driven by a uniform body force F per unit mass:

    u(y, z, t) = sum_{m, n odd} 16 F / (pi^2 m n nu lam_mn) sin(m pi y / a) sin(n pi z / b)
                 (1 - exp(-nu lam_mn t)),   lam_mn = pi^2 (m^2 / a^2 + n^2 / b^2)

    (F expanded in the eigenfunctions sin(m pi y / a) sin(n pi z / b) of the Laplacian with
    zero boundary values, each mode relaxing at the rate nu lam_mn; t -> infinity gives the
    steady series). ``n_terms`` odd terms per direction: the coefficients fall as
    1 / (m n (m^2 + n^2)); 80 of them differ from 400 by 2.5e-6 of the peak (measured on a
    25 x 25 grid of the unit square, steady and at t = 0.2)."""
    y = np.asarray(y, dtype=float)
    z = np.asarray(z, dtype=float)
    odd = 2 * np.arange(n_terms) + 1
    sy = np.sin(np.multiply.outer(y, odd) * np.pi / width)  # (..., M)
    sz = np.sin(np.multiply.outer(z, odd) * np.pi / height)
    lam = np.pi**2 * (odd[:, None] ** 2 / width**2 + odd[None, :] ** 2 / height**2)
    coef = 16.0 * force / (np.pi**2 * odd[:, None] * odd[None, :] * nu * lam)
    coef = coef * (1.0 - np.exp(-nu * lam * t))
    return np.einsum("...m,mn,...n->...", sy, coef, sz)


def duct_centre_speed(width=1.0, height=1.0, force=1.0, nu=1.0):
    """Steady centre-line speed of :func:`duct_startup` (0.07367 F a^2 / nu for a square duct)."""
    return float(duct_startup(0.5 * width, 0.5 * height, np.inf, width, height, force, nu))


def taylor_green_velocity_3d(x, t, re):
    """The Taylor-Green vortex of :func:`taylor_green_velocity` extruded along z (w = 0): an exact
    solution of the 3-D incompressible Navier-Stokes equations with the same decay. x: (M, 3)."""
    x = np.asarray(x, dtype=float)
    uv = taylor_green_velocity(x[:, :2], t, re)
    return np.concatenate([uv, np.zeros((len(x), 1))], axis=1)


def jeffery_rate(angle, aspect):
    """Angular velocity d(angle)/dt, in units of the shear rate G, of the symmetry axis of a
    spheroid of aspect ratio ``aspect`` lying in the flow-gradient plane of the Stokes shear
    u = (G y, 0, 0), ``angle`` measured from the flow direction (Jeffery 1922, Proc. R. Soc.
    Lond. A 102, 161, for the orbit in that plane): -(aspect^2 sin^2 + cos^2) / (aspect^2 + 1).
    The period of the orbit is 2 pi (aspect + 1 / aspect) / G."""
    s, c = np.sin(angle), np.cos(angle)
    return -(aspect ** 2 * s * s + c * c) / (aspect ** 2 + 1)
