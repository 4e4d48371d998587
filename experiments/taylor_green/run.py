"""Taylor-Green vortex at Re = 100 and 1000: the time-stepping schemes of the core against the exact
decay (``jsph.analytic.taylor_green_velocity``).

Unit periodic box, u = (-cos 2 pi x sin 2 pi y, sin 2 pi x cos 2 pi y) exp(-8 pi^2 t / Re), started
exact at t = 0. Each run (scheme, Re, particles across) is advanced by ``jsph.runner.run_case``
(HDF5 output, checkpoints: a killed run continues with --resume) to t = 1 and then t = 5; at each
of those the fluid velocities are compared with the exact field at the particles' positions and at
the run's own final time (the last step may pass t_end by less than one dt):
  peak_error = max_i |u_i| / exp(-8 pi^2 t / Re) - 1   (the peak speed against the exact decay)
  l2_error   = sqrt(sum_i |u_i - u_exact(x_i)|^2 / sum_i |u_exact(x_i)|^2)
  ke_ratio   = sum_i |u_i|^2 / sum_i |u_exact(x_i)|^2
The order is the least-squares slope of log(l2_error) against log(dp). float64, default Numerics()
except the fields named in config.json.

Usage:  python experiments/taylor_green/run.py [--quick] [--resume] [--only KEY]
Writes results/<key>.json per run, results.json, summary.json, tgv_convergence.png.
"""

from __future__ import annotations

import argparse
import json
import os
import time

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

from jsph import analytic, summary  # noqa: E402
from jsph.cases.single_phase import taylor_green  # noqa: E402
from jsph.config import Numerics  # noqa: E402
from jsph.phases import FLUID  # noqa: E402
from jsph.provenance import git_info, machine_info  # noqa: E402
from jsph.runner import run_case  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def tgv_errors(state, case, re):
    """peak, L2 and kinetic-energy measures of the fluid velocity against the exact field."""
    f = case.kind == FLUID
    r = np.mod(np.asarray(state.r)[f], 1.0)
    u = np.asarray(state.u)[f]
    t = float(state.t)
    ex = analytic.taylor_green_velocity(r, t, re)
    dec = analytic.taylor_green_decay(t, re)
    return {
        "t": t, "steps": int(state.step),
        "peak_error": float(np.max(np.linalg.norm(u, axis=1)) / dec - 1.0),
        "l2_error": float(np.sqrt(np.sum((u - ex) ** 2) / np.sum(ex**2))),
        "ke_ratio": float(np.sum(u**2) / np.sum(ex**2)),
    }


def run_one(scheme: dict, re: float, res: int, times, out_root: str, resume: bool):
    num = Numerics(**scheme["numerics"])
    case = taylor_green(re=re, resolution=res, t_end=times[-1], numerics=num)
    out = os.path.join(out_root, f"{scheme['name']}_re{int(re)}_n{res}")
    rows = []
    t0 = time.perf_counter()
    for k, t in enumerate(times):
        state, summ = run_case(case, num, out, t_end=t, resume=resume or k > 0, quiet=True,
                               steps_per_chunk=50, frame_every=1000, checkpoint_every=4)
        rows.append(tgv_errors(state, case, re))
    wall = time.perf_counter() - t0
    return {"scheme": scheme["name"], "numerics": scheme["numerics"], "re": re,
            "resolution": res, "n_particles": case.n, "dp": 1.0 / res, "at": rows,
            "wall_seconds": wall, "seconds_per_step": wall / max(rows[-1]["steps"], 1),
            "precision": "float64", "git": git_info(ROOT)}


def fitted_order(rows, key, t_index):
    dp = np.array([1.0 / r["resolution"] for r in rows])
    e = np.array([abs(r["at"][t_index][key]) for r in rows])
    if len(rows) < 2 or np.any(e <= 0):
        return None
    return float(np.polyfit(np.log(dp), np.log(e), 1)[0])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--config", default=os.path.join(HERE, "config.json"))
    ap.add_argument("--quick", action="store_true", help="the coarsest resolution only, t <= 1")
    ap.add_argument("--resume", action="store_true", help="continue unfinished runs")
    ap.add_argument("--only", default=None, help="run only keys containing this text")
    ap.add_argument("--out", default=HERE)
    args = ap.parse_args()
    cfg = json.load(open(args.config))
    res_dir = os.path.join(args.out, "results")
    os.makedirs(res_dir, exist_ok=True)
    run_root = os.path.join(args.out, "runs")  # HDF5 output and checkpoints (not committed)
    times = [1.0] if args.quick else cfg["times"]
    resolutions = cfg["resolutions"][:1] if args.quick else cfg["resolutions"]
    for scheme in cfg["schemes"]:
        for re in cfg["reynolds"]:
            for res in scheme.get("resolutions", resolutions):
                if args.quick and res != resolutions[0]:
                    continue
                key = f"{scheme['name']}_re{int(re)}_n{res}"
                path = os.path.join(res_dir, key + ".json")
                if (args.only and args.only not in key) or (os.path.exists(path) and not args.quick):
                    continue
                print("running", key, flush=True)
                row = run_one(scheme, re, res, times, run_root, args.resume)
                print(json.dumps(row), flush=True)
                if not args.quick:
                    with open(path, "w") as fh:
                        json.dump(row, fh, indent=1)
    collect(cfg, res_dir, args.out)


