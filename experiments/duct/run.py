"""3-D duct Poiseuille start-up against its double-series solution (issue 17, item 3).

Square duct [0, 1]^2 in (y, z), no-slip walls, periodic along x over ``--spacings-x`` particle
spacings (the flow does not depend on x); Re = 1 (U the steady centre speed, H the side),
started from rest by the body force F = 1 / (Re c), c = 0.07367 (``jsph.cases.three_d.duct``),
default ``Numerics()`` (midpoint step, extrapolated walls), float64.
At the first step with t >= ``--t-end`` the SPH x-velocity of every fluid particle is compared
with ``jsph.analytic.duct_startup`` at its own (y, z) and that exact time:

  l2    sqrt(sum_i (u_i - u_a,i)^2 / sum_i u_a,i^2)   (relative L2 over the particles)
  linf  max_i |u_i - u_a,i| / max_i u_a,i
  vw    max_i sqrt(v_i^2 + w_i^2) (exact: 0)

The observed order is the least-squares slope of log(l2) against log(dp) over the resolutions.
Usage: python experiments/duct/run.py [--resolutions 10,14,20] [--spacings-x 10] [--t-end 0.2]
Writes results.json (after every resolution), summary.json, convergence.png and RESULTS.md here.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)

import matplotlib  # noqa: E402
import numpy as np  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from jsph import analytic, summary  # noqa: E402
from jsph.cases.three_d import duct  # noqa: E402
from jsph.config import Numerics  # noqa: E402
from jsph.phases import FLUID  # noqa: E402
from jsph.provenance import git_info, machine_info  # noqa: E402
from jsph.runner import advance_until  # noqa: E402
from jsph.step import make_stepper  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
SOURCE = "double sine series of the duct start-up (jsph.analytic.duct_startup)"


def run_one(res, length, t_end):
    case = duct(resolution=res, length=length, t_end=t_end)
    st = make_stepper(case, Numerics())
    state = state0 = st.init(case.params)
    nbrs0 = st.allocate(state0)
    t0 = time.perf_counter()
    steps = 0
    for state, _nbrs, d in advance_until(st, state0, nbrs0, case.params, t_end, chunk_steps=10):
        steps += len(d.t)
        print(f"  n {res}: t = {float(state.t):.4f} ({time.perf_counter() - t0:.0f} s)",
              flush=True)
    wall = time.perf_counter() - t0
    f = case.kind == FLUID
    r, u = np.asarray(state.r)[f], np.asarray(state.u)[f]
    t = float(state.t)
    ua = analytic.duct_startup(r[:, 1], r[:, 2], t, 1.0, 1.0, case.info["force"],
                               case.info["nu"])
    return {"resolution": res, "n_particles": case.n, "n_fluid": int(f.sum()), "dp": 1.0 / res,
            "length": length, "t": t, "steps": steps,
            "l2": float(np.sqrt(np.sum((u[:, 0] - ua) ** 2) / np.sum(ua**2))),
            "linf": float(np.max(np.abs(u[:, 0] - ua)) / np.max(ua)),
            "mean_signed_error": float(np.mean(u[:, 0] - ua) / np.max(ua)),
            "vw_max": float(np.max(np.linalg.norm(u[:, 1:], axis=1))),
            "wall_seconds": wall, "seconds_per_step": wall / steps,
            "git_commit": git_info(ROOT)["commit"][:7]}


def fitted_order(rows, key):
    dp = np.log([r["dp"] for r in rows])
    e = np.log([r[key] for r in rows])
    return float(np.polyfit(dp, e, 1)[0])


def write(rows, args):
    info = {"case": "duct", "re": 1.0, "t_end": args.t_end, "numerics": "Numerics()",
            "precision": "float64", "rows": rows, "machine": machine_info(),
            "git": git_info(ROOT), "device": "cpu (2 cores)"}
    if len(rows) >= 2:
        info["fitted_order_l2 (ours, fitted)"] = fitted_order(rows, "l2")
    with open(os.path.join(HERE, "results.json"), "w") as fh:
        json.dump(info, fh, indent=1)
    write_outputs(rows, args, info)


def write_outputs(rows, args, info):
    """summary.json, convergence.png and RESULTS.md from the rows (``--collect`` rereads them)."""
    metrics = []
    for r in rows:
        base = {"resolution": {"particles_across_H": r["resolution"]},
                "n_particles": r["n_particles"], "t": r["t"]}
        metrics.append(summary.relative_field_error(
            f"L2 u error, n {r['resolution']}", r["l2"], "L2 over the fluid particles, "
            "relative to the series' L2", SOURCE, **base))
        metrics.append(summary.criterion(
            f"issue target: L2 below 1 %, n {r['resolution']}", "L2 error < 0.01", r["l2"],
            bool(r["l2"] < 0.01), **base))
    if len(rows) >= 2:
        metrics.append(summary.own_value(
            "observed order of the L2 error", info["fitted_order_l2 (ours, fitted)"], "fitted",
            resolution={"particles_across_H": rows[-1]["resolution"]},
            n_particles=rows[-1]["n_particles"],
            fitted_over={"particles_across_H": [r["resolution"] for r in rows],
                         "n_particles": [r["n_particles"] for r in rows]}))
    summary.write_summary(os.path.join(HERE, "summary.json"), "duct", metrics,
                          precision="float64", device="cpu (2 cores)",
                          wall_seconds=sum(r["wall_seconds"] for r in rows), git=info["git"])
    fig, ax = plt.subplots(figsize=(4.6, 3.6))
    dp = np.array([r["dp"] for r in rows])
    ax.loglog(dp, [r["l2"] for r in rows], "o-", label="L2")
    ax.loglog(dp, [r["linf"] for r in rows], "s--", label="Linf / max")
    ax.loglog(dp, rows[0]["l2"] * (dp / dp[0]) ** 2, "k:", label="slope 2")
    ax.set(xlabel="dp / H", ylabel="relative error", title=f"3-D duct start-up, Re 1, "
           f"t = {args.t_end:g}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "convergence.png"), dpi=110)
    plt.close(fig)
    lines = ["# 3-D duct Poiseuille start-up", "",
             "Square duct, walls on four sides, periodic along x; Re = 1, started from rest by a "
             "uniform body force; SPH x-velocity against the double sine series "
             "(`jsph.analytic.duct_startup`) at each fluid particle, default `Numerics()`, "
             "float64, "
             f"2-core CPU. Reproduce: `python experiments/duct/run.py --resolutions "
             f"{','.join(str(r['resolution']) for r in rows)} --spacings-x {args.spacings_x} "
             f"--t-end {args.t_end:g}`. Issue target: L2 below 1 %.", "",
             "| across H | particles | t | steps | L2 | Linf / max | mean signed error / max | "
             "max sqrt(v^2 + w^2) | s per step | run at |", "|---" * 10 + "|"]
    for r in rows:
        lines.append(f"| {r['resolution']} | {r['n_particles']} | {r['t']:.4f} | {r['steps']} | "
                     f"{100 * r['l2']:.2f} % | {100 * r['linf']:.2f} % | "
                     f"{100 * r['mean_signed_error']:+.2f} % | {r['vw_max']:.1e} | "
                     f"{r['seconds_per_step']:.2f} | {r.get('git_commit', '')} |")
    if len(rows) >= 2:
        lines += ["", f"Observed order of L2 (least-squares slope, ours, fitted): "
                      f"{info['fitted_order_l2 (ours, fitted)']:.2f}."]
    lines += ["", "The SPH flow runs ahead of the series (positive mean signed error) by an "
              "amount that falls with the error. The same 3-D core run as a plane channel "
              "extruded along z reproduces the 2-D channel's error at equal resolution "
              "(tests/test_three_d.py: L2 2.44 % in both at 10 across).", "",
              "Figure: `convergence.png`.", ""]
    lines += ["The committed runs (made before 2026-12-18) advanced in whole chunks of 10 "
              "steps, so they end up to a chunk past t_end (the t column); the script now stops "
              "at the first step that reaches t_end (`jsph.runner.advance_until`).", ""]
    with open(os.path.join(HERE, "RESULTS.md"), "w") as fh:
        fh.write("\n".join(lines))


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--resolutions", default="10,14,20")
    p.add_argument("--spacings-x", type=int, default=10)
    p.add_argument("--t-end", type=float, default=0.2)
    p.add_argument("--collect", action="store_true", help="rewrite the outputs from results.json")
    p.add_argument("--resume", action="store_true",
                   help="keep the rows of results.json and run only the resolutions it lacks")
    args = p.parse_args(argv)
    rows = []
    path = os.path.join(HERE, "results.json")
    if (args.resume or args.collect) and os.path.exists(path):
        rows = json.load(open(path))["rows"]
    if args.collect:
        return write_outputs(rows, args, json.load(open(path)))
    for res in (int(x) for x in args.resolutions.split(",")):
        if any(r["resolution"] == res for r in rows):
            continue
        rows.append(run_one(res, args.spacings_x / res, args.t_end))
        rows.sort(key=lambda r: r["resolution"])
        print(json.dumps(rows[-1]), flush=True)
        write(rows, args)


if __name__ == "__main__":
    sys.exit(main())
