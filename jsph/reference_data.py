"""Tabulated reference data from the literature (each table names its source).

Lid-driven cavity: Ghia, Ghia & Shin, "High-Re solutions for incompressible flow using the
Navier-Stokes equations and a multigrid method", J. Comput. Phys. 48 (1982) 387-411: Table I
(u on the vertical centreline x = 0.5) and Table II (v on the horizontal centreline y = 0.5), for a
unit square with the lid y = 1 moving at u = 1 (129 x 129 grid for Re <= 3200). Values
transcribed from the paper's tables. With them, the numpy measure that compares particle
velocities with them (``shepard_quintic``, ``ghia_centrelines``, ``ghia_deviation``), used by
experiments/cavity and benchmarks/peers.
"""

from __future__ import annotations

import numpy as np

# Table I: y, and u(0.5, y) for Re = 100, 400, 1000
GHIA_Y = np.array([1.0000, 0.9766, 0.9688, 0.9609, 0.9531, 0.8516, 0.7344, 0.6172, 0.5000,
                   0.4531, 0.2813, 0.1719, 0.1016, 0.0703, 0.0625, 0.0547, 0.0000])
GHIA_U = {
    100: np.array([1.00000, 0.84123, 0.78871, 0.73722, 0.68717, 0.23151, 0.00332, -0.13641,
                   -0.20581, -0.21090, -0.15662, -0.10150, -0.06434, -0.04775, -0.04192,
                   -0.03717, 0.00000]),
    400: np.array([1.00000, 0.75837, 0.68439, 0.61756, 0.55892, 0.29093, 0.16256, 0.02135,
                   -0.11477, -0.17119, -0.32726, -0.24299, -0.14612, -0.10338, -0.09266,
                   -0.08186, 0.00000]),
    1000: np.array([1.00000, 0.65928, 0.57492, 0.51117, 0.46604, 0.33304, 0.18719, 0.05702,
                    -0.06080, -0.10648, -0.27805, -0.38289, -0.29730, -0.22220, -0.20196,
                    -0.18109, 0.00000]),
}
# Table II: x, and v(x, 0.5) for Re = 100, 400, 1000
GHIA_X = np.array([1.0000, 0.9688, 0.9609, 0.9531, 0.9453, 0.9063, 0.8594, 0.8047, 0.5000,
                   0.2344, 0.2266, 0.1563, 0.0938, 0.0781, 0.0703, 0.0625, 0.0000])
GHIA_V = {
    100: np.array([0.00000, -0.05906, -0.07391, -0.08864, -0.10313, -0.16914, -0.22445,
                   -0.24533, 0.05454, 0.17527, 0.17507, 0.16077, 0.12317, 0.10890, 0.10091,
                   0.09233, 0.00000]),
    400: np.array([0.00000, -0.12146, -0.15663, -0.19254, -0.22847, -0.23827, -0.44993,
                   -0.38598, 0.05186, 0.30174, 0.30203, 0.28124, 0.22965, 0.20920, 0.19713,
                   0.18360, 0.00000]),
    1000: np.array([0.00000, -0.21388, -0.27669, -0.33714, -0.39188, -0.51550, -0.42665,
                    -0.31966, 0.02526, 0.32235, 0.33075, 0.37095, 0.32627, 0.30353, 0.29012,
                    0.27485, 0.00000]),
}
# Re = 400, x = 0.9063: -0.23827 breaks the smooth profile between -0.22847 and -0.44993 and is
# a known misprint of Table II; comparisons leave that point out.
GHIA_V_EXCLUDE = {400: (5,)}


def shepard_quintic(src, val, pts, h):
    """Quintic-kernel Shepard average of ``val`` (M, k) given at ``src`` (M, 2), at ``pts``
    (P, 2), smoothing length h (support 3 h); returns (averages (P, k), kernel sums (P,)).
    numpy, in blocks of 512 points; for post-processing (also loaded by path by
    benchmarks/peers, whose venvs lack jsph)."""
    src, val, pts = (np.asarray(a, float) for a in (src, val, pts))
    out, wsum = np.zeros((len(pts), val.shape[1])), np.zeros(len(pts))
    for k in range(0, len(pts), 512):
        d = pts[k:k + 512, None, :] - src[None]
        q = np.sqrt(np.sum(d * d, axis=-1)) / h
        w = (np.maximum(3 - q, 0) ** 5 - 6 * np.maximum(2 - q, 0) ** 5
             + 15 * np.maximum(1 - q, 0) ** 5)
        out[k:k + 512] = w @ val
        wsum[k:k + 512] = w.sum(1)
    return out / np.maximum(wsum, 1e-300)[:, None], wsum


