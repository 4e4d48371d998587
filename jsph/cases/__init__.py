"""Named cases: ``CASES[name] = (builder, defaults, one-line description)``.

Every builder takes its defaults as keyword arguments plus ``numerics``, validates them and returns
a :class:`jsph.case.Case`.
"""

from __future__ import annotations

from jsph.cases import (
    channels,
    ddd,
    sdd,
    sed,
    shear,
    single_phase,
    sphere,
    suspension,
    three_d,
)
from jsph.cases.box import build_box
from jsph.cases.box3d import build_box3d

CASES = {
    "sdd": (sdd.build, sdd.DEFAULTS,
            "single disc settling in a closed box (paper 3.1, Glowinski et al. 2001)"),
    "ddd1": (ddd.build_ddd1, {k: v for k, v in ddd.DEFAULTS.items()} | ddd.PRESETS["ddd1"],
             "two discs drafting, kissing, tumbling at Rep 56 (paper 3.2, Hashemi et al. 2012)"),
    "ddd2": (ddd.build_ddd2, {k: v for k, v in ddd.DEFAULTS.items()} | ddd.PRESETS["ddd2"],
             "two discs drafting, kissing, tumbling at Rep 391.3 (Glowinski et al. 2001)"),
    "sdr": (shear.build_sdr, shear.SDR_DEFAULTS,
            "neutrally buoyant disc rotating in plane Couette flow (paper 3.3)"),
    "sdm": (shear.build_sdm, shear.SDM_DEFAULTS,
            "neutrally buoyant disc migrating to the centreline of Couette flow (paper 3.4)"),
    "sed": (sed.build, sed.DEFAULTS, "elliptic disc settling in a channel (paper 3.5, Xia 2009)"),
    "suspension": (suspension.build, suspension.DEFAULTS,
                   "many discs settling in a box, kept apart by the repulsion of eq 27"),
    "poiseuille": (channels.poiseuille, channels.DEFAULTS_POISEUILLE,
                   "body-force-driven plane Poiseuille start-up (analytic series)"),
    "couette": (channels.couette, channels.DEFAULTS_COUETTE,
                "moving-wall plane Couette start-up (analytic series)"),
    "taylor_green": (single_phase.taylor_green, single_phase.DEFAULTS_TAYLOR_GREEN,
                     "decaying Taylor-Green vortex in a periodic box (exact solution)"),
    "cavity": (single_phase.cavity, single_phase.DEFAULTS_CAVITY,
               "lid-driven cavity (Ghia, Ghia & Shin 1982)"),
    "duct": (three_d.duct, three_d.DEFAULTS_DUCT,
             "3-D: body-force-driven start-up in a square duct (analytic double series)"),
    "taylor_green_3d": (three_d.taylor_green_3d, three_d.DEFAULTS_TAYLOR_GREEN_3D,
                        "3-D: the Taylor-Green vortex extruded along z (exact solution)"),
    "sphere": (sphere.build, sphere.DEFAULTS,
               "3-D: a sphere settling in a closed box (ten Cate et al. 2002; small box default)"),
}

__all__ = ["CASES", "build_box", "build_box3d"]
