"""Side-by-side time-to-solution of jsph, jax-sph 0.1.0 and PySPH on plane Poiseuille start-up
(``--problem poiseuille``, the default), on the Taylor-Green vortex at Re = 100
(``--problem tgv``) and on the lid-driven cavity at Re = 100 (``--problem cavity``).

Runs each driver (run_jsph.py, run_jaxsph.py, run_pysph.py) in its own virtual environment, one
after the other (never concurrently), under ``nice -n 15``, for the chosen resolutions (particles
across H = 1), collects their JSON fragments and writes
benchmarks/results/peers_cpu2core.json (machine, package versions of every venv, precision, every
run record, ratios) and prints a table.

Ratios (``ratios`` in the JSON):
* ``same_resolution``: peer wall seconds / jsph wall seconds at the same resolution and end time,
  with both errors listed (the resolutions are matched, the errors are whatever came out);
* ``same_error``: peer wall seconds / the jsph wall seconds interpolated (log-log, piecewise
  linear in log error vs log time over the measured jsph runs) to the peer's error; null when the
  peer's error lies outside the jsph error range measured. ``ratios`` uses the explicit jsph
  runs (the paper's scheme); ``ratios_more`` the same against ``jsph implicit``
  (``viscous_time=implicit``, Crank-Nicolson viscous step, beyond the paper).

Usage:
  python benchmarks/peers/compare.py                       # resolutions 20,30,40, t_end 0.2
  python benchmarks/peers/compare.py --resolutions 20 --only jsph,scan --out /tmp/x.json
  python benchmarks/peers/compare.py --table-from benchmarks/results/peers_cpu2core.json
  python benchmarks/peers/compare.py --problem tgv        # resolutions 25,50, t_end 1
  python benchmarks/peers/compare.py --problem cavity     # resolutions 20,30, t_end 10
The error each run is matched on is ``error`` in its record where it has one (the cavity: the
largest centreline deviation from Ghia et al. 1982), else its ``l2``.
Set-up of the venvs: benchmarks/peers/setup_peers.sh.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
PEERS = os.environ.get("PEERS_DIR", "/work/peers")
VENVS = {
    "jsph": os.path.abspath(os.environ.get("JSPH_VENV", "/work/venv")),
    "jax-sph": os.path.join(PEERS, "venv-jaxsph"),
    "pysph": os.path.join(PEERS, "venv-pysph"),
}


def pysph_variants(omp_cap, serial=True, extra=(), suffix=""):
    """PySPH's TVF and SISPH schemes, serial (``serial``) and with 2 OpenMP threads (those up to
    ``omp_cap``: None for every resolution, "omp_max" for --omp-max); ``extra`` arguments for
    run_pysph.py and a label ``suffix`` for variants of its settings."""
    omp = {"OMP_NUM_THREADS": "2"}
    out = []
    for name in ("tvf", "sisph"):
        args = ["--scheme", name, *extra]
        label = name.upper()
        if serial:
            out.append((f"pysph {label} serial{suffix}", "pysph", "run_pysph.py", args, {}, None))
    for name in ("tvf", "sisph"):
        args = ["--scheme", name, "--openmp", *extra]
        out.append((f"pysph {name.upper()} omp2{suffix}", "pysph", "run_pysph.py", args, omp,
                    omp_cap))
    return out


# (label, code, script, extra args, env, largest resolution run (None: all))
TGV_VARIANTS = [
    ("jsph", "jsph", "run_jsph.py", [], {}, None),  # default Numerics (midpoint scheme)
    ("jsph paper", "jsph", "run_jsph.py", ["--set", "time_scheme=paper"], {}, None),
    # jax-sph: cases/tgv.yaml as it stands (tvf 0), and with the transport velocity on
    # (tvf 1, as its validation/tgv2d.sh runs it)
    ("jax-sph (scan)", "jax-sph", "run_jaxsph.py", ["--loop", "scan"], {}, None),
    ("jax-sph TVF (python loop)", "jax-sph", "run_jaxsph.py", ["--loop", "python", "--tvf", "1"],
     {}, None),
    ("jax-sph TVF (scan)", "jax-sph", "run_jaxsph.py", ["--loop", "scan", "--tvf", "1"], {},
     None),
    *pysph_variants(None),
]
VARIANTS = [
    ("jsph", "jsph", "run_jsph.py", [], {}, None),
    # the paper's scheme (first-order step, explicit viscous predictor); "jsph" is the default
    # Numerics (midpoint scheme since 2026-12-17; the paper's scheme before, as in the 2026-12-16
    # table)
    ("jsph paper", "jsph", "run_jsph.py", ["--set", "time_scheme=paper"], {}, None),
    # beyond the paper: Crank-Nicolson viscous step, dt from the advective / force limits only
    ("jsph implicit", "jsph", "run_jsph.py",
     ["--set", "time_scheme=paper", "--set", "viscous_time=implicit"], {}, None),
    ("jax-sph (python loop)", "jax-sph", "run_jaxsph.py", ["--loop", "python"], {}, None),
    ("jax-sph (scan)", "jax-sph", "run_jaxsph.py", ["--loop", "scan"], {}, None),
    # PySPH with OpenMP (2 threads) on this shared, overloaded 2-core machine (load 6-7) was
    # 3-30x slower than serial and erratic (TVF R = 20: 4.9 s in one run, 42 s in the next;
    # serial 1.5-1.6 s), so the OpenMP variants run only up to --omp-max (default 20)
    *pysph_variants("omp_max"),
    # PySPH at jax-sph's time-step rule (viscous limit 0.25 h^2/nu instead of its example's
    # 0.125 h^2/nu; h = dx in both codes, so both step at 0.25 dx^2 here)
    *pysph_variants("omp_max", serial=False, extra=("--viscous-dt", "0.25"),
                    suffix=" jax-sph dt"),
]


# the lid-driven cavity: PySPH's example has the TVF and EDAC schemes; jax-sph's python-loop
# driver (its own pattern) is left out: 1.07x its scan driver's time at R = 20 in a first pass
CAVITY_VARIANTS = [
    ("jsph", "jsph", "run_jsph.py", [], {}, None),
    # first-order step of the paper, with the default (extrapolated-pressure) walls: the paper's
    # zero-gradient walls lose particles in this cavity (experiments/cavity/RESULTS.md)
    ("jsph paper", "jsph", "run_jsph.py", ["--set", "time_scheme=paper"], {}, None),
    ("jax-sph (scan)", "jax-sph", "run_jaxsph.py", ["--loop", "scan"], {}, None),
    ("pysph TVF serial", "pysph", "run_pysph.py", ["--scheme", "tvf"], {}, None),
    ("pysph EDAC serial", "pysph", "run_pysph.py", ["--scheme", "edac"], {}, None),
    ("pysph TVF omp2", "pysph", "run_pysph.py", ["--scheme", "tvf", "--openmp"],
     {"OMP_NUM_THREADS": "2"}, None),
    ("pysph EDAC omp2", "pysph", "run_pysph.py", ["--scheme", "edac", "--openmp"],
     {"OMP_NUM_THREADS": "2"}, None),
]
PROBLEM_DEFAULTS = {  # resolutions, extra jsph resolutions, t_end, output file
    "poiseuille": ("20,30,40", "10,14", 0.2, "peers_cpu2core.json"),
    "tgv": ("25,50", "10,12,16", 1.0, "peers_tgv_cpu2core.json"),
    "cavity": ("20,30", "12,16,40,50", 10.0, "peers_cavity_cpu2core.json"),
}
PROBLEM_VARIANTS = {"poiseuille": VARIANTS, "tgv": TGV_VARIANTS, "cavity": CAVITY_VARIANTS}


def err(rec):
    """The error a run is matched on: ``error`` (the cavity's Ghia deviation) or ``l2``. A failed
    run's message is under ``failure``, so ``error`` is always a number."""
    return rec["error"] if rec.get("error") is not None else rec["l2"]


def py(code):
    return os.path.join(VENVS[code], "bin", "python")


def freeze(code):
    try:
        out = subprocess.run([py(code), "-m", "pip", "freeze", "--all"], capture_output=True,
                             text=True, timeout=120).stdout
        return sorted(line for line in out.splitlines() if line and not line.startswith("#"))
    except Exception as e:  # noqa: BLE001
        return [f"error: {e}"]


def run_one(label, code, script, extra, env_extra, res, args, tmp):
    stem = label.replace(" ", "_").replace("(", "").replace(")", "")
    out = os.path.join(tmp, f"{stem}_{res}.json")
    cmd = ["nice", "-n", "15", py(code), os.path.join(HERE, script), "--resolution", str(res),
           "--length", str(args.length), "--t-end", str(args.t_end), "--out", out,
           "--problem", args.problem, *extra]
    env = dict(os.environ, **env_extra)
    env.pop("PYTHONPATH", None)
    print(f"--> {label} R={res}: {' '.join(cmd[3:])}", flush=True)
    t0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout, env=env,
                           cwd=HERE)
    except subprocess.TimeoutExpired:
        return dict(label=label, code=code, resolution=res, ok=False,
                    failure=f"timeout after {args.timeout} s")
    elapsed = time.perf_counter() - t0
    if p.returncode != 0 or not os.path.exists(out):
        tail = (p.stdout + p.stderr)[-3000:]
        print(tail, flush=True)
        return dict(label=label, code=code, resolution=res, ok=False, returncode=p.returncode,
                    failure=tail)
    with open(out) as f:
        rec = json.load(f)
    rec.update(label=label, ok=True, process_seconds=elapsed, command=" ".join(cmd))
    print(f"    {rec['wall_seconds']:.2f} s (+{rec['compile_seconds']:.1f} s compile), "
          f"{rec['steps']} steps, error {err(rec):.3e}, load {rec['load_before'][0]:.2f}"
          f"->{rec['load_after'][0]:.2f}", flush=True)
    return rec


