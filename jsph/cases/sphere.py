"""Sphere settling in a closed box (ten Cate et al., Phys. Fluids 14 (2002) 4012; issue 17).

The experiment: a sphere of diameter d = 15 mm and density rho_s = 1120 kg/m^3 released from rest
in a 100 x 100 x 160 mm box of silicone oil; four oils (values as tabulated from the paper in
examples/sedimentingSphere/README.md of github.com/ParticulateFlow/LBDEMcoupling-public, a
lattice-Boltzmann reproduction of the experiment):

| run | rho_f kg/m^3 | mu_f Pa s | measured terminal speed m/s | Re = rho_f u d / mu_f |
| E1  | 970          | 0.373     | 0.038                       | 1.5                   |
| E2  | 965          | 0.212     | 0.060                       | 4.1                   |
| E3  | 962          | 0.113     | 0.091                       | 11.6                  |
| E4  | 960          | 0.058     | 0.128                       | 31.9                  |

Units: l_c = d, u_c = sqrt(g d), t_c = sqrt(d / g) (as SDD), so Re_g = rho_f sqrt(g d) d / mu_f
(E1 14.96 ... E4 95.2 with g = 9.81), D = rho_s / rho_f, gravity (0, 0, -1) along z. Box
6.67 x 6.67 x 10.67 d. Release height: the sphere's lowest point 120 mm above the bottom (centre
at 127.5 mm = 8.5 d), as in the input file of the same example (in.lbdem); not checked against
the paper's text here. ``resolution`` is d / dp.

The full box at d/dp 6 is 165 862 particles with its walls and does not fit in 24 GiB (its
benchmark process was killed at 24.3 GB resident, float32 and float64: benchmarks/bench_3d.py
``tencate6``); the defaults are a small box (2.5 x 2.5 x 3.5 d, 15 341 particles at d/dp 6,
walls included) and a short run (t = 5) for ``jsph run sphere``.
"""

from __future__ import annotations

import math

from jsph.cases.box3d import build_box3d
from jsph.config import Numerics, check_choice, check_range

G = 9.81  # m/s^2
D_SPHERE = 0.015  # m
RHO_SPHERE = 1120.0  # kg/m^3
OILS = {  # rho_f (kg/m^3), mu_f (Pa s), measured terminal speed (m/s): ten Cate et al. 2002
    "E1": (970.0, 0.373, 0.038),
    "E2": (965.0, 0.212, 0.060),
    "E3": (962.0, 0.113, 0.091),
    "E4": (960.0, 0.058, 0.128),
}
TEN_CATE_BOX = (100.0 / 15.0, 100.0 / 15.0, 160.0 / 15.0)  # in d

DEFAULTS = {"resolution": 6.0, "oil": "E4", "viscosity_ratio": 100.0, "width": 2.5,
            "height": 3.5, "z0": 2.5, "t_end": 5.0, "wall_repulsion": 0.0}


def oil_numbers(oil: str) -> dict:
    """Re_g, D and the measured terminal speed in units of sqrt(g d) for one of the oils."""
    check_choice("oil", oil, tuple(OILS))
    rho, mu, u_t = OILS[oil]
    u_c = math.sqrt(G * D_SPHERE)
    return {"re": rho * u_c * D_SPHERE / mu, "density_ratio": RHO_SPHERE / rho,
            "terminal_speed": u_t / u_c, "re_terminal": rho * u_t * D_SPHERE / mu}


def build(resolution=6.0, oil="E4", viscosity_ratio=100.0, width=2.5, height=3.5, z0=2.5,
          t_end=5.0, wall_repulsion=0.0, numerics: Numerics | None = None):
    """A sphere (d = 1) released from rest at the centre of the box's cross-section, its centre
    ``z0`` above the bottom, in a closed ``width`` x ``width`` x ``height`` box of oil ``oil``
    (``width=6.6667, height=10.6667, z0=8.5`` is ten Cate's box)."""
    check_range("resolution", resolution, 6.0, 60.0)
    check_range("width", width, 2.0, 100.0)
    check_range("height", height, 2.0, 100.0)
    check_range("z0", z0, 0.5, height - 0.5, low_open=True, high_open=True)
    o = oil_numbers(oil)
    return build_box3d(
        "sphere", (width, width, height), 1.0 / resolution, o["re"],
        faces={f: "wall" for f in ("x-", "x+", "y-", "y+", "z-", "z+")},
        gravity=(0.0, 0.0, -1.0),
        bodies=({"shape": "sphere", "center": (0.5 * width, 0.5 * width, z0), "radius": 0.5,
                 "V": viscosity_ratio, "D": o["density_ratio"]},),
        wall_repulsion=wall_repulsion, t_end=t_end, numerics=numerics,
        info={"d": 1.0, "oil": oil, "reference": "ten Cate et al., Phys. Fluids 14 (2002) 4012",
              "measured_terminal_speed": o["terminal_speed"], "re_terminal": o["re_terminal"]},
    )
