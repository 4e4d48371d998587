"""Growth of the cost per step with the particle count, from bench_core results.

Reads every ``benchmarks/results/core_<machine>*.json`` (the main file and the extra-size files
such as ``core_cpu2core_200k.json``), pools the rows per precision, and fits by least squares in
log-log: seconds per step = a N^p (the growth exponent p; 1 is linear) and CG iterations per step
= b N^q. Prints a table and writes ``benchmarks/results/growth_<machine>.json``.

Usage: python benchmarks/fit_growth.py [--machine cpu2core]
"""

from __future__ import annotations

import argparse
import glob
import json
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def fit(n, y):
    """Exponent and prefactor of y = a n^p (least squares on logs)."""
    p, log_a = np.polyfit(np.log(n), np.log(y), 1)
    return float(p), float(np.exp(log_a))


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--machine", default="cpu2core")
    a = ap.parse_args(argv)
    files = sorted(f for f in glob.glob(os.path.join(HERE, "results", f"core_{a.machine}*.json"))
                   if not f.endswith("_quick.json"))
    rows = {}
    for path in files:
        doc = json.load(open(path))
        for prec, block in doc["precisions"].items():
            for r in block["results"]:
                rows.setdefault(prec, {})[r["n_particles"]] = {
                    "n_particles": r["n_particles"], "seconds_per_step": r["seconds_per_step"],
                    "particle_steps_per_second": r["particle_steps_per_second"],
                    "cg_iterations_mean": r["cg_iterations_mean"],
                    "source": os.path.basename(path)}
    out = {"machine": a.machine, "files": [os.path.basename(f) for f in files], "precisions": {}}
    for prec, by_n in sorted(rows.items()):
        rs = [by_n[k] for k in sorted(by_n)]
        n = np.array([r["n_particles"] for r in rs], float)
        s = np.array([r["seconds_per_step"] for r in rs])
        k = np.array([r["cg_iterations_mean"] for r in rs])
        p, pa = fit(n, s)
        q, qa = fit(n, k)
        out["precisions"][prec] = {"rows": rs, "step_time_exponent": p, "step_time_prefactor": pa,
                                   "cg_iterations_exponent": q, "n_min": int(n.min()),
                                   "n_max": int(n.max())}
        print(f"{prec}: N {int(n.min())}..{int(n.max())}: seconds/step ~ N^{p:.3f}, "
              f"CG iterations ~ N^{q:.3f}")
        for r in rs:
            print(f"   N = {r['n_particles']:7d}  {1e3 * r['seconds_per_step']:9.1f} ms/step  "
                  f"{r['particle_steps_per_second']:9.0f} particle-steps/s  "
                  f"CG {r['cg_iterations_mean']:6.1f}  ({r['source']})")
    path = os.path.join(HERE, "results", f"growth_{a.machine}.json")
    with open(path, "w") as fh:
        json.dump(out, fh, indent=2)
    print("wrote", path)


if __name__ == "__main__":
    sys.exit(main())
