"""A free prolate spheroid in plane Couette flow at low Rep turns at Jeffery's rate (issue 17,
item 4): the angular velocity of its symmetry axis at three orientations in the flow-gradient
plane, against Jeffery (1922).

``jsph.cases.three_d.spheroid_shear``: spheroid of semi-axes (2b, b, b) at the centre of an
8b x 8b x 6b box, walls y = 0 and 8b moving at -/+ U_w / 2 (G = 1), x and z periodic, neutrally
buoyant, V = 100, Rep = rho G b^2 / mu = ``--re``; default ``Numerics()``, float64. Started from
rest in the Couette profile, the spheroid spins up in about one viscous time b^2 / nu; the run
covers ``--t-end`` (1.2 viscous times at Rep 0.1), over which its axis turns by a few degrees.
Reference: Jeffery, Proc. R. Soc. Lond. A 102 (1922) 161: in unbounded Stokes shear the axis
turns at d(phi)/dt = -G (a^2 sin^2 phi + cos^2 phi) / (a^2 + 1) (``jsph.analytic.jeffery_rate``):
-0.2, -0.5 and -0.8 G at phi = 0, 45 and 90 degrees for a = 2. That rate, integrated over all
phi, is the orbit (period 2 pi (a + 1/a) / G = 15.7 / G): a whole orbit at Rep 0.1 would take
about 130 times this run, so it is the rate at three points of the orbit that is checked here,
not the period. Confinement (8b box, walls 2b from the tips at 90 degrees), Rep > 0 and the
coarse resolution (b/dp 3) are not corrected.

Usage: python experiments/jeffery/run.py [--angles 0,45,90] [--resolution 3] [--re 0.1]
       [--t-end 0.12]
       python experiments/jeffery/run.py --collect   (outputs again from results/)
Writes results/angle_<deg>.json, summary.json, jeffery.png and RESULTS.md here.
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
from jsph.analytic import jeffery_rate  # noqa: E402
from jsph.cases.three_d import spheroid_shear  # noqa: E402
from jsph.config import Numerics  # noqa: E402
from jsph.geometry import quaternion_matrix  # noqa: E402
from jsph.provenance import git_info, machine_info  # noqa: E402
from jsph.runner import advance_until  # noqa: E402
from jsph.step import make_stepper  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
RES = os.path.join(HERE, "results")
ASPECT = 2.0


def axis_angle(quaternion, phi0):
    """Angle (radians, from x) of the body's symmetry axis R(q) (cos phi0, sin phi0, 0), q the
    rotation since t = 0 (``State.body_theta``), and the axis's out-of-plane component."""
    ax = quaternion_matrix(quaternion) @ np.array([np.cos(phi0), np.sin(phi0), 0.0])
    return float(np.arctan2(ax[1], ax[0])), float(abs(ax[2]))


def run_angle(deg, a):
    case = spheroid_shear(resolution=a.resolution, re=a.re, aspect=ASPECT,
                          angle=np.radians(deg), t_end=a.t_end)
    st = make_stepper(case, Numerics())
    s = s0 = st.init(case.params)
    nbrs0 = st.allocate(s0)
    t, om = [0.0], [np.asarray(s.body_omega)[0].tolist()]
    quat = [np.asarray(s.body_theta)[0].tolist()]
    t0 = time.perf_counter()
    for s, _nbrs, d in advance_until(st, s0, nbrs0, case.params, a.t_end, chunk_steps=10):
        t += d.t.tolist()
        om += d.body_omega[:, 0].tolist()
        quat.append(np.asarray(s.body_theta)[0].tolist())
        print(f"angle {deg}: t = {float(s.t):.4f}, omega = {om[-1]}, "
              f"{time.perf_counter() - t0:.0f} s", flush=True)
    wall = time.perf_counter() - t0
    phi_end, tilt = axis_angle(quat[-1], np.radians(deg))
    om = np.asarray(om)
    return {"case": "spheroid_shear", "aspect": ASPECT, "angle_deg": deg,
            "b_over_dp": a.resolution, "re": a.re, "box_over_b": [8.0, 8.0, 6.0],
            "t_end": a.t_end, "n_particles": case.n, "n_solid": int(np.sum(case.kind == 2)),
            "t": t[-1], "steps": len(t) - 1, "omega_z_over_G": float(om[-1, 2]),
            "omega_xy_max": float(np.abs(om[-1, :2]).max()),
            "axis_angle_end_deg": float(np.degrees(phi_end)), "axis_out_of_plane": tilt,
            "wall_seconds": wall, "seconds_per_step": wall / (len(t) - 1),
            "precision": "float64", "numerics": "Numerics()", "git": git_info(ROOT),
            "machine": machine_info(), "series": {"t": t, "omega": om.tolist()}}


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--angles", default="0,45,90", help="degrees from the flow direction")
    p.add_argument("--resolution", type=float, default=3.0, help="b / dp")
    p.add_argument("--re", type=float, default=0.1)
    p.add_argument("--t-end", type=float, default=0.12)
    p.add_argument("--collect", action="store_true", help="rewrite the outputs from results/")
    a = p.parse_args(argv)
    os.makedirs(RES, exist_ok=True)
    if not a.collect:
        for deg in (float(x) for x in a.angles.split(",")):
            res = run_angle(deg, a)
            with open(os.path.join(RES, f"angle_{deg:g}.json"), "w") as fh:
                json.dump(res, fh, indent=1)
    rows = [json.load(open(os.path.join(RES, f))) for f in sorted(os.listdir(RES))
            if f.endswith(".json")]
    write(sorted(rows, key=lambda r: r["angle_deg"]))


