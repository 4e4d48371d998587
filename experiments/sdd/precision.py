"""SDD in float32 against float64 (issue 15): u_y(30), y(30) and CG iterations per step at the
same settings, each precision in its own process (``jsph run sdd --precision ...``).

Usage: python experiments/sdd/precision.py [--res 8] [--resume]
Writes results/res<R>_precision.json; the runs go to runs/precision_res<R>_<precision>/.
Iterations are counted with ``count_cg=true`` (a replica solve, so both runs pay it alike).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def run(res, precision, resume):
    out = os.path.join(HERE, "runs", f"precision_res{res:g}_{precision}")
    cmd = [sys.executable, "-m", "jsph", "run", "sdd", "--set", f"resolution={res:g}",
           "--set", "count_cg=true", "--precision", precision, "--out", out, "--quiet"]
    t0 = time.perf_counter()
    subprocess.run(cmd + (["--resume"] if resume else []), check=True)
    wall = time.perf_counter() - t0
    with h5py.File(os.path.join(out, "output.h5"), "r") as f:
        t, y, v = f["bodies/t"][()], f["bodies/y"][()][:, 0], f["bodies/v"][()][:, 0]
        its, resid = f["series/cg_iterations"][()], f["series/cg_residual"][()]
        n = int(f["frames/position"].shape[1])
    return {"precision": precision, "n_particles": n, "steps": int(len(its)),
            "y30": float(np.interp(30.0, t, y)), "uy30": float(np.interp(30.0, t, v)),
            "cg_iterations_mean": float(np.mean(its)), "cg_iterations_max": int(np.max(its)),
            "cg_residual_max": float(np.max(resid)), "wall_seconds_this_invocation": wall,
            "command": " ".join(cmd[1:])}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--res", type=float, default=8.0)
    ap.add_argument("--resume", action="store_true")
    a = ap.parse_args()
    rows = {p: run(a.res, p, a.resume) for p in ("float64", "float32")}
    f64, f32 = rows["float64"], rows["float32"]
    out = {"resolution_d_over_dp": a.res, "runs": rows, "device": "cpu (2 cores)",
           "uy30_float32_vs_float64": (f32["uy30"] - f64["uy30"]) / abs(f64["uy30"]),
           "y30_float32_vs_float64": (f32["y30"] - f64["y30"]) / abs(f64["y30"]),
           "cg_iterations_ratio": f32["cg_iterations_mean"] / f64["cg_iterations_mean"]}
    os.makedirs(os.path.join(HERE, "results"), exist_ok=True)
    with open(os.path.join(HERE, "results", f"res{a.res:g}_precision.json"), "w") as fh:
        json.dump(out, fh, indent=1)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
