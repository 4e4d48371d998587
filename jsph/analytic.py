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
