"""DDD: two discs settling one above the other, drafting-kissing-tumbling (paper section 3.2).

Units l_c = d, u_c = sqrt(g d). DDD1 (Hashemi et al. 2012): box 10 x 30, Rep 56, D 1.1, upper disc
at h/d = 25 and the lower one c/d = 2 below it. DDD2 (Glowinski et al. 2001): box 8 x 24, Rep 391.3,
D 1.5, upper disc at 18, lower at 16. The printed c_r of Table 2 lost its power of ten; the value
here (guess, calibrated so the closest approach stays about one particle spacing) is a parameter:
the presets use c_r = 4 (DDD1, minimum gap 0.68 dp) and 64 (DDD2, 0.53 dp), measured at d/dp = 6
(experiments/ddd); c_r = 0.5 let the DDD2 discs overlap by 1.1 dp.
A small horizontal offset of the upper disc (guess, 0.02 d) breaks the left-right symmetry so that
tumbling does not depend on roundoff.
The presets, as the paper, have no body-wall force (wall_repulsion = 0): once the DDD2 discs reach
the bottom (t of about 20-24) they overlap it, and at d/dp 11 a squeezed fluid particle left the box
at t = 24.4. With wall_repulsion = 256 that run reached its t = 26 (64 did not); experiments/ddd.
"""

from __future__ import annotations

from jsph.cases.box import build_box
from jsph.config import Numerics, check_range

PRESETS = {
    "ddd1": {"re": 56.0, "density_ratio": 1.1, "width": 10.0, "height": 30.0, "y_upper": 25.0,
             "t_end": 100.0, "repulsion": 4.0},
    "ddd2": {"re": 391.3, "density_ratio": 1.5, "width": 8.0, "height": 24.0, "y_upper": 18.0,
             "t_end": 60.0, "repulsion": 64.0},
}

DEFAULTS = {"resolution": 8.0, "gap": 2.0, "x_offset": 0.02, "viscosity_ratio": 100.0,
            "repulsion": 0.5, "wall_repulsion": 0.0, **PRESETS["ddd1"]}


def build(resolution=8.0, re=56.0, density_ratio=1.1, width=10.0, height=30.0, y_upper=25.0,
          gap=2.0, x_offset=0.02, viscosity_ratio=100.0, repulsion=0.5, t_end=100.0,
          wall_repulsion=0.0, numerics: Numerics | None = None, name="ddd"):
    """Two discs of diameter 1, centres c = ``gap`` apart on (nearly) the same vertical line;
    ``wall_repulsion``: c_w of the body-wall contact force (0 = off, the paper)."""
    check_range("resolution", resolution, 6.0, 60.0)
    check_range("gap", gap, 1.0, 20.0)
    check_range("repulsion", repulsion, 0.0, 1e6)
    dp = 1.0 / resolution
    x = width / 2
    bodies = (
        {"shape": "disc", "center": (x, y_upper - gap), "radius": 0.5, "V": viscosity_ratio,
         "D": density_ratio},
        {"shape": "disc", "center": (x + x_offset, y_upper), "radius": 0.5, "V": viscosity_ratio,
         "D": density_ratio},
    )
    return build_box(name, width, height, dp, re, {s: "wall" for s in
                     ("left", "right", "bottom", "top")}, gravity=(0.0, -1.0), bodies=bodies,
                     repulsion=repulsion, wall_repulsion=wall_repulsion, t_end=t_end,
                     numerics=numerics, info={"d": 1.0, "dp": dp})


def build_ddd1(**kw):
    return build(**(PRESETS["ddd1"] | kw), name="ddd1")


def build_ddd2(**kw):
    return build(**(PRESETS["ddd2"] | kw), name="ddd2")
