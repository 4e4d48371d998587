"""Memory bandwidth of the PPE matvec (eq 24) against the machine's streaming bandwidth.

Streaming bandwidth: STREAM-style copy (a = b) and triad (a = b + s c) on arrays far larger than
the caches, with NumPy (one thread) and with a jitted JAX function (XLA's CPU thread pool); bytes
counted as STREAM does (copy 2 words per element, triad 3; no write-allocate), best of ``--reps``.

PPE matvec, two layouts of the same operator on the periodic Poiseuille channel of bench_core (40
particles across, length set by the size), weights of ``ppe_weights`` built once; 50 matvecs
inside one jitted ``lax.fori_loop`` (so dispatch is excluded), best of ``--reps``:
- ``pair``: ``jsph.ppe.ppe_apply``, A p = sum_j w_ij (p_i - p_j) as a ``segment_sum`` (a
  scatter-add) over the compacted, i-sorted pair buffer;
- ``ell``: ``jsph.ppe.ppe_matvec`` on ``assemble_ppe`` of the time step's row-layout pairs (what
  its CG uses): A p = d_i p_i - sum_k w_ik p_nbr(i,k), a gather and a row sum.
Bytes per matvec, two models: ``compulsory`` = the layout's index and weight arrays streamed once
plus p read and A p written once per particle (plus the diagonal for ``ell``: the least traffic
any implementation of that layout needs); ``with_gathers`` adds one p load per stored pair (two
for ``pair``: p_i and p_j) with no reuse from cache. The fraction reported is compulsory bytes /
time over the best streaming bandwidth measured here.

Usage: python benchmarks/bench_bandwidth.py [--sizes 60k,200k] [--precision float64]
Writes benchmarks/results/bandwidth_<machine>_<precision>.json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))


def parse_sizes(text):
    out = []
    for tok in text.split(","):
        tok = tok.strip().lower()
        out.append(int(float(tok[:-1]) * 1000) if tok.endswith("k") else int(tok))
    return out


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--sizes", default="60k,200k")
    p.add_argument("--precision", default="float64", choices=["float32", "float64"])
    p.add_argument("--stream-mib", type=float, default=512.0, help="size of each stream array")
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--machine", default="cpu2core")
    a = p.parse_args(argv)

    import jax

    jax.config.update("jax_enable_x64", a.precision == "float64")
    import jax.numpy as jnp
    import numpy as np

    from jsph.cases.box import build_box
    from jsph import operators, ppe
    from jsph.config import Numerics
    from jsph.phases import WALL
    from jsph.pairs import pair_geometry, support_capacity
    from jsph.provenance import machine_info
    from jsph.step import make_stepper

    dt = np.dtype(a.precision)
    n_el = int(a.stream_mib * 2**20 / dt.itemsize)

    def best(fn, reps):
        ts = []
        for _ in range(reps):
            t0 = time.perf_counter()
            fn()
            ts.append(time.perf_counter() - t0)
        return min(ts)

    # --- streaming bandwidth ------------------------------------------------------------------
    b = np.random.default_rng(0).random(n_el).astype(dt)
    c = np.random.default_rng(1).random(n_el).astype(dt)
    out = np.empty_like(b)
    stream = {}
    t = best(lambda: np.copyto(out, b), a.reps)
    stream["numpy_copy"] = 2 * n_el * dt.itemsize / t
    t = best(lambda: np.add(b, 3.0 * c, out=out), a.reps)  # 3.0 * c makes a temporary: 5 words
    stream["numpy_triad"] = 5 * n_el * dt.itemsize / t
    bj, cj = jnp.asarray(b), jnp.asarray(c)
    copy_j = jax.jit(lambda x: x + 0.0)
    triad_j = jax.jit(lambda x, y: x + 3.0 * y)
    copy_j(bj).block_until_ready()
    triad_j(bj, cj).block_until_ready()
    t = best(lambda: copy_j(bj).block_until_ready(), a.reps)
    stream["jax_copy"] = 2 * n_el * dt.itemsize / t
    t = best(lambda: triad_j(bj, cj).block_until_ready(), a.reps)
    stream["jax_triad"] = 3 * n_el * dt.itemsize / t
    del b, c, out, bj, cj
    peak = max(stream.values())
    for k, v in stream.items():
        print(f"stream {k:12s} {v / 1e9:7.2f} GB/s", flush=True)

    # --- PPE matvec ---------------------------------------------------------------------------
    numerics = Numerics()
    res = 40
    rows = res + 2 * 4
    results = []
    n_mv = 50
    for target in parse_sizes(a.sizes):
        nx = max(int(round(target / rows)), 8)
        length = nx / res
        case = build_box("poiseuille", length, 1.0, 1.0 / res, 1.0,
                         sides={"left": "periodic", "right": "periodic", "bottom": "wall",
                                "top": "wall"}, body_force=(8.0, 0.0), t_end=1.0,
                         numerics=numerics)
        st = make_stepper(case, numerics)
        s0 = st.init(case.params)
        nbrs = st.allocate(s0)
        # the pair form on jax-md's list compacted to the in-support pairs (i-sorted, the
        # layout before the row layout); the row layout as the time step builds it
        cap = support_capacity(int(nbrs.idx.shape[1]), st.h, numerics.skin * case.dp,
                               numerics.row_slack)
        pairs = jax.jit(lambda r, idx: pair_geometry(r, idx, st.displacement, st.h,
                                                      capacity=cap))(s0.r, nbrs.idx)
        active = jnp.asarray(case.kind != WALL)
        psi = operators.number_density(pairs, case.n, st.h)
        w = jax.jit(ppe.ppe_weights)(pairs, psi, s0.rho, active)
        n_pairs = int(pairs.i.shape[0])
        n_live = int(jnp.sum(w != 0))

        row_pairs = jax.jit(st.geometry)(s0.r, nbrs)
        A = jax.jit(ppe.assemble_ppe)(row_pairs, ppe.ppe_weights(row_pairs, psi, s0.rho, active),
                                      active)
        assert not bool(A.overflow)
        x0 = jnp.asarray(np.random.default_rng(2).random(case.n), dtype=s0.r.dtype)
        fs = w.dtype.itemsize
        it, jt = pairs.i.dtype.itemsize, pairs.j.dtype.itemsize
        width = int(A.w.shape[1])
        layouts = {
            "pair": (lambda x, ops: ppe.ppe_apply(ops[0], ops[1], active, x), n_pairs,
                     n_pairs * (it + jt + fs) + case.n * fs * 2, 2 * n_pairs * fs),
            "ell": (lambda x, ops: ppe.ppe_matvec(ops[2], x), case.n * width,
                    case.n * width * (A.nbr.dtype.itemsize + fs) + case.n * fs * 3,
                    case.n * width * fs),
        }
        row = {"n_particles": case.n, "pairs": n_pairs, "live_pairs": n_live, "ell_width": width}
        for name, (apply, stored, compulsory, gather_bytes) in layouts.items():
            # the operator is an argument: closed over, XLA embeds it as a constant, which ran
            # the row layout 2-4x slower here than in the time step (where A is computed)
            @jax.jit
            def many(x, ops, apply=apply):
                def body(_, x):
                    y = apply(x, ops)
                    return y / jnp.max(jnp.abs(y))  # keep the iterate finite
                return jax.lax.fori_loop(0, n_mv, body, x)

            ops = (pairs, w, A)
            many(x0, ops).block_until_ready()
            t = best(lambda: many(x0, ops).block_until_ready(), a.reps) / n_mv
            compulsory += case.n * fs * 2  # the normalisation pass: 2 N words
            gathers = compulsory + gather_bytes
            row[name] = {"stored_pairs": stored, "seconds_per_matvec": t,
                         "pair_evaluations_per_second": n_live / t,
                         "bytes_compulsory": compulsory, "bytes_with_gathers": gathers,
                         "bandwidth_compulsory": compulsory / t,
                         "bandwidth_with_gathers": gathers / t,
                         "fraction_of_stream_compulsory": compulsory / t / peak,
                         "fraction_of_stream_with_gathers": gathers / t / peak}
            print(f"N = {case.n:7d}  {name:4s} stored {stored:9d} (live {n_live:9d})  "
                  f"{1e3 * t:8.3f} ms/matvec  {n_live / t / 1e6:7.1f} Mpair/s  "
                  f"{compulsory / t / 1e9:6.2f} GB/s compulsory "
                  f"({100 * compulsory / t / peak:4.1f} % of stream), {gathers / t / 1e9:6.2f} GB/s "
                  f"with gathers", flush=True)
        row["speedup_ell_over_pair"] = (row["pair"]["seconds_per_matvec"]
                                        / row["ell"]["seconds_per_matvec"])
        results.append(row)
        del pairs, row_pairs, w, A, nbrs, s0, st, many

    info = machine_info()
    info["precision"] = a.precision
    doc = {"stream_bytes_per_second": stream, "stream_peak": peak, "matvec": results,
           "matvecs_per_timing": n_mv, "info": info, "method": __doc__}
    path = os.path.join(HERE, "results", f"bandwidth_{a.machine}_{a.precision}.json")
    with open(path, "w") as fh:
        json.dump(doc, fh, indent=2)
    print("wrote", path)


if __name__ == "__main__":
    sys.exit(main())
