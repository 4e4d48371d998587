"""Beyond the paper: many discs settling together in a closed box, kept apart by eq (27).

Discs of diameter 1 on a jittered square arrangement in the upper part of the box, D = 1.5,
Rep = 40 (units as SDD). ``n_bodies`` of them, ``columns`` per row.
"""

from __future__ import annotations

import numpy as np

from jsph.cases.box import build_box
from jsph.config import Numerics, check_range

DEFAULTS = {"n_bodies": 20, "columns": 5, "spacing": 2.0, "resolution": 6.0, "re": 40.0,
            "density_ratio": 1.5, "viscosity_ratio": 100.0, "repulsion": 0.5, "seed": 0,
            "t_end": 40.0, "wall_repulsion": 0.0}


def build(n_bodies=20, columns=5, spacing=2.0, resolution=6.0, re=40.0, density_ratio=1.5,
          viscosity_ratio=100.0, repulsion=0.5, seed=0, t_end=40.0, wall_repulsion=0.0,
          numerics: Numerics | None = None):
    check_range("n_bodies", n_bodies, 1, 100000)
    check_range("columns", columns, 1, 10000)
    check_range("spacing", spacing, 1.3, 100.0)
    rows = -(-n_bodies // columns)
    width = columns * spacing
    height = rows * spacing + 2.5 * rows * spacing + 2.0
    rng = np.random.default_rng(seed)
    jitter = 0.1 * (spacing - 1.0)
    bodies = []
    for k in range(n_bodies):
        i, j = k % columns, k // columns
        c = (spacing * (i + 0.5) + rng.uniform(-jitter, jitter),
             height - 1.0 - spacing * (j + 0.5) + rng.uniform(-jitter, jitter))
        bodies.append({"shape": "disc", "center": c, "radius": 0.5, "V": viscosity_ratio,
                       "D": density_ratio})
    return build_box("suspension", width, height, 1.0 / resolution, re,
                     {s: "wall" for s in ("left", "right", "bottom", "top")}, gravity=(0.0, -1.0),
                     bodies=tuple(bodies), repulsion=repulsion,
                     wall_repulsion=wall_repulsion, t_end=t_end, numerics=numerics)
