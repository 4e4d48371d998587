"""Reverse-mode gradient through a 3-D rigid-body trajectory against central finite differences
(issue 17, item 5: the calibration API on 3-D cases).

An ellipsoid (axes 0.7, 0.55, 0.5, turned off its axes, D = 1.5, V = 100) spinning about a skew
axis and settling under gravity in a periodic 2.5^3 box of fluid (d/dp 6 of the unit length,
3386 particles, Re 10), default ``Numerics()``, float64; ``jsph.calibrate.trajectory_fn`` over
5 steps. Loss: omega_z + u_z of the body at the end. d loss / d D by ``jax.grad`` (through
every CG solve, the 3x3 inertia solves and the quaternion rotations) against a central
difference with step 1e-5.

Usage: python experiments/grad3d/run.py    Writes results.json here.
"""

import dataclasses
import json
import os
import time

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

from jsph.calibrate import set_param, trajectory_fn  # noqa: E402
from jsph.cases.box3d import build_box3d  # noqa: E402
from jsph.config import Numerics  # noqa: E402
from jsph.phases import SOLID  # noqa: E402
from jsph.provenance import git_info  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def main():
    faces = {f: "periodic" for f in ("x-", "x+", "y-", "y+", "z-", "z+")}
    q0 = (np.cos(0.4), np.sin(0.4) * 0.6, 0.0, np.sin(0.4) * 0.8)
    body = {"shape": "ellipsoid", "center": (1.25, 1.25, 1.25), "axes": (0.7, 0.55, 0.5),
            "orientation": q0, "V": 100.0, "D": 1.5}
    case = build_box3d("ellipsoid", (2.5, 2.5, 2.5), 1 / 6, 10.0, faces, bodies=(body,),
                       gravity=(0.0, 0.0, -1.0))
    sol = case.kind == SOLID
    vel = case.velocities.copy()
    vel[sol] = np.cross([0.3, -0.2, 1.0], case.positions[sol] - case.positions[sol].mean(0))
    case = dataclasses.replace(case, velocities=vel)
    _, nbrs, traj = trajectory_fn(case, Numerics(), 5)

    def loss(d_ratio):
        (s, _), _ = traj(set_param(case.params, "density_ratio", d_ratio), nbrs)
        return s.body_omega[0, 2] + s.body_u[0, 2]

    t0 = time.perf_counter()
    g = float(jax.jit(jax.grad(loss))(1.5))
    wall_grad = time.perf_counter() - t0
    f = jax.jit(loss)
    e = 1e-5
    fd = (float(f(1.5 + e)) - float(f(1.5 - e))) / (2 * e)
    res = {"case": "3-D ellipsoid, periodic box", "n_particles": case.n, "n_solid": int(sol.sum()),
           "steps": 5, "parameter": "density_ratio D = 1.5", "loss": "omega_z + u_z at step 5",
           "grad_reverse_mode": g, "central_difference_step_1e-5": fd,
           "relative_difference": abs(g - fd) / abs(fd),
           "wall_seconds_grad_compile_and_run": wall_grad, "precision": "float64",
           "device": "cpu (2 cores)", "git": git_info(ROOT)}
    with open(os.path.join(HERE, "results.json"), "w") as fh:
        json.dump(res, fh, indent=1)
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
