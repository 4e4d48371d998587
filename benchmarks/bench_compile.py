"""Compile time of the runner's chunk against N: case arrays as program arguments against the same
arrays baked in as constants (what ``jsph.runner`` did before 2026-12-17).

The case is SDD's (a disc, D = 1.25, V = 100, settling in the closed 8 x 24 box) at d/dp
``--resolutions`` (d/dp 65 is about 1.0M particles; built with ``build_box`` directly, bypassing the SDD
builder's limit of 60), default ``Numerics()``. Per size, in this order:

- ``arguments``: ``jsph.runner.make_advance(stepper, steps)`` called with the case's
  :class:`jsph.step.CaseArrays` as an argument: the first call (trace, compile, run) with the
  backend compile seconds from JAX's compile events, then a second call (seconds per step);
- ``constants``: the same chunk jitted with the arrays closed over (``lambda s, nb, p, t:
  advance(s, nb, p, t, stepper.arrays)``), so that they enter the program as constants; timed
  the same way;
- the largest difference of the two chunks' velocities (same program up to constant folding);
- ``reuse``: a second SDD case of equal shapes (the disc one spacing to the right) run through the
  same jitted ``arguments`` chunk, its neighbour list padded to the first one's slots where it is
  smaller (as ``jsph.runner`` does), timed the same way: its first call should compile nothing;
- peak resident memory of the process so far (sizes in increasing order).

Usage: python benchmarks/bench_compile.py [--resolutions 6,18,36,65] [--steps 2]
       [--precision float64] [--machine cpu2core] [--skip-constants-above 2000000]
Writes benchmarks/results/compile_<machine>_<precision>.json after every size.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))


def _sdd(resolution, numerics, x_center=4.0):
    from jsph.cases.box import build_box

    return build_box("sdd", 8.0, 24.0, 1.0 / resolution, 39.1,
                     sides={s: "wall" for s in ("left", "right", "bottom", "top")},
                     gravity=(0.0, -1.0),
                     bodies=({"shape": "disc", "center": (x_center, 16.0), "radius": 0.5,
                              "V": 100.0, "D": 1.25},), t_end=30.0, numerics=numerics)


def _peak_rss_gb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2


class _CompileEvents(list):
    """Context: the durations of JAX's backend compilations while it is open."""

    def __enter__(self):
        import jax
        from jax._src.dispatch import BACKEND_COMPILE_EVENT

        def listen(event, duration, **kw):
            if event == BACKEND_COMPILE_EVENT:
                self.append(duration)

        self._listen = listen
        jax.monitoring.register_event_duration_secs_listener(listen)
        return self

    def __exit__(self, *exc):
        import jax

        jax.monitoring.unregister_event_duration_listener(self._listen)


def _timed(jitted, args, steps):
    """Two calls of a jitted chunk: the first (trace, compile, run) with its backend compile time
    from JAX's compile events, the second (run only). Returns (final state, diag, dict)."""
    import jax

    with _CompileEvents() as events:
        t0 = time.perf_counter()
        (s, _), d = jitted(*args)
        jax.block_until_ready(s.u)
        first = time.perf_counter() - t0
    t0 = time.perf_counter()
    (s, _), d = jitted(*args)
    jax.block_until_ready(s.u)
    run = time.perf_counter() - t0
    return s, d, {"first_call_seconds": first, "backend_compiles": len(events),
                  "compile_seconds": float(sum(events)), "seconds_per_step": run / steps}


def one_size(resolution, steps, do_constants):
    import jax
    import jax.numpy as jnp
    import numpy as np

    from jsph.config import Numerics
    from jsph.runner import make_advance, padded_neighbor_list
    from jsph.step import case_arrays, make_stepper, program_key

    num = Numerics()
    t0 = time.perf_counter()
    case = _sdd(resolution, num)
    t_build = time.perf_counter() - t0
    st = make_stepper(case, num)
    s0 = st.init(case.params)
    nb = st.allocate(s0)
    t_end = jnp.asarray(30.0, s0.r.dtype)
    adv = make_advance(st, steps)
    row = {"d_over_dp": resolution, "n_particles": case.n, "steps_per_chunk": steps,
           "case_build_seconds": t_build}
    s_arg, d_arg, row["arguments"] = _timed(adv, (s0, nb, case.params, t_end, st.arrays), steps)
    row["max_cg_residual"] = float(np.max(np.asarray(d_arg.cg_residual)))
    row["overflow"] = bool(np.any(np.asarray(d_arg.overflow)))
    if do_constants:
        arrays = st.arrays
        const = jax.jit(lambda s, n_, p, t: adv(s, n_, p, t, arrays))
        s_c, _, row["constants"] = _timed(const, (s0, nb, case.params, t_end), steps)
        row["max_velocity_difference"] = float(np.max(np.abs(np.asarray(s_c.u)
                                                             - np.asarray(s_arg.u))))
        row["compile_ratio_constants_over_arguments"] = (
            row["constants"]["compile_seconds"] / row["arguments"]["compile_seconds"])
    other = _sdd(resolution, num, x_center=4.0 + 1.0 / resolution)
    row["reuse_case_has_equal_key"] = program_key(other) == program_key(case)
    if row["reuse_case_has_equal_key"]:
        oa = case_arrays(other)
        so = st.init(other.params, arrays_in=oa)
        own = st.allocate(so)
        row["reuse_own_slots"] = int(own.idx.shape[1])
        row["slots"] = int(nb.idx.shape[1])
        # as jsph.runner does: a smaller list is padded to the compiled program's sizes
        nbo = padded_neighbor_list(own, int(nb.idx.shape[1]), nb.cell_list_capacity)
        s2, _, row["reuse"] = _timed(adv, (so, nbo, other.params, t_end, oa), steps)
        row["reuse_body_x"] = np.asarray(s2.body_x).tolist()
    row["peak_rss_gb_so_far"] = _peak_rss_gb()
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--resolutions", default="6,18,36,65")
    ap.add_argument("--steps", type=int, default=2)
    ap.add_argument("--precision", default="float64", choices=("float32", "float64"))
    ap.add_argument("--machine", default="cpu2core")
    ap.add_argument("--skip-constants-above", type=int, default=2_000_000,
                    help="particles above which the constants variant is not compiled")
    a = ap.parse_args(argv)
    import jax

    jax.config.update("jax_enable_x64", a.precision == "float64")
    from jsph.provenance import git_info, machine_info

    out = os.path.join(HERE, "results", f"compile_{a.machine}_{a.precision}.json")
    res = {"benchmark": "bench_compile", "command": " ".join(["python"] + sys.argv),
           "precision": a.precision, "git": git_info(os.path.dirname(HERE)),
           "machine": machine_info(), "rows": []}
    for r in [float(x) for x in a.resolutions.split(",")]:
        n_est = int(8 * 24 * r * r * 1.25)
        row = one_size(r, a.steps, n_est <= a.skip_constants_above)
        print(json.dumps(row), flush=True)
        res["rows"].append(row)
        os.makedirs(os.path.dirname(out), exist_ok=True)
        with open(out, "w") as fh:
            json.dump(res, fh, indent=2)


if __name__ == "__main__":
    sys.exit(main())
