"""Table 1 (V sweep, WHM) as one vmap-batched computation: ``jsph sweep sdd --param V=...``.

All members advance with one common eq-18 time step (the smallest of the batch; with
viscous_dt = fluid V enters the step only through the CFL limit, so the fastest-moving member
sets it: 280 common steps against 276 for the V = 100 run alone), and the result
is one HDF5 file with a batch axis (runs/table1_sweep_res<R>/sweep.h5). This script runs the CLI
command, then reads y and u_y at t = 30 of every member and compares them with the paper's Table 1
(d/dp = 18) and with the separate single runs of run.py where they exist.

Usage: python experiments/sdd/table1_sweep.py [--res 6] [--values 1,3,10,30,100,300,1000]
       [--scheme midpoint|paper]
       python experiments/sdd/table1_sweep.py --analyse-only
float64, CPU. Writes results/table1_sweep_res<R><tag>.csv and .json (tag '' for the paper's
scheme, '_midpoint' for the default ``Numerics()``).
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
RES = os.path.join(HERE, "results")
RUNS = os.path.join(HERE, "runs")
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.dirname(os.path.dirname(HERE)))
from run import TABLE1  # noqa: E402  (paper Table 1, t = 30, d/dp = 18, via PARAMETERS.md)

from jsph.config import SCHEMES, scheme_tag  # noqa: E402

DROP = 16.0 - 0.5  # the height the disc centre can fall (start y = 16, radius 0.5), as plot.py


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--res", type=float, default=6.0)
    p.add_argument("--values", default="1,3,10,30,100,300,1000")
    p.add_argument("--analyse-only", action="store_true")
    p.add_argument("--scheme", default="midpoint", choices=SCHEMES,
                   help="midpoint: the default Numerics; paper: jsph.config.paper_numerics")
    a = p.parse_args(argv)
    tag = scheme_tag(a.scheme)
    out = os.path.join(RUNS, f"table1_sweep_res{a.res:g}{tag}")
    cmd = [sys.executable, "-m", "jsph", "sweep", "sdd", "--param", f"V={a.values}",
           "--set", f"resolution={a.res:g}", "--t-end", "30", "--out", out, "--quiet",
           "--precision", "float64"]
    if a.scheme == "paper":
        cmd += ["--set", "scheme=paper"]
    wall = -1.0
    if not a.analyse_only:
        print(" ".join(cmd), flush=True)
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True)
        wall = time.perf_counter() - t0
    with h5py.File(os.path.join(out, "sweep.h5"), "r") as f:
        values = f["sweep/values"][()]
        t, y, v = f["bodies/t"][()], f["bodies/y"][..., 0], f["bodies/v"][..., 0]
        dt = f["series/dt"][()]
        n_member = json.loads(f.attrs["case"]).get("n_particles")
        status = str(f.attrs["status"])
    rows = []
    for b, V in enumerate(values):
        ran = np.concatenate([[True], dt[b, 1:] > 0])
        tb, yb, vb = t[b][ran], y[b][ran], v[b][ran]
        y30, u30 = float(np.interp(30.0, tb, yb)), float(np.interp(30.0, tb, vb))
        ref = TABLE1.get(("whm", int(V)) if float(V).is_integer() else None)
        single = os.path.join(RES, f"res{a.res:g}_whm_V{V:g}{tag}.json")
        single = json.load(open(single)) if os.path.exists(single) else None
        rows.append({
            "V": float(V), "steps": int(ran.sum() - 1), "y30": y30, "uy30": u30,
            "y30_paper": ref[0] if ref else None, "uy30_paper": ref[1] if ref else None,
            "uy30_rel_error": (u30 - ref[1]) / abs(ref[1]) if ref else None,
            "y30_error_over_drop": (y30 - ref[0]) / DROP if ref else None,
            "uy30_single_run": single.get("uy30") if single else None,
        })
    prev = os.path.join(RES, f"table1_sweep_res{a.res:g}{tag}.json")
    if a.analyse_only and os.path.exists(prev):  # keep the wall time of the run that made it
        wall = json.load(open(prev)).get("wall_seconds", wall)
    info = {"case": "sdd", "resolution": a.res, "n_particles_per_member": n_member,
            "status": status,
            "command": " ".join(cmd[3:]).replace(RUNS, "experiments/sdd/runs"), "wall_seconds": wall, "members": rows,
            "common_dt": True, "precision": "float64", "device": "cpu (2 cores)",
            "scheme": a.scheme,
            "reference": "paper Table 1 (t = 30, d/dp = 18), ../shared/PARAMETERS.md"}
    os.makedirs(RES, exist_ok=True)
    with open(os.path.join(RES, f"table1_sweep_res{a.res:g}{tag}.json"), "w") as fh:
        json.dump(info, fh, indent=2)
    keys = ["V", "steps", "y30", "y30_paper", "uy30", "uy30_paper", "uy30_rel_error"]
    with open(os.path.join(RES, f"table1_sweep_res{a.res:g}{tag}.csv"), "w") as fh:
        fh.write(",".join(keys) + "\n")
        for r in rows:
            fh.write(",".join("" if r[k] is None else f"{r[k]:.6g}" for k in keys) + "\n")
    print(json.dumps(info, indent=2))


if __name__ == "__main__":
    sys.exit(main())
