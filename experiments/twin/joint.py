"""Joint twin experiment on SDD: the viscosity ratio V and the density ratio D recovered together
through the trajectory, by ``--method``
  lbfgs (default): one optax fit (``jsph.calibrate.fit_positive``, L-BFGS in log space) of 1e4
        times the mean squared misfit, reverse-mode gradients through every step;
  gn: ``jsph.calibrate.fit_gauss_newton`` on the misfit itself (forward-mode Jacobian, two
        tangents of one pass per iteration).

Synthetic data: the disc velocity u(t) over the first ``--steps`` steps of SDD at d/dp ``--res``
with (V, D) = ``--true``; the fit starts from ``--start`` and minimises 1e4 times the mean squared
misfit of the whole velocity series, differentiating through every step (CG pressure solves,
rigidity constraint). Data and model share the numerics (default ``Numerics()``),
so the true values reproduce the data exactly; the time steps follow each parameter set's own
eq-18 rule, so step k of the model and of the data coincide in time only at the optimum.

Usage: python experiments/twin/joint.py [--res 6] [--steps 30] [--true 3,1.25] [--start 1.5,1.5]
       [--method lbfgs|gn] [--rtol 1e-6] [--max-iter 40]
float64, CPU. Writes results/joint_sdd_res<R>[_gn].json and twin_joint[_gn].png; run.py's RESULTS.md
writer lists it.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
from run import plot_fit, write_results_md  # noqa: E402

from jsph.calibrate import fit_gauss_newton, fit_positive, set_param, trajectory_fn  # noqa: E402
from jsph.cases import sdd  # noqa: E402
from jsph.config import Numerics  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
RES = os.path.join(HERE, "results")
NAMES = ("viscosity_ratio", "density_ratio")


def pair(text):
    v = [float(x) for x in text.split(",")]
    if len(v) != 2 or min(v) <= 0:
        raise argparse.ArgumentTypeError(f"{text!r}: two positive numbers 'V,D' expected")
    return v


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--res", type=float, default=6.0)
    p.add_argument("--steps", type=int, default=30)
    p.add_argument("--true", type=pair, default=[3.0, 1.25])
    p.add_argument("--start", type=pair, default=[1.5, 1.5])
    p.add_argument("--max-iter", type=int, default=40)
    p.add_argument("--method", choices=["lbfgs", "gn"], default="lbfgs")
    p.add_argument("--rtol", type=float, default=1e-6,
                   help="stop when the largest relative change of a value falls below it")
    a = p.parse_args(argv)
    num = Numerics()
    truth = dict(zip(NAMES, a.true, strict=True))
    case = sdd.build(resolution=a.res, viscosity_ratio=truth["viscosity_ratio"],
                     density_ratio=truth["density_ratio"], numerics=num)
    _, nbrs, traj = trajectory_fn(case, num, a.steps)

    def series(values):
        params = case.params
        for k in NAMES:
            params = set_param(params, k, values[k])
        (_, _), d = traj(params, nbrs)
        return d.body_u[:, 0, :], d.t[-1]

    t0 = time.perf_counter()
    target, t_window = jax.jit(series)({k: jnp.asarray(v) for k, v in truth.items()})
    wall_data = time.perf_counter() - t0
    print(f"N = {case.n}, {a.steps} steps to t = {float(t_window):.3f}; data in {wall_data:.0f} s",
          flush=True)

    def loss(values):
        return 1e4 * jnp.mean((series(values)[0] - target) ** 2)

    def report(h):
        print(f"  step {h['step']}: " + ", ".join(f"{k} = {v:.6f}" for k, v in h["values"].items())
              + f", loss = {h['loss']:.3e}", flush=True)

    t0 = time.perf_counter()
    start = dict(zip(NAMES, a.start, strict=True))
    if a.method == "gn":
        fit, hist = fit_gauss_newton(lambda v: series(v)[0] - target, start, steps=a.max_iter,
                                     rtol=a.rtol, callback=report)
        method = "Gauss-Newton (jsph.calibrate.fit_gauss_newton), joint (V, D)"
    else:
        fit, hist = fit_positive(loss, start, steps=a.max_iter, rtol=a.rtol, callback=report)
        method = "optax lbfgs, joint (V, D)"
    wall_fit = time.perf_counter() - t0
    errors = {k: abs(fit[k] - truth[k]) / truth[k] for k in NAMES}
    info = {"case": "sdd", "method": method, "resolution": a.res,
            "n_particles": case.n, "n_steps": a.steps, "t_window": float(t_window),
            "true": truth, "start": start, "fit": fit,
            "rel_errors_against_the_synthetic_truth": errors, "optimiser_steps": len(hist),
            "rtol": a.rtol, "max_iter": a.max_iter,
            "history": hist, "wall_seconds_data": wall_data, "wall_seconds_fit": wall_fit,
            "numerics": "Numerics() (midpoint step, extrapolated walls)",
            "precision": "float64", "device": "cpu (2 cores)"}
    os.makedirs(RES, exist_ok=True)
    suffix = "_gn" if a.method == "gn" else ""
    with open(os.path.join(RES, f"joint_sdd_res{a.res:g}{suffix}.json"), "w") as fh:
        json.dump(info, fh, indent=2)
    label = "Gauss-Newton" if a.method == "gn" else "optax L-BFGS"
    plot_fit(os.path.join(HERE, f"twin_joint{suffix}.png"),
             f"SDD joint twin (V, D), d/dp {a.res:g}, {a.steps} steps, {label}", hist,
             {f"{k} / true": [h["values"][k] / truth[k] for h in hist] for k in NAMES},
             "value / true value", 1.0)
    write_results_md()
    print(json.dumps({k: v for k, v in info.items() if k != "history"}, indent=2))


if __name__ == "__main__":
    sys.exit(main())
