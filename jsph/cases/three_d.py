"""Single-phase 3-D cases: duct Poiseuille flow and the extruded Taylor-Green vortex.

Duct: square cross-section [0, 1]^2 in (y, z), walls on its four sides, periodic along x; lengths
in units of the side H, velocities in units of the steady centre-line speed U, Re = U H / nu, so
the body force is F = 1 / (Re c) with c = 0.07367 the steady centre speed of a unit square duct at
F = nu = 1 (``jsph.analytic.duct_centre_speed``). Taylor-Green: the 2-D vortex of
``jsph.cases.single_phase.taylor_green`` extruded along a periodic z (an exact 3-D solution).
"""

from __future__ import annotations

import numpy as np

from jsph import analytic
from jsph.cases.box3d import build_box3d
from jsph.config import Numerics, check_range

DEFAULTS_DUCT = {"re": 1.0, "resolution": 10, "length": 1.0, "t_end": 0.2}
DEFAULTS_TAYLOR_GREEN_3D = {"re": 100.0, "resolution": 16, "depth": 0.625, "t_end": 0.2}


def duct(re=1.0, resolution=10, length=1.0, t_end=0.2, numerics: Numerics | None = None):
    """Body-force-driven start-up of the flow in a square duct; ``resolution`` = particles
    across H, ``length`` the periodic length along x."""
    check_range("resolution", resolution, 8, 500)
    check_range("length", length, 0.0, 100.0, low_open=True)
    force = 1.0 / (re * analytic.duct_centre_speed())
    walls = {f: "wall" for f in ("y-", "y+", "z-", "z+")}
    return build_box3d(
        "duct", (length, 1.0, 1.0), 1.0 / resolution, re,
        faces={"x-": "periodic", "x+": "periodic"} | walls,
        body_force=(force, 0.0, 0.0), t_end=t_end, numerics=numerics,
        info={"width": 1.0, "height": 1.0, "force": force, "nu": 1.0 / re,
              "reference": "double sine series (jsph.analytic.duct_startup)"},
    )


def _taylor_green_start(x):
    return analytic.taylor_green_velocity_3d(x, 0.0, 1.0)


def taylor_green_3d(re=100.0, resolution=16, depth=0.625, t_end=0.2,
                    numerics: Numerics | None = None):
    """The Taylor-Green vortex in the unit square extruded along z over ``depth`` (periodic in
    every direction); ``resolution`` = particles across the unit side."""
    check_range("resolution", resolution, 8, 500)
    check_range("depth", depth, 0.0, 100.0, low_open=True)
    return build_box3d(
        "taylor_green_3d", (1.0, 1.0, depth), 1.0 / resolution, re,
        faces={f: "periodic" for f in ("x-", "x+", "y-", "y+", "z-", "z+")},
        initial_velocity=_taylor_green_start, t_end=t_end, numerics=numerics,
        info={"reference": "exact decay exp(-8 pi^2 t / Re), w = 0", "nu": 1.0 / re},
    )


def _couette_box(name, lengths, dp, re, body, t_end, numerics, info):
    """Plane Couette flow in a box of ``lengths`` (x, H, z): walls y = 0 and y = H moving at
    -/+ U_w / 2 along x with U_w = G H (G = 1), x and z periodic, the fluid started with the
    Couette profile and ``body`` (a ``build_box3d`` body spec) at rest."""
    height = lengths[1]
    faces = {"x-": "periodic", "x+": "periodic", "z-": "periodic", "z+": "periodic",
             "y-": "wall", "y+": "wall"}
    return build_box3d(
        name, lengths, dp, re, faces,
        wall_velocity={"y-": (-height / 2, 0.0, 0.0), "y+": (height / 2, 0.0, 0.0)},
        bodies=(body,),
        initial_velocity=lambda p: np.stack([p[:, 1] - height / 2, 0 * p[:, 1], 0 * p[:, 1]],
                                            axis=1),
        t_end=t_end, numerics=numerics, info=info | {"H": height, "U_w": height, "G": 1.0},
    )


def sphere_shear(resolution=4.0, re=0.1, height=6.0, length=6.0, t_end=0.25,
                 viscosity_ratio=100.0, numerics: Numerics | None = None):
    """A neutrally buoyant sphere (radius r = 1) at the centre of plane Couette flow, the 3-D
    counterpart of SDR (``jsph.cases.shear.build_sdr``): walls y = 0 and y = H moving at -/+ U_w / 2
    along x with U_w = G H, x and z periodic over ``length``; units l_c = r, u_c = G r, so
    Re = Rep = rho G r^2 / mu and omega is in units of G. The fluid starts with the Couette
    profile, the sphere at rest; in Stokes flow it turns at omega_z = -G / 2.
    ``resolution`` is r / dp."""
    check_range("resolution", resolution, 3.0, 60.0)
    check_range("height", height, 2.5, 100.0)
    body = {"shape": "sphere", "center": (length / 2, height / 2, length / 2), "radius": 1.0,
            "V": viscosity_ratio, "D": 1.0}
    return _couette_box("sphere_shear", (length, height, length), 1.0 / resolution, re, body,
                        t_end, numerics, {"r": 1.0})


def spheroid_shear(resolution=3.0, re=0.1, aspect=2.0, angle=0.0, lengths=(8.0, 8.0, 6.0),
                   t_end=0.12, viscosity_ratio=100.0, numerics: Numerics | None = None):
    """A neutrally buoyant prolate spheroid at the centre of plane Couette flow (the set-up of
    ``sphere_shear``), semi-axes (``aspect``, 1, 1) in units of the minor semi-axis b, its
    symmetry axis in the flow-gradient (x-y) plane at ``angle`` (radians) from the flow
    direction x; Re = rho G b^2 / mu, omega in units of G. In Stokes flow its axis follows
    Jeffery's orbit, d(angle)/dt = -G (aspect^2 sin^2 angle + cos^2 angle) / (aspect^2 + 1)
    (``jsph.analytic.jeffery_rate``). ``resolution`` is b / dp."""
    check_range("resolution", resolution, 3.0, 60.0)
    check_range("aspect", aspect, 1.0, 10.0)
    lengths = tuple(float(x) for x in lengths)
    if len(lengths) != 3:
        raise ValueError(f"lengths = {lengths}: three box lengths (x, H, z) expected")
    c2, s2 = np.cos(angle) ** 2, np.sin(angle) ** 2
    need = (2 * np.sqrt(aspect ** 2 * c2 + s2) + 2, 2 * np.sqrt(aspect ** 2 * s2 + c2) + 2, 4.0)
    if any(length < n for length, n in zip(lengths, need, strict=True)):
        raise ValueError(f"lengths = {lengths}: the box must clear the spheroid by at least b on "
                         f"each side (x, H, z >= {tuple(round(float(n), 3) for n in need)})")
    half = angle / 2
    body = {"shape": "ellipsoid", "center": tuple(x / 2 for x in lengths),
            "axes": (aspect, 1.0, 1.0),
            "orientation": (float(np.cos(half)), 0.0, 0.0, float(np.sin(half))),
            "V": viscosity_ratio, "D": 1.0}
    return _couette_box("spheroid_shear", lengths, 1.0 / resolution, re, body, t_end, numerics,
                        {"b": 1.0, "aspect": aspect, "angle": angle})
