"""Single-phase benchmarks of the core: the Taylor-Green vortex and the lid-driven cavity.

Unit square, velocities in units of the peak (Taylor-Green) or lid (cavity) speed, Re = U L / nu.
References: ``jsph.analytic.taylor_green_velocity`` (exact) and ``jsph.reference_data`` (Ghia,
Ghia & Shin 1982 for the cavity).
"""

from __future__ import annotations

import numpy as np

from jsph import analytic
from jsph.cases.box import build_box
from jsph.config import Numerics, check_range

DEFAULTS_TAYLOR_GREEN = {"re": 100.0, "resolution": 50, "t_end": 1.0}
DEFAULTS_CAVITY = {"re": 100.0, "resolution": 50, "t_end": 20.0}


def _taylor_green_start(x):
    return analytic.taylor_green_velocity(x, 0.0, 1.0)


def taylor_green(re=100.0, resolution=50, t_end=1.0, numerics: Numerics | None = None):
    """Decaying Taylor-Green vortex, periodic unit box; ``resolution`` = particles across."""
    check_range("resolution", resolution, 8, 5000)
    return build_box(
        "taylor_green", 1.0, 1.0, 1.0 / resolution, re,
        sides={s: "periodic" for s in ("left", "right", "bottom", "top")},
        initial_velocity=_taylor_green_start, t_end=t_end, numerics=numerics,
        info={"reference": "exact decay exp(-8 pi^2 t / Re)", "nu": 1.0 / re},
    )


def cavity(re=100.0, resolution=50, t_end=20.0, numerics: Numerics | None = None):
    """Lid-driven cavity: walls on all sides, the top one moving at u = 1 from rest at t = 0."""
    check_range("resolution", resolution, 8, 5000)
    return build_box(
        "cavity", 1.0, 1.0, 1.0 / resolution, re,
        sides={s: "wall" for s in ("left", "right", "bottom", "top")},
        wall_speed={"top": 1.0}, t_end=t_end, numerics=numerics,
        info={"reference": "Ghia, Ghia & Shin, J. Comput. Phys. 48 (1982) 387", "nu": 1.0 / re},
    )


def wall_clearance(r_fluid, r_wall, box=(1.0, 1.0)):
    """Smallest distances of the fluid particles (M, 2) in a walled box: (to the wall surface,
    to the nearest wall particle), in units of length. numpy, for diagnostics and tests."""
    r = np.asarray(r_fluid, float)
    lx, ly = box
    surf = np.min(np.minimum(np.minimum(r[:, 0], lx - r[:, 0]), np.minimum(r[:, 1], ly - r[:, 1])))
    w = np.asarray(r_wall, float)
    d2 = np.inf
    for k in range(0, len(r), 1024):  # blocks keep the distance table small
        blk = r[k:k + 1024]
        if len(w):
            d2 = min(d2, float(np.min(np.sum((blk[:, None, :] - w[None]) ** 2, axis=-1))))
    return float(surf), float(np.sqrt(d2))
