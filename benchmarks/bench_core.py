"""Throughput and cost split of the single-phase ISPH step on periodic Poiseuille channels.

Each precision runs in its own subprocess (``jax_enable_x64`` must be fixed before JAX starts).
For every size (target particle count; the channel height is 1 with ``--resolution`` particles
across it, and the periodic length is chosen to reach the count; the flow starts from the steady
profile u = 4 y (1 - y), ``--start developed``, so particles move as in a developed flow) it
measures:

* throughput: particle-steps per second of
  ``jax.jit(make_rollout(stepper, chunk, checkpoint=False))``
  timed over several chunks after a warm-up chunk (compile excluded; each chunk is
  ``jax.block_until_ready``-ed; the median chunk is reported);
* CG iterations per step: the real step, run by a second stepper made with
  ``Numerics(count_cg=True)`` for ``--cg-steps`` steps from the state left by the throughput runs
  (``Diagnostics.cg_iterations``: the iterations of that step's pressure solve from its warm start,
  counted by ``jsph.ppe.count_cg_iterations``). This rollout is separate and not timed; the timed
  stepper has ``count_cg=False``;
* time split: separately jitted functions on that state and its pairs - neighbours
  (``nbrs.update`` without and with a forced rebuild - the reference positions are shifted by
  dp so jax-md must rebuild - and ``stepper.geometry``), operators
  (``number_density``, ``correction_tensor`` + ``invert_2x2``, ``vector_laplacian``,
  ``divergence``, ``gradient``) and the pressure solve. For the last, a PPE system is assembled
  from the operator outputs with ``ppe_weights``/``ppe_rhs`` (density ``state.rho``, right-hand
  side from div u^n); its values are not the step's, so ``solve_pressure`` is timed on it from zero
  and divided by its own CG count to give seconds per iteration, and the per-step pressure cost is
  that times the step's mean CG count. A per-step estimate weights each piece by how often the
  step calls it (2 neighbour updates and geometries, 2 divergences, 1 of the others; a forced
  neighbour rebuild u_max dt / (skin / 2) times per step); separately jitted pieces lose XLA
  fusion and add dispatch, so the estimate need not add up to the measured step time (the
  remainder is reported as ``other``).

Usage:
  python benchmarks/bench_core.py                 # sizes 5k,20k,80k; float32 and float64
  python benchmarks/bench_core.py --quick         # small sizes, few repeats (smoke test)
  python benchmarks/bench_core.py --sizes 5k,20k --precisions float64 --machine mybox
Writes benchmarks/results/core_<machine>[_quick].json and prints a table.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import socket
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
FULL = dict(sizes="5k,20k,80k", chunk_steps=10, chunks=5, cg_steps=10, reps=5)
QUICK = dict(sizes="1k", chunk_steps=5, chunks=2, cg_steps=2, reps=2)


def parse_sizes(text):
    out = []
    for s in text.split(","):
        s = s.strip().lower()
        if not s:
            continue
        mult = 1000 if s.endswith("k") else 1
        out.append(int(float(s.rstrip("k")) * mult))
    return out


# ----------------------------------------------------------------------------------------------
# worker (one precision)
# ----------------------------------------------------------------------------------------------


def worker(args):
    import warnings

    # jax-md's neighbour-list allocation triggers a JAX FutureWarning about an int64 -> int32
    # scatter (jax_md/partition.py, prune_neighbor_list_sparse); harmless today, noisy here
    warnings.filterwarnings("ignore", message="scatter inputs have incompatible types")
    import jax

    jax.config.update("jax_enable_x64", args.precision == "float64")
    import jax.numpy as jnp
    import numpy as np

    from jsph import operators, ppe
    from jsph.cases.box import build_box
    from jsph.cases.channels import poiseuille
    from jsph.config import Numerics
    from jsph.phases import FLUID, WALL
    from jsph.provenance import git_info, machine_info
    from jsph.step import make_rollout, make_stepper

    def block(x):
        return jax.block_until_ready(x)

    def timeit(fn, *a, reps):
        """Median and min seconds of ``fn(*a)`` over reps calls, and its output."""
        out = block(fn(*a))  # compile + warm
        ts = []
        for _ in range(reps):
            t0 = time.perf_counter()
            block(fn(*a))
            ts.append(time.perf_counter() - t0)
        return dict(median=float(np.median(ts)), min=float(np.min(ts))), out

    numerics = Numerics() if args.cg_tol is None else Numerics(cg_tol=args.cg_tol)
    results = []
    for target in parse_sizes(args.sizes):
        res = args.resolution
        rows = res + 2 * 4  # fluid rows + 4 wall layers top and bottom (h_factor 1.33)
        nx = max(int(round(target / rows)), 8)
        length = nx / res
        if args.start == "developed":
            # the same channel as jsph.cases.channels.poiseuille, started from the steady profile
            # u = 4 y (1 - y) so that particle motion and neighbour rebuilds are representative
            case = build_box(
                "poiseuille", length, 1.0, 1.0 / res, 1.0,
                sides={"left": "periodic", "right": "periodic", "bottom": "wall", "top": "wall"},
                body_force=(8.0, 0.0), t_end=1.0, numerics=numerics,
                initial_velocity=lambda q: np.stack(
                    [4.0 * q[:, 1] * (1.0 - q[:, 1]), np.zeros(len(q))], axis=-1),
            )
        else:
            case = poiseuille(re=1.0, resolution=res, length=length, numerics=numerics)
        assert case.n_bodies == 0
        st = make_stepper(case, numerics)
        params = case.params
        s0 = st.init(params)
        n, dp = case.n, case.dp
        active = jnp.asarray(case.kind != WALL)  # the PPE unknowns
        print(f"[{args.precision}] size {target}: N = {n} (res {res}, length {length:g})",
              flush=True)

        # --- throughput -----------------------------------------------------------------------
        roll = jax.jit(make_rollout(st, args.chunk_steps, checkpoint=False))
        extra = 0
        for _ in range(4):
            nbrs0 = nbrs = st.allocate(s0, extra_capacity=extra)
            t0 = time.perf_counter()
            compiled = roll.lower(s0, nbrs, params).compile()
            t_compile = time.perf_counter() - t0
            (s, nbrs), d = compiled(s0, nbrs, params)  # warm-up chunk (starts the flow)
            block(s)
            ovf = bool(np.any(np.asarray(d.overflow)))
            chunk_times, cg_res, dts = [], [], []
            for _ in range(args.chunks):
                t0 = time.perf_counter()
                (s, nbrs), d = compiled(s, nbrs, params)
                block(s)
                chunk_times.append(time.perf_counter() - t0)
                ovf |= bool(np.any(np.asarray(d.overflow)))
                cg_res.append(np.asarray(d.cg_residual))
                dts.append(np.asarray(d.dt))
            if not ovf:
                break
            extra = 8 if extra == 0 else 2 * extra
            print(f"  neighbour overflow; extra_capacity={extra}", flush=True)
        else:
            raise RuntimeError("neighbour list keeps overflowing")
        finite = bool(np.all(np.isfinite(np.asarray(s.u))))
        t_chunk = float(np.median(chunk_times))
        capacity = int(nbrs.idx.shape[1])

        # --- CG iterations of the real step: a separate, untimed rollout of a stepper that also
        # counts them (Numerics.count_cg; the timed stepper above does not, so it is not slowed)
        counting = make_stepper(case, dataclasses.replace(numerics, count_cg=True))
        (_, _), dc = jax.jit(make_rollout(counting, args.cg_steps, checkpoint=False))(
            s, nbrs, params)
        k_step = np.asarray(dc.cg_iterations).tolist()
        if min(k_step) < 0 or bool(np.any(np.asarray(dc.overflow))):
            raise RuntimeError(f"CG counting rollout failed (iterations {k_step}, overflow "
                               f"{np.asarray(dc.overflow).tolist()})")

        # --- component timings on the state s -------------------------------------------------
        # Each piece is jitted alone on s (positions at time level n) and the pair list the step
        # builds there; the outputs feed the next pieces, and a PPE system is assembled from
        # them with the public ppe functions (density s.rho, rhs from div u^n, dt of the step).
        # Its values differ from the step's system, so solve_pressure is timed on it from zero
        # and turned into seconds per CG iteration (with its iteration count), which times the
        # step's mean iteration count above gives the per-step pressure-solve estimate.
        reps = args.reps
        times = {}

        def timed(name, fn, *a):
            times[name], out = timeit(fn, *a, reps=reps)
            return out

        # the neighbour list sees r + offset (walled directions padded; see make_stepper): the
        # offset is read off the list allocated at s0, whose reference positions are s0.r + offset
        offset = nbrs0.reference_position[0] - s0.r[0]
        forced = dataclasses.replace(nbrs, reference_position=nbrs.reference_position + dp)
        f_update = jax.jit(lambda r, nb: nb.update(r + offset))
        # sanity: the forced list really rebuilds
        assert bool(jnp.all(f_update(s.r, forced).reference_position == s.r + offset))
        f_nbr = jax.jit(lambda r, nb: st.geometry(r, nb.update(r + offset)))
        timed("nbr_update_check", f_update, s.r, nbrs)
        timed("nbr_update_rebuild", f_update, s.r, forced)
        pairs = timed("pair_geometry", jax.jit(st.geometry), s.r, nbrs)
        timed("nbr_update_plus_geometry", f_nbr, s.r, nbrs)
        timed("nbr_rebuild_plus_geometry", f_nbr, s.r, forced)
        psi = timed("number_density", jax.jit(lambda p: operators.number_density(p, n, st.h)),
                    pairs)
        def correction(p, psi):
            a = operators.correction_tensor(p, psi)
            return a, operators.invert_2x2(a)

        a, a_inv = timed("correction_tensor_and_inverse", jax.jit(correction), pairs, psi)
        timed("vector_laplacian", jax.jit(operators.vector_laplacian), pairs, s.u, s.mu, psi, a)
        div = timed("divergence", jax.jit(operators.divergence), pairs, s.u, psi, a_inv)
        timed("gradient", jax.jit(lambda p, f, psi, ai: operators.gradient(
            p, f, psi, ai, pair_weight=active[p.j])), pairs, s.p, psi, a_inv)
        w = ppe.ppe_weights(pairs, psi, s.rho, active)
        b = ppe.ppe_rhs(div, dc.dt[0], psi, a, active)
        tol, maxiter = numerics.cg_tol, numerics.cg_maxiter
        # assembly of the row-layout matrix (once per step) included; the pairs are an argument
        # (closed over, XLA would embed them as constants, slower than in the step)
        timed("solve_pressure", jax.jit(lambda pr, w, b, p0: ppe.solve_pressure(
            ppe.assemble_ppe(pr, w, active), b, p0, tol, maxiter)), pairs, w, b,
            jnp.zeros_like(s.p))
        k_sys = int(ppe.count_cg_iterations(ppe.assemble_ppe(pairs, w, active), b,
                                            jnp.zeros_like(s.p), tol, maxiter))
        timed("step_single_jit", jax.jit(st.step), (s, nbrs), params)

        med = {k: v["median"] for k, v in times.items()}
        step_t = t_chunk / args.chunk_steps
        # jax-md rebuilds when some particle moved skin/2 from the reference positions; the
        # fastest particle moves u_max dt per step, so about u_max dt / (skin / 2) rebuilds per
        # step (a few steps rarely contain one, so this estimate is used for the split)
        dt = float(np.mean(np.concatenate(dts)))
        u_max = float(jnp.max(jnp.where(active, jnp.linalg.norm(s.u, axis=-1), 0.0)))
        rebuild_per_step = min(2.0, u_max * dt / (0.5 * numerics.skin * dp))
        nbr_est = (2 * med["pair_geometry"] + (2 - rebuild_per_step) * med["nbr_update_check"]
                   + rebuild_per_step * med["nbr_update_rebuild"])
        ops_est = (med["number_density"] + med["correction_tensor_and_inverse"]
                   + med["vector_laplacian"] + 2 * med["divergence"] + med["gradient"])
        per_iteration = med["solve_pressure"] / max(k_sys, 1)
        ppe_est = per_iteration * float(np.mean(k_step))
        split = dict(
            step_seconds=step_t,
            neighbours_seconds=nbr_est, operators_seconds=ops_est, pressure_solve_seconds=ppe_est,
            other_seconds=step_t - nbr_est - ops_est - ppe_est,
            neighbours_frac=nbr_est / step_t, operators_frac=ops_est / step_t,
            pressure_solve_frac=ppe_est / step_t,
        )
        out = dict(
            pairs_in_support_capacity=int(pairs.i.shape[0]),
            target_size=target, n_particles=n, n_fluid=int(np.sum(case.kind == FLUID)),
            resolution=res, length=length, pair_capacity=capacity,
            pairs_per_particle=capacity / n, neighbour_extra_capacity=extra,
            chunk_steps=args.chunk_steps, chunks=args.chunks, compile_seconds=t_compile,
            chunk_seconds=chunk_times, seconds_per_step=step_t,
            particle_steps_per_second=n * args.chunk_steps / t_chunk,
            steps_per_second=args.chunk_steps / t_chunk, dt=dt,
            t_after_timing=float(s.t), finite=finite,
            step_cg_residual_mean=float(np.mean(np.concatenate(cg_res))),
            step_cg_residual_max=float(np.max(np.concatenate(cg_res))),
            cg_iterations_mean=float(np.mean(k_step)), cg_iterations=k_step,
            cg_maxiter=maxiter, cg_tol=tol, cg_steps=args.cg_steps,
            timing_system_cg_iterations_from_zero=k_sys,
            solve_pressure_seconds_per_iteration=per_iteration,
            neighbour_rebuilds_per_step_estimate=rebuild_per_step, u_max=u_max,
            start=args.start, component_seconds=times, split=split,
        )
        results.append(out)
        print(f"  {out['particle_steps_per_second']:.3g} particle-steps/s, "
              f"CG it {out['cg_iterations_mean']:.1f} per step "
              f"({1e3 * per_iteration:.3g} ms per iteration)", flush=True)

    info = dict(precision=args.precision, numerics=dataclasses.asdict(numerics),
                git=git_info(os.path.dirname(HERE)), **machine_info())
    with open(args.worker_out, "w") as f:
        json.dump(dict(info=info, results=results), f, indent=2)


# ----------------------------------------------------------------------------------------------
# driver
# ----------------------------------------------------------------------------------------------


def print_table(runs):
    """pst/s: particle-steps per second (scan of chunk_steps); ms/step: the same per step; CG it:
    mean CG iterations per step of the real step (warm start, Numerics.count_cg); ms/CG it: one
    iteration of solve_pressure; nbr/ops/ppe %: per-step estimate from separately jitted pieces as
    a share of ms/step (ppe = ms/CG it x CG it; other = the rest, negative when the separate
    pieces cost more than inside the fused step); 1-step ms: jit(stepper.step) alone."""
    hdr = (f"{'prec':7s} {'N':>7s} {'pst/s':>9s} {'ms/step':>8s} {'CG it':>6s} {'ms/CG it':>8s} "
           f"{'nbr%':>5s} {'ops%':>5s} {'ppe%':>5s} {'other%':>6s} "
           f"{'rebuild ms':>10s} {'1-step ms':>9s} {'compile s':>9s}")
    print(hdr)
    print("-" * len(hdr))
    for prec, r in runs:
        sp = r["split"]
        other = 100 * sp["other_seconds"] / sp["step_seconds"]
        print(f"{prec:7s} {r['n_particles']:7d} {r['particle_steps_per_second']:9.3g} "
              f"{1e3 * r['seconds_per_step']:8.2f} {r['cg_iterations_mean']:6.1f} "
              f"{1e3 * r['solve_pressure_seconds_per_iteration']:8.3f} "
              f"{100 * sp['neighbours_frac']:5.1f} {100 * sp['operators_frac']:5.1f} "
              f"{100 * sp['pressure_solve_frac']:5.1f} {other:6.1f} "
              f"{1e3 * r['component_seconds']['nbr_update_rebuild']['median']:10.2f} "
              f"{1e3 * r['component_seconds']['step_single_jit']['median']:9.2f} "
              f"{r['compile_seconds']:9.1f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", help="target particle counts, e.g. 5k,20k,80k")
    ap.add_argument("--precisions", default="float32,float64")
    ap.add_argument("--resolution", type=int, default=40, help="particles across the height")
    ap.add_argument("--chunk-steps", type=int)
    ap.add_argument("--chunks", type=int)
    ap.add_argument("--cg-steps", type=int)
    ap.add_argument("--reps", type=int)
    ap.add_argument("--cg-tol", type=float, default=None, help="override Numerics.cg_tol")
    ap.add_argument("--start", choices=("developed", "rest"), default="developed",
                    help="initial velocity: steady Poiseuille profile (default) or rest")
    ap.add_argument("--quick", action="store_true", help="small sizes and few repeats")
    ap.add_argument("--machine", default=None, help="name in the output file (default hostname)")
    ap.add_argument("--out-dir", default=os.path.join(HERE, "results"))
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--precision", help=argparse.SUPPRESS)
    ap.add_argument("--worker-out", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    defaults = QUICK if args.quick else FULL
    for k, v in defaults.items():
        if getattr(args, k) is None:
            setattr(args, k, v)
    if args.worker:
        worker(args)
        return

    machine = args.machine or socket.gethostname().split(".")[0]
    machine = "".join(c if (c.isalnum() or c in "-_") else "_" for c in machine)
    os.makedirs(args.out_dir, exist_ok=True)
    merged = dict(
        generated=time.strftime("%Y-%m-%d %H:%M:%S"), machine_name=machine, quick=args.quick,
        settings=dict(sizes=parse_sizes(args.sizes), resolution=args.resolution,
                      chunk_steps=args.chunk_steps, chunks=args.chunks, cg_steps=args.cg_steps,
                      reps=args.reps, cg_tol=args.cg_tol, start=args.start,
                      case="poiseuille Re=1, height 1, periodic x, walls y"),
        method=__doc__, precisions={},
    )
    table_rows = []
    for prec in [p.strip() for p in args.precisions.split(",") if p.strip()]:
        if prec not in ("float32", "float64"):
            raise SystemExit(f"unknown precision {prec!r}")
        with tempfile.NamedTemporaryFile(suffix=".json", delete=False) as tf:
            tmp = tf.name
        cmd = [sys.executable, os.path.abspath(__file__), "--worker", "--precision", prec,
               "--worker-out", tmp, "--sizes", args.sizes, "--resolution", str(args.resolution),
               "--chunk-steps", str(args.chunk_steps), "--chunks", str(args.chunks),
               "--cg-steps", str(args.cg_steps), "--reps", str(args.reps), "--start", args.start]
        if args.cg_tol is not None:
            cmd += ["--cg-tol", str(args.cg_tol)]
        env = dict(os.environ, JAX_ENABLE_X64="1" if prec == "float64" else "0")
        t0 = time.perf_counter()
        subprocess.run(cmd, check=True, env=env)
        data = json.load(open(tmp))
        os.unlink(tmp)
        data["info"]["worker_wall_seconds"] = time.perf_counter() - t0
        merged["precisions"][prec] = data
        table_rows += [(prec, r) for r in data["results"]]
    suffix = "_quick" if args.quick else ""
    path = os.path.join(args.out_dir, f"core_{machine}{suffix}.json")
    with open(path, "w") as f:
        json.dump(merged, f, indent=2)
    print()
    print_table(table_rows)
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()
