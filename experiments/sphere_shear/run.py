"""A free sphere in plane Couette flow at low Rep turns at half the shear rate (issue 17, item 4).

``jsph.cases.three_d.sphere_shear``: sphere of radius r at the centre of a 6r x 6r x 6r box, walls
y = 0 and 6r moving at -/+ U_w / 2 (G = U_w / H = 1 in units of 1/t_c), x and z periodic,
neutrally buoyant, V = 100, Rep = rho G r^2 / mu = ``--re``; default ``Numerics()``, float64.
Reference: a sphere in unbounded Stokes shear turns at omega_z = -G/2 (Jeffery 1922; the
rotation of a sphere is the fluid's local angular velocity, half the vorticity). The same set-up
in 2-D at r/dp 4 (tests/test_rigid.py) gives omega/G = 0.47. Confinement (H / r = 6) and the
coarse resolution shift the value a few percent; the sign and the size are the check.

Usage: python experiments/sphere_shear/run.py [--resolution 4] [--re 0.1] [--t-end 0.25]
       python experiments/sphere_shear/run.py --collect   (outputs again from results.json)
Writes results.json, summary.json, omega.png and RESULTS.md here.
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

from jsph import summary  # noqa: E402
from jsph.cases.three_d import sphere_shear  # noqa: E402
from jsph.config import Numerics  # noqa: E402
from jsph.provenance import git_info, machine_info  # noqa: E402
from jsph.runner import advance_until  # noqa: E402
from jsph.step import make_stepper  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--resolution", type=float, default=4.0)
    p.add_argument("--re", type=float, default=0.1)
    p.add_argument("--t-end", type=float, default=0.25)
    p.add_argument("--collect", action="store_true", help="rewrite the outputs from results.json")
    a = p.parse_args(argv)
    if a.collect:
        return write(json.load(open(os.path.join(HERE, "results.json"))))
    case = sphere_shear(resolution=a.resolution, re=a.re, t_end=a.t_end)
    st = make_stepper(case, Numerics())
    s = s0 = st.init(case.params)
    nbrs0 = st.allocate(s0)
    t, om, pos = [0.0], [np.asarray(s.body_omega)[0].tolist()], [np.asarray(s.body_x)[0].tolist()]
    t0 = time.perf_counter()
    for s, _nbrs, d in advance_until(st, s0, nbrs0, case.params, a.t_end, chunk_steps=20):
        t += d.t.tolist()
        om += d.body_omega[:, 0].tolist()
        pos += d.body_x[:, 0].tolist()
        print(f"t = {float(s.t):.4f}, omega = {om[-1]}, {time.perf_counter() - t0:.0f} s",
              flush=True)
    wall = time.perf_counter() - t0
    om = np.asarray(om)
    ratio = -om[-1, 2]
    res = {"case": "sphere_shear", "r_over_dp": a.resolution, "re": a.re, "H_over_r": 6.0,
           "t_end": a.t_end,
           "n_particles": case.n, "n_solid": int(np.sum(case.kind == 2)), "t": t[-1],
           "steps": len(t) - 1, "omega_over_G": ratio, "omega_xy_max": float(
               np.abs(om[-1, :2]).max()), "centre_drift": float(np.linalg.norm(
                   np.asarray(pos[-1]) - np.asarray(pos[0]))),
           "wall_seconds": wall, "seconds_per_step": wall / (len(t) - 1),
           "precision": "float64", "numerics": "Numerics()", "git": git_info(ROOT),
           "machine": machine_info(), "series": {"t": t, "omega": om.tolist()}}
    with open(os.path.join(HERE, "results.json"), "w") as fh:
        json.dump(res, fh, indent=1)
    write(res)


def write(res):
    """summary.json, omega.png and RESULTS.md from a results dict (``--collect`` rereads it)."""
    t = res["series"]["t"]
    om = np.asarray(res["series"]["omega"])
    ratio = res["omega_over_G"]
    change = summary.change_over_last(t, -om[:, 2])
    base = {"resolution": {"r_over_dp": res["r_over_dp"]}, "n_particles": res["n_particles"],
            "re": res["re"]}
    metrics = [summary.relative_error(
        "omega_z / G against the Stokes value 1/2", ratio, 0.5,
        "Jeffery 1922: a sphere in unbounded Stokes shear turns at half the shear rate "
        "(confinement H/r = 6 and Rep > 0 not corrected)", **base),
        summary.own_value("change of -omega_z / G over the last 20 % of the run", change,
                          "ours, no reference", **base)]
    summary.write_summary(os.path.join(HERE, "summary.json"), "sphere_shear", metrics,
                          precision="float64", device="cpu (2 cores)",
                          wall_seconds=res["wall_seconds"], git=res["git"])
    fig, ax = plt.subplots(figsize=(5, 3.4))
    ax.plot(t, -om[:, 2], label="-omega_z / G (jsph)")
    ax.axhline(0.5, color="k", ls=":", label="Stokes, unbounded: 1/2")
    ax.set(xlabel="t G", ylabel="-omega_z / G",
           title=f"sphere in shear, Rep {res['re']:g}, r/dp {res['r_over_dp']:g}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "omega.png"), dpi=110)
    plt.close(fig)
    lines = ["# A free sphere in plane Couette flow", "",
             f"`python experiments/sphere_shear/run.py --resolution {res['r_over_dp']:g} --re "
             f"{res['re']:g} --t-end {res['t_end']:g}`: sphere radius r at the centre of a 6r "
             "cube, walls y = 0, 6r moving at -/+ U_w / 2, x and z periodic, neutrally buoyant, "
             "V = 100, default `Numerics()`, float64, 2-core CPU. The run covers "
             f"{res['t'] / res['re']:.1f} viscous times r^2 / nu.", "",
             "| r/dp | particles | Rep | t G | steps | -omega_z / G | Stokes (unbounded) | "
             "error | change over the last 20 % | max(abs(omega_x), abs(omega_y)) / G | centre drift / r "
             "| s per step |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|",
             f"| {res['r_over_dp']:g} | {res['n_particles']} | {res['re']:g} | {res['t']:.3f} | "
             f"{res['steps']} | {ratio:.4f} | 0.5 | {100 * (ratio - 0.5) / 0.5:+.1f} % | "
             f"{change:.1e} | {res['omega_xy_max']:.1e} | {res['centre_drift']:.1e} | "
             f"{res['seconds_per_step']:.2f} |", "",
             "The 2-D counterpart (a disc, r/dp 4, H/r 6, Rep 0.1, t = 0.25, tests/test_rigid.py) "
             "gives omega/G = 0.47. Figure: `omega.png`.", ""]
    lines += ["The committed runs (made before 2026-12-18) advanced in whole chunks of 20 "
              "steps, so they end up to a chunk past t_end (the t column); the script now stops "
              "at the first step that reaches t_end (`jsph.runner.advance_until`).", ""]
    with open(os.path.join(HERE, "RESULTS.md"), "w") as fh:
        fh.write("\n".join(lines))
    print(json.dumps({k: v for k, v in res.items() if k != "series"}, indent=1))


if __name__ == "__main__":
    sys.exit(main())