def run_best(label, code, script, extra, env_extra, res, args, tmp):
    """``run_one`` repeated ``args.repeat`` times; the record of the fastest run (compile and
    timed part are taken from the same run), with every repetition's seconds listed."""
    recs = [run_one(label, code, script, extra, env_extra, res, args, tmp)
            for _ in range(max(1, args.repeat))]
    ok = [r for r in recs if r.get("ok")]
    if not ok:
        return recs[0]
    best = dict(min(ok, key=lambda r: r["wall_seconds"]))
    best.update(repeats=len(recs), repeats_ok=len(ok),
                wall_seconds_all=[r["wall_seconds"] for r in ok],
                compile_seconds_all=[r["compile_seconds"] for r in ok],
                compile_seconds_min=min(r["compile_seconds"] for r in ok))
    return best


def interp_time(jsph_runs, target):
    """jsph seconds at error ``target``: piecewise-linear in (log error, log seconds); None
    outside the measured range."""
    import math

    pts = sorted((err(r), r["wall_seconds"]) for r in jsph_runs)
    for (e0, t0), (e1, t1) in zip(pts, pts[1:], strict=False):
        if e0 <= target <= e1 and e1 > e0:
            w = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(t0) + w * (math.log(t1) - math.log(t0)))
    return None


BASELINES = ("jsph", "jsph implicit", "jsph paper")  # each peer is also rated against those run


