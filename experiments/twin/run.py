"""Twin experiment on the SDD case: synthetic data at a known viscosity ratio, recovered by
gradient-based fitting through the whole trajectory.

Case: SDD (8 x 24 box, disc from rest at (4, 16), Rep 39.1, D 1.25, WHM) at d/dp ``--res``, the
main job's case. The data are the disc velocity u(t) over the first ``--steps`` steps at
V = ``--v-true``; the fit starts from ``--v-start`` and minimises the squared misfit of the whole
velocity series, in log V:
  gn    (default): ``jsph.calibrate.fit_scalar_gauss_newton`` (forward-mode Jacobian, one jvp per
        iteration through every step, CG solve included);
  lbfgs: ``jsph.calibrate.fit_scalar`` (optax L-BFGS, reverse-mode gradients of 1e4 mean sq.).
V = 3 is used because the settling velocity depends on V mostly below V ~ 30 (paper Table 1:
u_y(30) changes by 0.06 % from V = 30 to 100), so a twin at V = 100 is ill-posed at any
tolerance.

Usage: python experiments/twin/run.py [--res 6] [--steps 30] [--method gn|lbfgs]
float64, CPU. Writes results/twin_sdd_res<R>_<method>.json, twin_<method>.png, RESULTS.md.
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from jsph.calibrate import fit_scalar, fit_scalar_gauss_newton, set_param, trajectory_fn  # noqa: E402
from jsph.cases import sdd  # noqa: E402
from jsph.config import Numerics  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
RES = os.path.join(HERE, "results")


def _loss_span(r):
    """'first -> last' loss of a fit's history ('-' without one)."""
    h = r.get("history") or []
    if not h or "loss" not in h[0]:
        return "-"
    return f"{h[0]['loss']:.3g} -> {h[-1]['loss']:.3g}"