def collect(cfg, res_dir, out):
    rows = [json.load(open(os.path.join(res_dir, f))) for f in sorted(os.listdir(res_dir))
            if f.endswith(".json")]
    metrics = []
    exact = "exact Taylor-Green decay u0 exp(-8 pi^2 t / Re) (jsph/analytic.py)"
    for r in rows:
        base = dict(resolution={"particles_across": r["resolution"]},
                    n_particles=r["n_particles"], scheme=r["scheme"])
        for a in r["at"]:
            tag = f"{r['scheme']} Re {int(r['re'])} n {r['resolution']} t {a['t']:.3g}"
            dec = float(analytic.taylor_green_decay(a["t"], r["re"]))  # exact peak speed
            metrics.append(summary.relative_error(
                f"peak speed {tag}", dec * (1.0 + a["peak_error"]), dec, exact, t=a["t"],
                signed_error=a["peak_error"], **base))
            metrics.append(summary.relative_field_error(
                f"L2 velocity error {tag}", a["l2_error"], "L2 over the particles, relative to "
                "the exact field's L2", exact, t=a["t"], **base))
    # the target: Re 100, 50 across, default CFL, t = 1 (peak < 0.5 %, L2 < 1 %)
    for r in rows:
        if r["re"] == 100 and r["resolution"] == 50 and r["scheme"] == cfg["default_scheme"]:
            a = r["at"][0]
            base = dict(resolution={"particles_across": 50}, n_particles=r["n_particles"],
                        t=a["t"])
            metrics.append(summary.criterion("issue target: peak speed, Re 100, n 50, t 1",
                                             "|peak error| < 0.005", abs(a["peak_error"]),
                                             bool(abs(a["peak_error"]) < 0.005), **base))
            metrics.append(summary.criterion("issue target: L2 error, Re 100, n 50, t 1",
                                             "L2 error < 0.01", a["l2_error"],
                                             bool(a["l2_error"] < 0.01), **base))
    orders = []
    for scheme in cfg["schemes"]:
        for re in cfg["reynolds"]:
            sel = sorted([r for r in rows if r["scheme"] == scheme["name"] and r["re"] == re],
                         key=lambda r: r["resolution"])
            for ti in range(len(cfg["times"])):
                if len(sel) >= 2 and all(len(r["at"]) > ti for r in sel):
                    orders.append({"scheme": scheme["name"], "re": re, "t": cfg["times"][ti],
                                   "resolutions": [r["resolution"] for r in sel],
                                   "fitted_order_l2 (ours, fitted)": fitted_order(sel, "l2_error", ti)})
    summary.write_summary(os.path.join(out, "summary.json"), "taylor_green", metrics,
                          precision="float64", device="cpu (2 cores)",
                          wall_seconds=float(sum(r["wall_seconds"] for r in rows)),
                          fitted_orders=orders, machine=machine_info(),
                          commits=sorted({str(r.get("git", {}).get("commit")) for r in rows}))
    with open(os.path.join(out, "results.json"), "w") as fh:
        json.dump(rows, fh, indent=1)
    plot(cfg, rows, out)


def plot(cfg, rows, out):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(cfg["reynolds"]), figsize=(5 * len(cfg["reynolds"]), 4),
                             squeeze=False)
    for ax, re in zip(axes[0], cfg["reynolds"]):
        for scheme in cfg["schemes"]:
            sel = sorted([r for r in rows if r["scheme"] == scheme["name"] and r["re"] == re],
                         key=lambda r: r["resolution"])
            for ti, ls in zip(range(len(cfg["times"])), ("-o", "--s")):
                pts = [(r["resolution"], r["at"][ti]["l2_error"]) for r in sel if len(r["at"]) > ti]
                if pts:
                    x, y = zip(*pts)
                    ax.loglog(x, y, ls, label=f"{scheme['name']}, t = {cfg['times'][ti]:g}")
        ax.set_xlabel("particles across")
        ax.set_ylabel("L2 velocity error")
        ax.set_title(f"Taylor-Green, Re = {re:g} (float64)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "tgv_convergence.png"), dpi=110)


if __name__ == "__main__":
    main()