def ratios(runs, base="jsph"):
    """Peer / jsph time ratios with the jsph runs labelled ``base`` as the baseline."""
    ok = [r for r in runs if r.get("ok")]
    jsph = {r["resolution"]: r for r in ok if r["label"] == base}
    out = dict(baseline=base, same_resolution=[], same_error=[])
    for r in ok:
        if r["code"] == "jsph":
            continue
        j = jsph.get(r["resolution"])
        if j:
            out["same_resolution"].append(dict(
                peer=r["label"], resolution=r["resolution"],
                peer_seconds=r["wall_seconds"], jsph_seconds=j["wall_seconds"],
                ratio=r["wall_seconds"] / j["wall_seconds"],
                peer_error=err(r), jsph_error=err(j),
                peer_particle_steps_per_second=r["particle_steps_per_second"],
                jsph_particle_steps_per_second=j["particle_steps_per_second"]))
        tj = interp_time(list(jsph.values()), err(r)) if len(jsph) >= 2 else None
        # conservative: the fastest measured baseline run whose error is at most the peer's (no
        # interpolation, so a non-monotone error curve cannot flatter the baseline)
        better = [j["wall_seconds"] for j in jsph.values() if err(j) <= err(r)]
        tb = min(better) if better else None
        out["same_error"].append(dict(
            peer=r["label"], resolution=r["resolution"], peer_error=err(r),
            peer_seconds=r["wall_seconds"], jsph_seconds_at_peer_error=tj,
            ratio=(r["wall_seconds"] / tj) if tj else None,
            jsph_seconds_fastest_at_most_peer_error=tb,
            ratio_conservative=(r["wall_seconds"] / tb) if tb else None))
    return out


