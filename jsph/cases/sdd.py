"""SDD: a single disc settling in a closed box (paper section 3.1; Glowinski et al. 2001).

Units: l_c = d, u_c = sqrt(g d), t_c = sqrt(d / g). Box 8 x 24 (2 x 6 cm with d = 0.25 cm), disc
released from rest at (4, 16) (1 cm from the left, 4 cm above the bottom), Rep = 39.1, D = 1.25,
V = 100 with WHM (paper Table 1). ``resolution`` is d / dp; the paper's production run has d/dp = 18
(62230 particles, 10 circles inside the disc). The default d/dp = 6 (8508 particles) is the
main job's small case: u_y(30) within 1.6 % of Table 1 (experiments/sdd).
"""

from __future__ import annotations

from jsph.cases.box import build_box
from jsph.config import Numerics, check_range

DEFAULTS = {
    "resolution": 6.0,
    "re": 39.1,
    "density_ratio": 1.25,
    "viscosity_ratio": 100.0,
    "width": 8.0,
    "height": 24.0,
    "x0": 4.0,
    "y0": 16.0,
    "t_end": 30.0,
    "wall_repulsion": 0.0,
}


def build(resolution=6.0, re=39.1, density_ratio=1.25, viscosity_ratio=100.0, width=8.0,
          height=24.0, x0=4.0, y0=16.0, t_end=30.0, wall_repulsion=0.0,
          numerics: Numerics | None = None):
    """The SDD case at d/dp = ``resolution``. ``wall_repulsion`` (c_w, 0 = off as in the paper)
    switches on the body-wall contact force, for runs down to the bottom."""
    check_range("resolution", resolution, 6.0, 60.0)
    check_range("density_ratio", density_ratio, 0.0, 100.0, low_open=True)
    dp = 1.0 / resolution
    return build_box(
        "sdd", width, height, dp, re,
        sides={s: "wall" for s in ("left", "right", "bottom", "top")},
        gravity=(0.0, -1.0),
        bodies=({"shape": "disc", "center": (x0, y0), "radius": 0.5, "V": viscosity_ratio,
                 "D": density_ratio},),
        wall_repulsion=wall_repulsion, t_end=t_end, numerics=numerics,
        info={"d": 1.0, "drop_height": y0 - 0.5},
    )
