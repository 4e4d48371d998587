"""Cost of a reverse-mode gradient through the checkpointed rollout, against the forward run.

Case: the SDD builder (``jsph.cases.sdd.build``) shrunk so 1000 steps finish in minutes on 2 CPU
cores: a 3 x 4 box at d/dp = 6 (828 particles), disc released at (1.5, 2.5), D = 1.25, V = 100,
and Re_p = 2 instead of 39.1, so the viscous limit of eq (18) keeps dt near 0.0064 and the disc
settles only ~0.15 d in 1000 steps (t ~ 6.4): it stays clear of the walls and every step is an
ordinary one. Float64.

Three modes, each in its own subprocess (so their memory peaks do not mix):

* ``forward``: ``jax.jit`` of the plain rollout (``trajectory_fn(..., checkpoint=False)``, what
  a forward run costs) returning loss(V) = final height y of the disc after ``--steps`` steps
  and the per-step diagnostics (a few scalars per step);
* ``gradient``: ``jax.jit(jax.grad(loss))``, reverse mode w.r.t. the viscosity ratio V through
  the checkpointed ``lax.scan`` (two-level sqrt(n) segments, each step rematerialised in the
  backward pass, the CG solves implicitly differentiated), with the default light carries (the
  neighbour index array is rebuilt on replay instead of stored);
* ``gradient_full``: the same with ``light_carry=False`` (full carries stored), and
  ``gradient_segments`` with ``light_carry="segments"`` (light segment carries, full step
  carries), for comparison.

For each mode: compile time (``lower(...).compile()``), the run time of one call of the compiled
function (``block_until_ready``; one call of 1000 steps is long enough that dispatch is noise;
``--repeats`` for more), and memory two ways: the peak resident set size from
``resource.getrusage(RUSAGE_SELF).ru_maxrss`` after the run minus its value after compiling
(growth of the peak caused by running; 0 would mean the run stayed below the compile peak), and
XLA's ``compiled.memory_analysis()`` (argument, output, temporary and generated-code bytes; the
temporaries hold what the backward pass keeps: about 2 sqrt(steps) carries).

Usage:
  python benchmarks/bench_grad.py                        # 1000 steps, writes results JSON
  python benchmarks/bench_grad.py --steps 50 --no-save   # quick smoke run
Writes benchmarks/results/grad_<machine>_float64.json and prints a table.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
CASE = dict(resolution=6.0, width=3.0, height=4.0, x0=1.5, y0=2.5, re=2.0)
V0 = 100.0


def worker(args):
    """One mode in this process: compile, measure, print one JSON line."""
    import resource
    import warnings

    # jax-md's neighbour-list allocation triggers a JAX FutureWarning (int64 -> int32 scatter)
    warnings.filterwarnings("ignore", message="scatter inputs have incompatible types")
    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    import numpy as np

    from jsph.calibrate import set_param, trajectory_fn
    from jsph.cases import sdd
    from jsph.config import Numerics

    def rss_peak_mib():
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB

    case = sdd.build(**CASE)
    _, nbrs, traj = trajectory_fn(case, Numerics(), args.steps,
                                  checkpoint=args.mode != "forward",
                                  light_carry={"gradient_full": False,
                                               "gradient_segments": "segments"}.get(args.mode,
                                                                                    True))

    def run(v):
        (s, _), d = traj(set_param(case.params, "viscosity_ratio", v), nbrs)
        return s.body_x[0, 1], d  # the per-step diagnostics are a few scalars per step

    def loss(v):
        return run(v)[0]

    fn = run if args.mode == "forward" else jax.grad(loss)
    v0 = jnp.asarray(V0)
    load_start = os.getloadavg()  # other work on the machine inflates the times: recorded
    rss_start = rss_peak_mib()
    t0 = time.perf_counter()
    compiled = jax.jit(fn).lower(v0).compile()
    compile_s = time.perf_counter() - t0
    rss_compiled = rss_peak_mib()
    runs = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        out = jax.block_until_ready(compiled(v0))
        runs.append(time.perf_counter() - t0)
    rss_run = rss_peak_mib()
    ma = compiled.memory_analysis()
    mem = {}
    for k in ("argument_size_in_bytes", "output_size_in_bytes", "alias_size_in_bytes",
              "temp_size_in_bytes", "generated_code_size_in_bytes"):
        if ma is not None and hasattr(ma, k):
            mem[k] = int(getattr(ma, k))
    traj_info = {}
    if args.mode == "forward":  # the trajectory, for the record
        out, d = jax.device_get(out)
        traj_info = dict(
            dt_min=float(d.dt.min()), dt_max=float(d.dt.max()), t_final=float(d.t[-1]),
            y_initial=CASE["y0"], y_final=float(d.body_x[-1, 0, 1]),
            overflow=bool(d.overflow.any()), all_finite=bool(d.finite.all()))
    from jsph.provenance import git_info, machine_info

    print("RESULT " + json.dumps(dict(
        mode=args.mode, steps=args.steps, n_particles=case.n, value=float(out),
        finite=bool(np.isfinite(float(out))), compile_s=compile_s, run_s=min(runs), runs_s=runs,
        rss_peak_start_mib=rss_start, rss_peak_after_compile_mib=rss_compiled,
        rss_peak_after_run_mib=rss_run, rss_run_growth_mib=rss_run - rss_compiled,
        memory_analysis=mem, **traj_info, load_average_start=load_start,
        load_average_end=os.getloadavg(),
        git=git_info(os.path.dirname(HERE)), machine=machine_info())), flush=True)


def _variant(r, f, tf):
    """Time and memory of one gradient variant against the forward run ``f``."""
    t = r["memory_analysis"].get("temp_size_in_bytes")
    return dict(gradient_s=r["run_s"], time_ratio=r["run_s"] / f["run_s"], gradient_temp_bytes=t,
                temp_ratio=(t / tf) if tf and t else None,
                gradient_rss_peak_mib=r["rss_peak_after_run_mib"], value=r["value"])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--machine", default="cpu2core", help="name in the output file")
    ap.add_argument("--out-dir", default=os.path.join(HERE, "results"))
    ap.add_argument("--no-save", action="store_true")
    ap.add_argument("--worker", choices=("forward", "gradient", "gradient_full", "gradient_segments"),
                    dest="mode", default=None)
    args = ap.parse_args(argv)
    if args.mode:
        worker(args)
        return 0
    results = {}
    for mode in ("forward", "gradient", "gradient_full", "gradient_segments"):
        t0 = time.perf_counter()
        p = subprocess.run([sys.executable, os.path.abspath(__file__), "--worker", mode,
                            "--steps", str(args.steps), "--repeats", str(args.repeats)],
                           capture_output=True, text=True)
        if p.returncode:
            sys.stderr.write(p.stderr[-4000:])
            raise SystemExit(f"{mode} worker failed ({p.returncode})")
        line = [x for x in p.stdout.splitlines() if x.startswith("RESULT ")][-1]
        results[mode] = json.loads(line[len("RESULT "):])
        print(f"{mode}: done in {time.perf_counter() - t0:.1f} s", flush=True)
    f, g, gf = results["forward"], results["gradient"], results["gradient_full"]
    mf, mg = f["memory_analysis"], g["memory_analysis"]
    tf, tg = mf.get("temp_size_in_bytes"), mg.get("temp_size_in_bytes")
    summary = dict(
        generated=time.strftime("%Y-%m-%d %H:%M:%S"), machine_name=args.machine,
        jax=f["machine"]["jax"], jaxlib=f["machine"]["jaxlib"], precision="float64",
        case="sdd builder, " + ", ".join(f"{k}={v}" for k, v in CASE.items()) + f", V={V0}",
        n_particles=f["n_particles"], steps=args.steps,
        loss="final height y of the disc; gradient d y / d V (reverse mode, checkpointed scan, "
             "light carries); forward = plain scan",
        forward_s=f["run_s"], gradient_s=g["run_s"], time_ratio=g["run_s"] / f["run_s"],
        load_average_1min=[f["load_average_start"][0], g["load_average_end"][0]],
        forward_compile_s=f["compile_s"], gradient_compile_s=g["compile_s"],
        forward_rss_growth_mib=f["rss_run_growth_mib"],
        gradient_rss_growth_mib=g["rss_run_growth_mib"],
        rss_growth_ratio=(g["rss_run_growth_mib"] / f["rss_run_growth_mib"]
                          if f["rss_run_growth_mib"] > 0 else None),
        forward_rss_peak_mib=f["rss_peak_after_run_mib"],
        gradient_rss_peak_mib=g["rss_peak_after_run_mib"],
        forward_temp_bytes=tf, gradient_temp_bytes=tg,
        temp_ratio=(tg / tf) if tf else None,
        full_carry=_variant(results["gradient_full"], f, tf),
        segments_light=_variant(results["gradient_segments"], f, tf),
        value_forward=f["value"], value_gradient=g["value"],
        trajectory={k: f[k] for k in ("dt_min", "dt_max", "t_final", "y_initial", "y_final",
                                      "overflow", "all_finite")},
        runs=results,
    )
    print(f"{'mode':10s} {'run s':>9s} {'compile s':>10s} {'RSS growth MiB':>15s} "
          f"{'RSS peak MiB':>13s} {'XLA temp MiB':>13s}")
    for name, r in results.items():
        temp = r["memory_analysis"].get("temp_size_in_bytes", float("nan")) / 2**20
        print(f"{name:10s} {r['run_s']:9.2f} {r['compile_s']:10.2f} "
              f"{r['rss_run_growth_mib']:15.1f} {r['rss_peak_after_run_mib']:13.1f} {temp:13.1f}")
    print(f"gradient / forward: time {summary['time_ratio']:.2f}, XLA temp "
          f"{summary['temp_ratio'] or float('nan'):.1f}, RSS growth "
          f"{summary['rss_growth_ratio'] or float('nan'):.1f}; n = {summary['n_particles']}, "
          f"{args.steps} steps, y: {f['y_initial']} -> {f['y_final']:.4f}, "
          f"dy/dV = {g['value']:.4g} (full carries: {gf['value']:.4g}, time "
          f"{summary['full_carry']['time_ratio']:.2f}, XLA temp "
          f"{summary['full_carry']['temp_ratio'] or float('nan'):.1f})")
    if not args.no_save:
        os.makedirs(args.out_dir, exist_ok=True)
        path = os.path.join(args.out_dir, f"grad_{args.machine}_float64.json")
        with open(path, "w") as fh:
            json.dump(summary, fh, indent=2)
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