def write_results_md():
    rows = [json.load(open(p)) for p in sorted(glob.glob(os.path.join(RES, "twin_*.json")))]
    lines = ["# Twin experiment: recover V from a synthetic SDD trajectory", "",
             "Synthetic data: the disc velocity over the first steps of SDD at V_true; fit from "
             "V_start by least squares on the whole velocity series, differentiating through every "
             "step (CG pressure solves, rigidity constraint). float64, 2-core CPU shared with 2-3 "
             "other jobs (wall times are upper bounds). Reproduce: `python "
             "experiments/twin/run.py [--method gn|lbfgs]`. Issue target: within 2 % in at most "
             "50 optimiser steps.", "",
             "| method | scheme | d/dp | particles | steps (t) | V_true | V_start | V recovered | "
             "error | optimiser steps | loss evaluations | wall s |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        # runs without a scheme field were made before the defaults changed: the paper's scheme
        lines.append(f"| {r['method']} | {r.get('scheme', 'paper')} | {r['resolution']:g} | "
                     f"{r['n_particles']} | "
                     f"{r['n_steps']} ({r['t_window']:.2f}) | {r['v_true']:g} | {r['v_start']:g} | "
                     f"{r['v_fit']:.6f} | {100 * r['rel_error']:.2g} % | {r['optimiser_steps']} | "
                     f"{r['evaluations']} | {r['wall_seconds_fit']:.0f} |")
    joints = [json.load(open(p)) for p in sorted(glob.glob(os.path.join(RES, "joint_*.json")))]
    if joints:
        lines += ["", "## Joint fit of V and D", "",
                  "`python experiments/twin/joint.py [--method lbfgs|gn]`: both ratios from one "
                  "velocity series, differentiating through every step (lbfgs: optax L-BFGS on "
                  "reverse-mode gradients, `jsph.calibrate.fit_positive`; gn: Gauss-Newton on "
                  "forward-mode Jacobians, `jsph.calibrate.fit_gauss_newton`); default "
                  "`Numerics()` (midpoint step, extrapolated walls). Errors are against the "
                  "synthetic truth (a self-consistency check of the fit, not a validation).", "",
                  "| method | d/dp | particles | steps (t) | true (V, D) | start | recovered | "
                  "errors | optimiser steps | objective (its own): first -> last step | wall s |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in joints:
            tv, st, ft = r["true"], r["start"], r["fit"]
            er = r["rel_errors_against_the_synthetic_truth"]
            lines.append(
                f"| {r['method'].split(',')[0]} | {r['resolution']:g} | {r['n_particles']} | "
                f"{r['n_steps']} "
                f"({r['t_window']:.2f}) | ({tv['viscosity_ratio']:g}, {tv['density_ratio']:g}) | "
                f"({st['viscosity_ratio']:g}, {st['density_ratio']:g}) | "
                f"({ft['viscosity_ratio']:.5f}, {ft['density_ratio']:.6f}) | "
                f"{100 * er['viscosity_ratio']:.2g} %, {100 * er['density_ratio']:.2g} % | "
                f"{r['optimiser_steps']} | {_loss_span(r)} | {r['wall_seconds_fit']:.0f} |")
        lines += [f"- {r['method'].split(',')[0]}: {r['note']}" for r in joints if r.get("note")]
    else:
        lines += ["", "The joint fit of V and D (`python experiments/twin/joint.py`, optax L-BFGS "
                  "through `jsph.calibrate.fit_positive`) has no committed run yet: on the shared "
                  "2 cores one L-BFGS iteration (reverse mode through 20 steps of 8508 particles, "
                  "line search included) took 2-3 min, and the run was stopped after 2 iterations "
                  "(V 1.5 -> 1.54, D 1.5 -> 1.08; true 3 and 1.25)."]
    c2f = sorted(glob.glob(os.path.join(RES, "coarse_to_fine_sdd_res6_from_res11*.json")))
    for path in c2f:
        lines += coarse_to_fine_lines(json.load(open(path)))
    if not any(json.load(open(path))["data"]["V"] == 100 for path in c2f):
        lines += ["", "`experiments/twin/coarse_to_fine.py` (V of a d/dp 6 model calibrated by "
                  "Gauss-Newton to our d/dp 11 settling history at V = 100) has no committed "
                  "result, because V is not identifiable there. Run of 2026-12-18 (fd96844, "
                  "float64, 2-core CPU shared with other jobs), window T = 10, from V = 100: "
                  "|r|^2 1.8912e-2 at V = 100 (formal std(log V) 1.37), 1.8372e-2 at V = 448 "
                  "(std 10.4), 1.8289e-2 at V = 2009 (std 9.4), each Gauss-Newton step at the "
                  "log-step cap; stopped there. The misfit fell by 3.3 % while V grew "
                  "twentyfold: above V of about 100 the disc is rigid to within the resolution "
                  "error, u_y(t) hardly depends on V (our d/dp 6 Table 1 sweep, midpoint: "
                  "u_y(30) -0.3592 at V = 100, -0.3587 at 300, -0.3589 at 1000), and the coarse "
                  "model's misfit (its u_y(30) -0.3590 against -0.3610) is not of the kind V "
                  "can remove. A calibration of V against fine data needs data at a V where u_y "
                  "depends on V (V of 1 to 10)."]
    lines += ["", "Figures: `twin_<method>.png` (V and loss per optimiser step)"
              + (", `twin_joint*.png`" if joints else "")
              + "".join(f", `coarse_to_fine{c2f_suffix(json.load(open(p))['data']['V'])}.png`"
                        for p in c2f) + ".", ""]
    with open(os.path.join(HERE, "RESULTS.md"), "w") as fh:
        fh.write("\n".join(lines))


def c2f_suffix(v):
    """File-name suffix of experiments/twin/coarse_to_fine.py's outputs for data at V = v."""
    return "" if v == 100 else f"_V{v:g}"


def coarse_to_fine_lines(r):
    """RESULTS.md rows of experiments/twin/coarse_to_fine.py."""
    d, m = r["data"], r["model"]
    y0, u0 = r["uncalibrated_model_y30_uy30"]
    lines = ["", "## Coarse model, fine data: V at d/dp 6 calibrated to our d/dp 11 history "
             f"at V = {d['V']:g}", "",
             f"`python experiments/twin/coarse_to_fine.py --data-v {d['V']:g}`: the settling "
             "velocity u_y(t) of our "
             f"d/dp {d['resolution']:g} run ({d['n_particles']} particles, V = {d['V']:g}) is the "
             f"data; the model is SDD at d/dp {m['resolution']:g} ({m['n_particles']} particles, "
             f"{m['numerics']}), V fitted by Gauss-Newton in log V from V = {r['v_start']:g} on "
             "the misfit of u_y after each model step up to t = T. Self-referenced (both are jsph "
             "runs): the fitted V is the coarse model's effective parameter, absorbing its "
             "resolution error, not a measurement. The formal standard error treats the misfit "
             "as independent noise; it is model error, so the spread across windows is the more "
             f"honest figure. float64, {r['device']}.", "",
             "| window T | residuals | V fitted | formal std of log V | rms misfit: start -> fit "
             "| y(30), u_y(30) of the fitted model | iterations | wall s |",
             "|---|---|---|---|---|---|---|---|"]
    for f in r["fits"]:
        at = f["model_y30_uy30_at_fit"]
        at = (f"{at[0]:.4f}, {at[1]:.4f}" if at else
              f"not reached (the run ended at t = {f['model_t_end']:.2f})")
        lines.append(f"| {f['window_t_end']:g} | {f['n_residuals']} | {f['v_fit']:.4g} | "
                     f"{f['formal_std_log_v']:.2g} | {f['rms_misfit_start']:.2e} -> "
                     f"{f['rms_misfit_fit']:.2e} | {at} | {f['iterations']} | "
                     f"{f['wall_seconds_fit']:.0f} |")
    yd, ud = d["y30_uy30"]
    sp = r["spread_across_windows"]
    lines += ["", f"Data (d/dp {d['resolution']:g}): y(30) {yd:.4f}, u_y(30) {ud:.4f}; "
              f"uncalibrated model (d/dp {m['resolution']:g}, V = {d['V']:g}): y(30) {y0:.4f}, "
              f"u_y(30) {u0:.4f}. Fitted V across the windows: {sp['min']:.4g} to "
              f"{sp['max']:.4g} (ratio {sp['ratio']:.3g})."]
    if r.get("interpretation"):
        lines += ["", r["interpretation"]]
    return lines


def plot_fit(path, title, hist, curves, ylabel, reference):
    """The fitted values per optimiser step (``curves``: label -> values) against ``reference``
    (dashed), and the loss, side by side."""
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.4))
    ks = [h["step"] for h in hist]
    for (label, values), style in zip(curves.items(), ("o-", "s-", "^-"), strict=False):
        ax1.plot(ks, values, style, label=label)
    ax1.axhline(reference, color="k", ls="--", label="true")
    ax1.set(xlabel="optimiser step", ylabel=ylabel)
    ax1.legend()
    ax2.semilogy(ks, [max(h["loss"], 1e-300) for h in hist], "o-")
    ax2.set(xlabel="optimiser step", ylabel="loss")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--res", type=float, default=6.0)
    p.add_argument("--steps", type=int, default=30)
    p.add_argument("--v-true", type=float, default=3.0)
    p.add_argument("--v-start", type=float, default=1.5)
    p.add_argument("--method", choices=["gn", "lbfgs"], default="gn")
    a = p.parse_args(argv)
    num = Numerics()
    case = sdd.build(resolution=a.res, viscosity_ratio=a.v_true, numerics=num)
    _, nbrs, traj = trajectory_fn(case, num, a.steps)

    def series(v):
        (_, _), d = traj(set_param(case.params, "viscosity_ratio", v), nbrs)
        return d.body_u[:, 0, :], d.t[-1]

    t0 = time.perf_counter()
    target, t_window = jax.jit(series)(jnp.asarray(a.v_true))
    wall_data = time.perf_counter() - t0
    print(f"N = {case.n}, {a.steps} steps to t = {float(t_window):.3f}; data in {wall_data:.0f} s",
          flush=True)
    cb = lambda h: print(f"  step {h['step']}: V = {h['value']:.6f}, loss = {h['loss']:.3e}",  # noqa: E731
                         flush=True)
    t0 = time.perf_counter()
    if a.method == "gn":
        v, hist = fit_scalar_gauss_newton(lambda v: series(v)[0] - target, a.v_start, steps=20,
                                          callback=cb)
        evaluations = len(hist)
    else:
        loss = lambda v: 1e4 * jnp.mean((series(v)[0] - target) ** 2)  # noqa: E731
        v, hist = fit_scalar(loss, a.v_start, steps=50, rtol=1e-5, callback=cb)
        evaluations = None  # the zoom line search's calls are not counted
    wall_fit = time.perf_counter() - t0
    info = {"case": "sdd", "method": a.method, "scheme": "midpoint", "resolution": a.res,
            "n_particles": case.n,
            "n_steps": a.steps, "t_window": float(t_window), "v_true": a.v_true,
            "v_start": a.v_start, "v_fit": v, "rel_error": abs(v - a.v_true) / a.v_true,
            "optimiser_steps": len(hist), "evaluations": evaluations if evaluations else "n/a",
            "history": hist, "wall_seconds_data": wall_data, "wall_seconds_fit": wall_fit,
            "precision": "float64", "device": "cpu (2 cores)"}
    os.makedirs(RES, exist_ok=True)
    tag = f"twin_sdd_res{a.res:g}_{a.method}_midpoint"  # the runs without a suffix: paper scheme
    with open(os.path.join(RES, tag + ".json"), "w") as fh:
        json.dump(info, fh, indent=2)
    plot_fit(os.path.join(HERE, f"twin_{a.method}.png"),
             f"SDD twin, d/dp {a.res:g}, {a.steps} steps, {a.method}", hist,
             {"V": [h["value"] for h in hist]}, "V", a.v_true)
    write_results_md()
    print(json.dumps({k: v for k, v in info.items() if k != "history"}, indent=2))


if __name__ == "__main__":
    sys.exit(main())