def write(rows):
    """summary.json, jeffery.png and RESULTS.md from the per-angle results."""
    metrics, table = [], []
    src = ("Jeffery, Proc. R. Soc. Lond. A 102 (1922) 161: unbounded Stokes shear, "
           "d(phi)/dt = -G (a^2 sin^2 + cos^2) / (a^2 + 1) (confinement and Rep > 0 not "
           "corrected)")
    for r in rows:
        # Jeffery's rate is a function of the current orientation: compare the rate at the end of
        # the run with his rate at the axis angle there (the axis turns by up to 3 degrees)
        ref = jeffery_rate(np.radians(r["axis_angle_end_deg"]), r["aspect"])
        ref0 = jeffery_rate(np.radians(r["angle_deg"]), r["aspect"])
        om = np.asarray(r["series"]["omega"])
        change = summary.change_over_last(r["series"]["t"], om[:, 2])
        base = {"resolution": {"b_over_dp": r["b_over_dp"]}, "n_particles": r["n_particles"],
                "re": r["re"], "angle_deg": r["angle_deg"], "aspect": r["aspect"]}
        metrics.append(summary.relative_error(
            f"omega_z / G at the end of the run started at phi = {r['angle_deg']:g} deg, against "
            f"Jeffery's rate at the axis angle then ({r['axis_angle_end_deg']:.2f} deg)",
            r["omega_z_over_G"], float(ref), src, **base))
        metrics.append(summary.own_value(
            f"change of omega_z / G over the last 20 % of the run, phi = {r['angle_deg']:g} deg",
            change, "ours, no reference", **base))
        r["ref"], r["ref0"], r["change"] = float(ref), float(ref0), change
        table.append(
            f"| {r['angle_deg']:g} | {r['b_over_dp']:g} | {r['n_particles']} | {r['re']:g} | "
            f"{r['t']:.3f} | {r['steps']} | {r['axis_angle_end_deg']:.2f} | "
            f"{r['omega_z_over_G']:.4f} | {ref:.4f} | "
            f"{100 * (r['omega_z_over_G'] - ref) / abs(ref):+.1f} % | {ref0:.4f} | "
            f"{change:.1e} | {r['omega_xy_max']:.1e} | {r['seconds_per_step']:.2f} |")
    if len(rows) >= 2:
        lo = min(rows, key=lambda r: abs(r["ref"]))
        hi = max(rows, key=lambda r: abs(r["ref"]))
        ratio = hi["omega_z_over_G"] / lo["omega_z_over_G"]
        metrics.append(summary.relative_error(
            f"ratio of omega_z at phi = {hi['angle_deg']:g} to phi = {lo['angle_deg']:g} deg",
            ratio, hi["ref"] / lo["ref"], src + "; at the end angles (a^2 for exactly 90 / 0 deg)",
            resolution={"b_over_dp": hi["b_over_dp"]}, n_particles=hi["n_particles"],
            re=hi["re"], aspect=hi["aspect"]))
    summary.write_summary(os.path.join(HERE, "summary.json"), "jeffery", metrics,
                          precision="float64", device="cpu (2 cores)",
                          wall_seconds=float(sum(r["wall_seconds"] for r in rows)),
                          git=rows[-1]["git"])
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.6))
    for r in rows:
        om = np.asarray(r["series"]["omega"])
        line, = ax.plot(r["series"]["t"], -om[:, 2], label=f"jsph, phi = {r['angle_deg']:g} deg")
        ax.axhline(-r["ref"], color=line.get_color(), ls=":")
    ax.set(xlabel="t G", ylabel="-omega_z / G",
           title=f"spheroid a/b = {ASPECT:g} in shear (dotted: Jeffery)")
    ax.legend(fontsize=8)
    phi = np.linspace(0, np.pi, 181)
    bx.plot(np.degrees(phi), -jeffery_rate(phi, ASPECT), "k-", label="Jeffery 1922 (Stokes)")
    bx.plot([r["axis_angle_end_deg"] % 180 for r in rows], [-r["omega_z_over_G"] for r in rows],
            "o", label="jsph, end of run (at its axis angle then)")
    bx.set(xlabel="axis angle phi from the flow (deg)", ylabel="-d(phi)/dt / G")
    bx.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(HERE, "jeffery.png"), dpi=110)
    plt.close(fig)
    r0 = rows[0]
    lines = ["# A free prolate spheroid in plane Couette flow: Jeffery's rate", "",
             f"`python experiments/jeffery/run.py --resolution {r0['b_over_dp']:g} --re "
             f"{r0['re']:g} --t-end {r0['t_end']:g}`: spheroid of semi-axes (2b, b, b), its "
             "axis in the flow-gradient plane at phi from the flow, at the centre of an "
             "8b x 8b x 6b box, walls y = 0, 8b moving at -/+ U_w / 2, x and z periodic, "
             "neutrally buoyant, V = 100, default `Numerics()`, float64, 2-core CPU (shared "
             "with another run, so s per step are upper bounds). Each run covers "
             f"{r0['t'] / r0['re']:.1f} viscous times b^2 / nu from rest. Reference: Jeffery "
             "(1922), unbounded Stokes flow; what is compared is the rate at three points of "
             "the orbit, not its period (a whole orbit, 15.7 / G, is about 130 times these runs "
             "at Rep 0.1).", "",
             "Jeffery's rate depends on the current orientation, so the rate at the end of each "
             "run is compared with his rate at the axis angle then (phi_end); his rate at the "
             "starting angle is listed beside it.", "",
             "| phi_0 (deg) | b/dp | particles | Rep | t G | steps | phi_end (deg) | "
             "omega_z / G at the end | Jeffery at phi_end | error | Jeffery at phi_0 | change "
             "over the last 20 % | max(abs(omega_x), abs(omega_y)) / G | s per step |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|", *table, ""]
    if len(rows) >= 2:
        lines += [f"Ratio of the rates at phi = {hi['angle_deg']:g} and {lo['angle_deg']:g} "
                  f"deg: {ratio:.3f} (Jeffery at the end angles {hi['ref'] / lo['ref']:.3f}; "
                  f"{hi['ref0'] / lo['ref0']:.3f} at the starting angles).", ""]
    lines += ["The rates still change at the end (the column 'change over the last 20 %'): the "
              "body spins up in about one viscous time b^2 / nu (Rep / G), but its disturbance "
              "crosses the box only in (8b)^2 / nu = 64 Rep / G, 53 times these runs, so the "
              "figures are the rate in the confined box during its approach, not a settled "
              "value.", "",
              "Figure: `jeffery.png` (left: spin-up at each angle, dotted Jeffery; right: "
              "Jeffery's rate over the orbit and ours at the end of each run).", ""]
    lines += ["The committed runs (made before 2026-12-18) advanced in whole chunks of 10 "
              "steps, so they end up to a chunk past t_end (the t column); the script now stops "
              "at the first step that reaches t_end (`jsph.runner.advance_until`).", ""]
    with open(os.path.join(HERE, "RESULTS.md"), "w") as fh:
        fh.write("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    sys.exit(main())
