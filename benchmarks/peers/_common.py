"""Shared, numpy-only helpers for the peer benchmark drivers (run in three different venvs).

The analytic start-up series is taken from jsph's own ``jsph/analytic.py``, loaded by file path so
that the peer venvs (which do not have jsph installed) evaluate exactly the same reference.
"""

from __future__ import annotations

import importlib.util
import json
import os
import platform
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))

# Reference problem (all three codes): channel height H = 1 between no-slip walls y = 0 and y = H,
# periodic in x, kinematic viscosity nu = 1, body force F = 8 along x, density 1.
# Steady centreline speed F H^2 / (8 nu) = 1, so Re = U H / nu = 1; time unit H^2 / nu.
HEIGHT, FORCE, NU = 1.0, 8.0, 1.0


def _load(module):
    """jsph/<module>.py loaded by file path (numpy-only modules; the peer venvs lack jsph)."""
    path = os.path.join(REPO, "jsph", module + ".py")
    spec = importlib.util.spec_from_file_location("_jsph_" + module, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


_AN = _load("analytic")
_REF = _load("reference_data")


def exact_u(y, t):
    return _AN.poiseuille_startup(y, t, HEIGHT, FORCE, NU, n_terms=200)


def l2_error(y, ux, t):
    """L2 of u_x over fluid particles against the analytic profile at each particle's y (y measured
    from the bottom wall), divided by the peak analytic velocity at time t.
    Also returns linf and the peak."""
    import numpy as np

    y = np.asarray(y, dtype=float)
    ux = np.asarray(ux, dtype=float)
    ua = exact_u(y, t)
    peak = float(np.max(np.abs(exact_u(np.linspace(0.0, HEIGHT, 4001), t))))
    err = ux - ua
    return dict(l2=float(np.sqrt(np.mean(err**2)) / peak),
                linf=float(np.max(np.abs(err)) / peak), peak_analytic=peak)


# Taylor-Green problem (issue 14): unit periodic box, u = (-cos 2 pi x sin 2 pi y,
# sin 2 pi x cos 2 pi y) exp(-8 pi^2 t / Re) (Taylor & Green 1937), started exact on the lattice
# (i + 1/2) dx; peak speed 1 and box side 1, so Re = 1 / nu.
TGV_RE = 100.0


def tgv_errors(r, u, t, re=TGV_RE):
    """Velocity errors of a Taylor-Green state against the exact field at each particle's
    position (wrapped into the unit box) and at the run's own final time t:
    l2 = sqrt(sum |u - u_exact|^2 / sum |u_exact|^2) (what compare.py interpolates),
    peak_error = max |u| / exp(-8 pi^2 t / Re) - 1, ke_ratio = sum |u|^2 / sum |u_exact|^2.
    The same measures as experiments/taylor_green/run.py."""
    import numpy as np

    r = np.mod(np.asarray(r, dtype=float)[:, :2], 1.0)
    u = np.asarray(u, dtype=float)[:, :2]
    ex = _AN.taylor_green_velocity(r, t, re)
    dec = float(_AN.taylor_green_decay(t, re))
    return dict(l2=float(np.sqrt(np.sum((u - ex) ** 2) / np.sum(ex**2))),
                peak_error=float(np.max(np.linalg.norm(u, axis=1)) / dec - 1.0),
                ke_ratio=float(np.sum(u**2) / np.sum(ex**2)), re=re)


# Lid-driven cavity (issue 14): unit square, walls on all sides, lid y = 1 moving at u = 1 from
# rest, nu = 1 / Re; compared with Ghia, Ghia & Shin, J. Comput. Phys. 48 (1982) 387, Tables I-II
# (transcribed in jsph/reference_data.py).
CAVITY_RE = 100
CAVITY_LID_SPEED = 1.0
CAVITY_H_FACTOR = 1.33  # sampling smoothing length / dx for every code (jsph's default h / dp)


def cavity_errors(r_fluid, u_fluid, r_wall, u_wall, dx, re=CAVITY_RE):
    """Largest deviation of the centreline velocities from Ghia et al. (1982), measured the same
    way for every code from its particles alone (positions, velocities; the wall particles with
    their prescribed wall velocity u_wall: 0, or the lid speed):

    * each wall particle gets the no-slip extrapolation 2 u_wall - u~ (Adami, Hu & Adams 2012,
      eqs 22-23), u~ the quintic Shepard average of the fluid velocity at that wall particle;
    * u at Ghia's Table I points on x = 0.5 and v at the Table II points on y = 0.5 are the
      quintic Shepard averages over fluid and wall particles, h = CAVITY_H_FACTOR dx
      (``jsph.reference_data.ghia_centrelines``, as experiments/cavity uses);
    * ghia_max_dev_u / _v: ``jsph.reference_data.ghia_deviation`` (interior points), in lid
      speeds; ``error`` = the larger of the two, the number compare.py matches between codes.
    The jsph solver's own wall extrapolation is jsph.walls (JAX, on its pair lists)."""
    import numpy as np

    rf, uf = np.asarray(r_fluid, float)[:, :2], np.asarray(u_fluid, float)[:, :2]
    rw, uw = np.asarray(r_wall, float)[:, :2], np.asarray(u_wall, float)[:, :2]
    h = CAVITY_H_FACTOR * dx
    u_tilde, wsum = _REF.shepard_quintic(rf, uf, rw, h)
    uw_eff = np.where(wsum[:, None] > 0, 2.0 * uw - u_tilde, uw)
    gu, gv = _REF.ghia_centrelines(np.concatenate([rf, rw]), np.concatenate([uf, uw_eff]), h)
    du, dv = _REF.ghia_deviation(re, gu, gv)
    return dict(error=max(du, dv), error_measure="largest |centreline velocity - Ghia 1982| "
                "(u on x = 0.5, v on y = 0.5, interior points), lid speeds",
                ghia_max_dev_u=du, ghia_max_dev_v=dv, u_centreline=gu.tolist(),
                v_centreline=gv.tolist(), re=re,
                max_speed_fluid=float(np.max(np.linalg.norm(uf, axis=1))))


def loadavg():
    return list(os.getloadavg())


def machine():
    return dict(platform=platform.platform(), machine=platform.machine(),
                processor=platform.processor(), cpu_count=os.cpu_count(),
                cpu_affinity=len(os.sched_getaffinity(0)), python=sys.version.split()[0],
                executable=sys.executable, nice=os.nice(0),
                omp_num_threads=os.environ.get("OMP_NUM_THREADS"),
                xla_flags=os.environ.get("XLA_FLAGS", ""))


def versions(names):
    from importlib import metadata

    out = {}
    for n in names:
        try:
            out[n] = metadata.version(n)
        except metadata.PackageNotFoundError:
            out[n] = None
    return out


def emit(record, out_path):
    """Print the JSON fragment and write it to out_path (if given)."""
    text = json.dumps(record, indent=2)
    print("JSON-RESULT " + json.dumps(record))
    if out_path:
        os.makedirs(os.path.dirname(os.path.abspath(out_path)), exist_ok=True)
        with open(out_path, "w") as f:
            f.write(text)


class Timer:
    """Wall-clock timer that records the load averages just before and just after."""

    def __enter__(self):
        self.load_before = loadavg()
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds = time.perf_counter() - self.t0
        self.load_after = loadavg()
        return False