def table(runs, rat, rat_more=()):
    """The run table (``vs jsph``: against the explicit jsph runs) and the same-error ratios
    against ``rat`` and each of ``rat_more`` (other baselines)."""
    hdr = (f"{'run':24s} {'R':>3s} {'N':>6s} {'steps':>6s} {'wall s':>8s} {'compile s':>9s} "
           f"{'t/wall s':>8s} {'pst/s':>9s} {'error':>9s} {'load1 b->a':>11s} {'vs jsph':>8s}"
           + (f" {'peak err':>9s}" if any("peak_error" in r for r in runs) else ""))
    lines = [hdr, "-" * len(hdr)]
    same = {(x["peer"], x["resolution"]): x["ratio"] for x in rat["same_resolution"]}
    for r in runs:
        if not r.get("ok"):
            lines.append(f"{r['label']:24s} {r['resolution']:3d}  FAILED: "
                         f"{str(r.get('failure', ''))[-80:]!r}")
            continue
        ratio = same.get((r["label"], r["resolution"]))
        lines.append(
            f"{r['label']:24s} {r['resolution']:3d} {r['n_particles']:6d} {r['steps']:6d} "
            f"{r['wall_seconds']:8.2f} {r['compile_seconds']:9.1f} "
            f"{r['sim_time_per_wall_second']:8.4f} {r['particle_steps_per_second']:9.3g} "
            f"{err(r):9.2e} {r['load_before'][0]:5.2f}->{r['load_after'][0]:<5.2f} "
            + (f"{ratio:8.2f}" if ratio else f"{'':8s}")
            + (f" {100 * r['peak_error']:+8.2f}%" if "peak_error" in r else ""))
    for rr in (rat, *rat_more):
        if not rr["same_error"]:
            continue
        base = rr.get("baseline", "jsph")
        lines.append("")
        lines.append(f"same-error ratio (peer s / {base} s interpolated to the peer's error):")
        for x in rr["same_error"]:
            cons = x.get("ratio_conservative")
            e = x.get("peer_error", x.get("peer_l2"))
            lines.append(f"  {x['peer']:24s} R={x['resolution']:3d} error {e:.2e}: "
                         + (f"{x['ratio']:.2f}" if x["ratio"] else f"outside {base}'s error range")
                         + (f"   (fastest {base} run with error <= the peer's: {cons:.2f})"
                            if cons else ""))
    return "\n".join(lines)