def ghia_centrelines(r, u, h):
    """u at the Table I points on x = 0.5 and v at the Table II points on y = 0.5, sampled from
    particles at r (M, 2) with velocities u (M, 2) by ``shepard_quintic``."""
    gu = shepard_quintic(r, u, np.stack([np.full_like(GHIA_Y, 0.5), GHIA_Y], -1), h)[0][:, 0]
    gv = shepard_quintic(r, u, np.stack([GHIA_X, np.full_like(GHIA_X, 0.5)], -1), h)[0][:, 1]
    return gu, gv


def ghia_deviation(re, gu, gv):
    """Largest |u - u_Ghia| (Table I) and |v - v_Ghia| (Table II) over the interior points (the
    wall end points and GHIA_V_EXCLUDE left out), for Re = 100, 400 or 1000."""
    keep_u = np.arange(1, len(GHIA_Y) - 1)
    keep_v = [k for k in range(1, len(GHIA_X) - 1) if k not in GHIA_V_EXCLUDE.get(int(re), ())]
    du = np.abs(np.asarray(gu) - GHIA_U[int(re)])[keep_u]
    dv = np.abs(np.asarray(gv) - GHIA_V[int(re)])[keep_v]
    return float(du.max()), float(dv.max())

# --- SDM: Feng, Hu & Joseph, "Direct simulation of initial value problems for the motion of
# solid bodies in a Newtonian fluid. Part 2. Couette and Poiseuille flows", J. Fluid Mech. 277
# (1994) 271-301, Fig. 2: a neutrally buoyant disc (H = 8 r, Re = U H / nu = 40, Rep = 0.625)
# released at y/H = 0.25 in plane Couette flow migrates to the centreline. Values read off that
# figure by third parties, not by us: the digitisation in the Basilisk sandbox
# (github.com/comphy-lab/basilisk-C, basilisk-wiki/sandbox/zihaocheng/test_cases/ref_data/
# Feng1994-fig2, commit 96c53ce), which an independent one (github.com/NaokiHori/EllipsesInFlows,
# docs/source/examples/case1/data/Feng1994.dat) matches within about 0.002 H. Digitiser precision:
# about 1-2 % of the axis range. Time in 1/G (G = U / H), y the centre's distance from the wall.
FENG1994_GT = np.arange(0.0, 121.0, 10.0)
FENG1994_Y_OVER_H = np.array([0.2494, 0.2963, 0.3500, 0.3944, 0.4256, 0.4475, 0.4644, 0.4756,
                              0.4813, 0.4875, 0.4913, 0.4931, 0.4950])
FENG1994_SOURCE = ("Feng, Hu & Joseph 1994, J. Fluid Mech. 277, 271, Fig. 2 (third-party "
                   "digitisation: comphy-lab/basilisk-C sandbox/zihaocheng ref_data/Feng1994-fig2)")

# --- SDD: Glowinski, Pan, Hesla, Joseph & Periaux, J. Comput. Phys. 169 (2001) 363, the settling
# disc of the paper's section 3.1 (2 x 6 cm box, d = 0.25 cm, rho_s = 1.25, nu = 0.1 cm^2/s), as
# its velocity curve is reproduced in Hashemi, Fatehi & Manzari 2012 (Int. J. Non-Linear Mech.),
# Fig. 8, read off that figure by a third party (github.com/dineshadepu/02_particles_dispersion,
# code/benchmarks/hashemi_2012_falling_cylinder_fem_data.csv, commit 9e8720a): the plateau
# settling speed 5.57-5.58 cm/s (t = 0.35-0.6 s) and the arrival at the bottom at 0.75-0.76 s.
# In the units of jsph.cases.sdd (u_c = sqrt(g d) = 15.66 cm/s, t_c = sqrt(d / g) = 0.01596 s
# with g = 981 cm/s^2): plateau speed 0.3557 (5.57 / 15.66), bottom reached at t = 47.0-47.6.
GLOWINSKI2001_SDD_PLATEAU_SPEED = 5.57 / np.sqrt(981.0 * 0.25)
GLOWINSKI2001_SDD_BOTTOM_TIME = (0.75 / np.sqrt(0.25 / 981.0), 0.76 / np.sqrt(0.25 / 981.0))
GLOWINSKI2001_SOURCE = ("Glowinski et al. 2001, J. Comput. Phys. 169, 363, as plotted in Hashemi "
                        "et al. 2012 Fig. 8 (third-party digitisation: dineshadepu/"
                        "02_particles_dispersion hashemi_2012_falling_cylinder_fem_data.csv)")
