"""Coarse model, fine data: the viscosity ratio V of SDD calibrated at d/dp 6 against the disc's
settling-velocity history computed at d/dp 11.

The practical use of a differentiable solver: an expensive trajectory (here our own d/dp 11 run
at V = ``--data-v``, ``experiments/sdd/results/res11_whm_V<V>_midpoint.csv`` from
``experiments/sdd/run.py production --res 11 --v <V>``, 26128 particles, default ``Numerics()``)
is the data, and a cheap model (d/dp 6, 8508 particles, same numerics; its uncalibrated run at
the data's V is ``res6_whm_V<V>_midpoint.csv``) gets the effective parameter that reproduces it.
At V = 100 the disc is rigid to within the resolution error and V is not identifiable (see
RESULTS.md); at V of 1 to 10 u_y(t) depends on V. The fitted V absorbs the coarse model's
resolution error (its body is 4.8 % too large in particle volume, its boundary layers
under-resolved); it is an effective value, not a measurement of the true V.

Residual: u_y of the model after each of its steps k (time t_k, from the model's own eq-18 steps)
minus the fine history interpolated linearly at t_k, over the steps k = 1..m of each window
T in ``--windows`` (m: the steps with t_k <= T at the start value). Fit:
``jsph.calibrate.fit_gauss_newton`` in log V (forward-mode
Jacobian through every step) from V = ``--start``. The spread of the recovered value is reported
two ways: across the windows, and as the formal standard error of log V at the optimum (which
treats the misfit as independent noise; the misfit here is model error, so it is a formal figure).
For each fit the model's u_y(30) and y(30) are also given beside the fine run's and the coarse
run's at the data's V.

Usage: python experiments/twin/coarse_to_fine.py [--data-v 100] [--windows 10,30] [--start V]
float64, CPU. Writes results/coarse_to_fine_sdd_res6_from_res11[_V<V>].json and
coarse_to_fine[_V<V>].png (no suffix for V = 100).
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
import matplotlib  # noqa: E402
import numpy as np  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from run import c2f_suffix, write_results_md  # noqa: E402

from jsph.calibrate import (  # noqa: E402
    check_flags,
    checked_neighbors,
    fit_gauss_newton,
    set_param,
    trajectory_flags,
    trajectory_fn,
)
from jsph.cases import sdd  # noqa: E402
from jsph.config import Numerics  # noqa: E402
from jsph.provenance import git_info  # noqa: E402
from jsph.runner import SimulationError  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
RES = os.path.join(HERE, "results")
SDD = os.path.join(ROOT, "experiments", "sdd", "results")


def tags(v):
    """(fine data, uncalibrated coarse model) run tags at V = v: d/dp 11 and 6, Numerics()."""
    return f"res11_whm_V{v:g}_midpoint", f"res6_whm_V{v:g}_midpoint"


def load_history(tag):
    """(t, y, u_y) of a committed SDD run."""
    d = np.genfromtxt(os.path.join(SDD, tag + ".csv"), delimiter=",", names=True)
    return d["t"], d["y"], d["u_y"]


def at30(t, y, u):
    """y(30) and u_y(30) of a history, interpolated linearly; None where it ends before t = 30
    (np.interp would return the last value)."""
    if t[-1] < 30.0 - 1e-9:
        return None
    return float(np.interp(30.0, t, y)), float(np.interp(30.0, t, u))


def steps_to(t_hist, t_end):
    """Steps of the uncalibrated coarse run up to time t_end (its step k ends at t_hist[k-1])."""
    return int(np.searchsorted(t_hist, t_end * (1 + 1e-9), side="right"))


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--windows", default="10,30", help="comma-separated window ends T")
    p.add_argument("--data-v", type=float, default=100.0, help="V of the fine data run")
    p.add_argument("--start", type=float, default=None, help="start value (default --data-v)")
    p.add_argument("--max-iter", type=int, default=12)
    a = p.parse_args(argv)
    windows = [float(x) for x in a.windows.split(",")]
    if a.start is None:
        a.start = a.data_v
    fine, coarse = tags(a.data_v)
    t_f, y_f, u_f = load_history(fine)
    t_c, y_c, u_c = load_history(coarse)
    num = Numerics()
    case = sdd.build(resolution=6.0, viscosity_ratio=a.start, numerics=num)
    # past t = 30, where u_y(30) is read, with room for a fitted V whose eq-18 steps are smaller
    # (at V = 1.6e8 the 243 steps of the start value reached t = 26.2 only)
    n_total = int(1.3 * steps_to(t_c, 30.0)) + 2
    stepper, nbrs, traj = trajectory_fn(case, num, n_total)  # the forward runs to t = 30
    t_fj, u_fj = jnp.asarray(t_f), jnp.asarray(u_f)

    def model(v, nbrs):
        (_, _), d = traj(set_param(case.params, "viscosity_ratio", v), nbrs)
        return d.t, d.body_x[:, 0, 1], d.body_u[:, 0, 1], trajectory_flags(d)

    run = jax.jit(model)
    t0 = time.perf_counter()
    t_m, _, _, flags = run(jnp.asarray(a.start), nbrs)
    if check_flags(flags, num, "in the coarse model at the start value"):  # overflowed
        nbrs = checked_neighbors(stepper, traj, case.params, nbrs)
        t_m, _, _, flags = run(jnp.asarray(a.start), nbrs)
    t_m = np.asarray(t_m)
    wall_forward = time.perf_counter() - t0
    print(f"N = {case.n}, {n_total} steps to t = {t_m[-1]:.3f}; forward {wall_forward:.0f} s",
          flush=True)

    fits = []
    for T in windows:
        m = int(np.sum(t_m <= T))  # the window's steps at the start value (t_k moves little)
        _, _, traj_w = trajectory_fn(case, num, m)

        def residual(values, traj_w=traj_w):
            (_, _), d = traj_w(set_param(case.params, "viscosity_ratio",
                                         values["viscosity_ratio"]), nbrs)
            return d.body_u[:, 0, 1] - jnp.interp(d.t, t_fj, u_fj)

        def report(h, T=T):
            print(f"  T = {T:g}, step {h['step']}: V = {h['values']['viscosity_ratio']:.5f}, "
                  f"|r|^2 = {h['loss']:.4e}, formal std(log V) = {h['formal_std_log'][0]:.3g}",
                  flush=True)

        t0 = time.perf_counter()
        fit, hist = fit_gauss_newton(residual, {"viscosity_ratio": a.start}, steps=a.max_iter,
                                     rtol=1e-4, callback=report)
        wall_fit = time.perf_counter() - t0
        v = fit["viscosity_ratio"]
        t, y, u, flags = run(jnp.asarray(v), nbrs)
        if check_flags(flags, num, f"in the coarse model at the fitted V = {v:.6g}"):
            raise SimulationError("the neighbour list overflowed at the fitted V; rerun")
        t, y, u = (np.asarray(x) for x in (t, y, u))
        fits.append({"window_t_end": T, "n_residuals": m, "v_fit": v,
                     "formal_std_log_v": hist[-1]["formal_std_log"][0],
                     "rms_misfit_start": float(np.sqrt(hist[0]["loss"] / m)),
                     "rms_misfit_fit": float(np.sqrt(hist[-1]["loss"] / m)),
                     "model_y30_uy30_at_fit": at30(t, y, u), "model_t_end": float(t[-1]),
                     "iterations": len(hist),
                     "history": hist, "wall_seconds_fit": wall_fit, "t": t.tolist(),
                     "u_y": u.tolist()})
        print(f"T = {T:g}: V = {v:.4f} ({len(hist)} iterations, {wall_fit:.0f} s)", flush=True)
        # written after every window, so that a stopped run keeps the windows it finished
        write(case, a, fits, t_f, y_f, u_f, t_c, y_c, u_c, n_total, wall_forward)


def write(case, a, fits, t_f, y_f, u_f, t_c, y_c, u_c, n_total, wall_forward):
    vs = np.array([f["v_fit"] for f in fits])
    fine, _ = tags(a.data_v)
    info = {"case": "sdd", "what": "V at d/dp 6 calibrated against our d/dp 11 u_y(t) history "
            "(self-referenced: both are jsph runs; the fitted V is an effective parameter of the "
            "coarse model)",
            "method": "Gauss-Newton in log V (jsph.calibrate.fit_gauss_newton)",
            "model": {"resolution": 6.0, "n_particles": case.n, "n_steps": n_total,
                      "numerics": "Numerics() (midpoint step, extrapolated walls)"},
            "data": {"file": f"experiments/sdd/results/{fine}.csv", "resolution": 11.0,
                     "n_particles": 26128, "V": a.data_v, "y30_uy30": at30(t_f, y_f, u_f)},
            "uncalibrated_model_y30_uy30": at30(t_c, y_c, u_c), "uncalibrated_V": a.data_v,
            "v_start": a.start, "fits": fits,
            "spread_across_windows": {"min": float(vs.min()), "max": float(vs.max()),
                                      "ratio": float(vs.max() / vs.min())},
            "wall_seconds_forward": wall_forward, "precision": "float64",
            "device": "cpu (2 cores), shared with one other job", "git": git_info(ROOT)}
    os.makedirs(RES, exist_ok=True)
    tag = c2f_suffix(a.data_v)
    with open(os.path.join(RES, f"coarse_to_fine_sdd_res6_from_res11{tag}.json"), "w") as fh:
        json.dump(info, fh, indent=1)
    plot(info, t_f, u_f, t_c, u_c, os.path.join(HERE, f"coarse_to_fine{tag}.png"))
    write_results_md()
    print(json.dumps({k: v for k, v in info.items() if k != "fits"}, indent=1), flush=True)


def plot(info, t_f, u_f, t_c, u_c, path):
    v = info["data"]["V"]
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    ax.plot(t_f, u_f, "k-", lw=2.2, label=f"data: d/dp 11, V = {v:g}")
    ax.plot(t_c, u_c, "C7--", label=f"model d/dp 6, V = {v:g} (uncalibrated)")
    for f, c in zip(info["fits"], ("C0", "C1", "C2", "C3"), strict=False):
        ax.plot(f["t"], f["u_y"], color=c, lw=1.2,
                label=f"model d/dp 6, V = {f['v_fit']:.3g} (fit to t <= {f['window_t_end']:g})")
    ax.set(xlabel="t", ylabel="u_y", title="SDD: coarse model calibrated to fine data",
           xlim=(0, 31))
    ax.legend(fontsize=8)
    inset = ax.inset_axes([0.5, 0.55, 0.45, 0.3])
    for f, c in zip(info["fits"], ("C0", "C1", "C2", "C3"), strict=False):
        inset.plot(f["t"], np.asarray(f["u_y"]) - np.interp(f["t"], t_f, u_f), color=c, lw=1)
    inset.plot(t_c, u_c - np.interp(t_c, t_f, u_f), "C7--", lw=1)
    inset.axhline(0, color="k", lw=0.6)
    inset.set_title("model - data", fontsize=7)
    inset.tick_params(labelsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