def save_partial(runs, out):
    """The run records so far, to ``out``.partial (removed once ``out`` is written), so that a
    failure after hours of runs loses nothing."""
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    with open(out + ".partial", "w") as f:
        json.dump(runs, f, indent=1)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--problem", choices=tuple(PROBLEM_DEFAULTS), default="poiseuille")
    ap.add_argument("--resolutions", default=None, help="default 20,30,40 (tgv: 25,50)")
    ap.add_argument("--length", type=float, default=1.0, help="channel length (poiseuille)")
    ap.add_argument("--t-end", type=float, default=None, help="default 0.2 (tgv: 1)")
    ap.add_argument("--jsph-extra", default=None,
                    help="extra (coarser) jsph-only resolutions, so that the same-error "
                    "interpolation brackets the peers' larger errors (default 10,14; tgv "
                    "10,12,16)")
    ap.add_argument("--omp-max", type=int, default=20,
                    help="largest resolution for the PySPH OpenMP variants (slow when loaded)")
    ap.add_argument("--only", default=None,
                    help="comma-separated label substrings to run, '=LABEL' for one label "
                    "exactly (default: all variants)")
    ap.add_argument("--timeout", type=int, default=330, help="seconds per single run")
    ap.add_argument("--repeat", type=int, default=1,
                    help="runs per configuration; the table keeps the fastest (minimum) run")
    ap.add_argument("--out", default=None,
                    help="default benchmarks/results/peers_cpu2core.json (tgv: "
                    "peers_tgv_cpu2core.json)")
    ap.add_argument("--table-from", default=None, metavar="JSON",
                    help="only reprint the table of an existing result file")
    ap.add_argument("--recompute-ratios", action="store_true",
                    help="with --table-from: recompute the ratios from its runs and save them")
    args = ap.parse_args(argv)
    if args.table_from:
        with open(args.table_from) as f:
            d = json.load(f)
        if args.recompute_ratios:  # ratios from the stored runs with this version's rules
            d["ratios"] = ratios(d["runs"])
            d["ratios_more"] = [ratios(d["runs"], b) for b in BASELINES[1:]
                                if any(r["label"] == b for r in d["runs"])]
            with open(args.table_from, "w") as f:
                json.dump(d, f, indent=2)
        print(table(d["runs"], d["ratios"], d.get("ratios_more", ())))
        return
    d_res, d_extra, d_t, d_out = PROBLEM_DEFAULTS[args.problem]
    args.resolutions = args.resolutions or d_res
    args.jsph_extra = args.jsph_extra if args.jsph_extra is not None else d_extra
    args.t_end = args.t_end if args.t_end is not None else d_t
    args.out = args.out or os.path.join(REPO, "benchmarks", "results", d_out)
    resolutions = [int(x) for x in args.resolutions.split(",") if x.strip()]
    variants = PROBLEM_VARIANTS[args.problem]
    if args.only:
        keys = [k.strip() for k in args.only.split(",")]
        variants = [v for v in variants
                    if any(v[0] == k[1:] if k.startswith("=") else k in v[0] for k in keys)]

    started = datetime.datetime.now(datetime.timezone.utc).isoformat()
    load_start = list(os.getloadavg())
    t_all = time.perf_counter()
    runs = []
    with tempfile.TemporaryDirectory(prefix="peers_") as tmp:
        extra_j = [int(x) for x in args.jsph_extra.split(",") if x.strip()]
        for res in extra_j:
            for label, code, script, extra, env, _cap in variants:
                if code == "jsph":
                    runs.append(run_best(label, code, script, extra, env, res, args, tmp))
                    save_partial(runs, args.out)
        for res in resolutions:
            for label, code, script, extra, env, cap in variants:
                if cap is not None and res > (cap if isinstance(cap, int) else getattr(args, cap)):
                    continue
                runs.append(run_best(label, code, script, extra, env, res, args, tmp))
                save_partial(runs, args.out)
    rat = ratios(runs)
    rat_more = [ratios(runs, b) for b in BASELINES[1:]
                if any(r["label"] == b for r in runs)]
    git = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True,
                         text=True).stdout.strip()
    if args.problem == "cavity":
        description = (
            f"Lid-driven cavity, unit square, walls on all sides, lid u = 1 from rest, Re = 100, "
            f"compared at t = {args.t_end} (each run's own final time) with Ghia, Ghia & Shin, "
            "J. Comput. Phys. 48 (1982) 387, Tables I-II: error = the largest |u - u_Ghia| on "
            "x = 0.5 and |v - v_Ghia| on y = 0.5 over the interior table points, in lid speeds, "
            "sampled by one quintic Shepard average (h = 1.33 dx) over fluid and wall particles "
            "(walls carrying 2 u_wall - u~, Adami et al. 2012) for every code "
            "(_common.cavity_errors).")
    elif args.problem == "tgv":
        description = (
            f"Taylor-Green vortex, unit periodic box, Re = 100, lattice start, compared at "
            f"t = {args.t_end} (each run's own final time) against the exact field "
            "(jsph.analytic.taylor_green_velocity); L2 = sqrt(sum |u - u_exact|^2 / "
            "sum |u_exact|^2) over all particles, peak_error = max|u| / exp(-8 pi^2 t/Re) - 1.")
    else:
        description = (
            "Poiseuille start-up, H = 1, nu = 1, F = 8 (Re = 1), periodic length "
            f"{args.length}, compared at t = {args.t_end} against "
            "jsph.analytic.poiseuille_startup; L2 = sqrt(mean over fluid particles of "
            "(u_x - u_exact(y))^2) / max_y u_exact.")
    result = dict(
        problem=args.problem, description=description,
        started_utc=started, total_seconds=time.perf_counter() - t_all,
        load_average_start=load_start, load_average_end=list(os.getloadavg()),
        note="every run niced (nice -n 15), one after the other; load "
        "averages before/after each timed run are in each record",
        machine=dict(platform=platform.platform(), machine=platform.machine(),
                     cpu_count=os.cpu_count(), python=sys.version.split()[0]),
        precision="float64 in all three codes (jax_enable_x64 in the JAX codes; PySPH double)",
        repo_commit=git, resolutions=resolutions, jsph_extra_resolutions=args.jsph_extra,
        pysph_openmp_max_resolution=args.omp_max, t_end=args.t_end, length=args.length,
        repeat=args.repeat,
        venvs={k: dict(path=v, pip_freeze=freeze(k)) for k, v in VENVS.items()},
        runs=runs, ratios=rat, ratios_more=rat_more)
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    with open(args.out, "w") as f:
        json.dump(result, f, indent=2)
    if os.path.exists(args.out + ".partial"):
        os.remove(args.out + ".partial")
    print()
    print(table(runs, rat, rat_more))
    print(f"\nwrote {args.out}  (total {result['total_seconds']:.0f} s)")


if __name__ == "__main__":
    main()
