"""The ``jsph`` command: list, run, sweep, plot, info.

    jsph list
    jsph run CASE [--config FILE.toml] [--set key=value ...] [--out DIR] [--resume]
                  [--precision float32|float64] [--quiet]
    jsph sweep CASE --param NAME=V1,V2,... [--config FILE.toml] [--set key=value ...]
                  [--out DIR] [--t-end T | --steps N] [--per-member-dt] [--shard]
                  [--resume] [--precision float32|float64] [--quiet]
    jsph plot DIR
    jsph info DIR

``--set`` keys are the case's parameters (see ``jsph list``), the fields of
:class:`jsph.config.Numerics`, and the run settings ``steps_per_chunk``, ``frame_every``,
``checkpoint_every`` (``sweep`` uses ``steps_per_chunk`` and ``checkpoint_every``: every that
many chunks it rewrites sweep.h5 and sweep_checkpoint.npz, and ``--resume`` continues from the
latter; an interrupted or diverged sweep keeps its accepted steps). Every key is checked before
anything compiles. ``sweep`` NAME is V (viscosity_ratio), cr (repulsion), cw (wall_repulsion),
Re (re) or D (density_ratio), or the field name; it must be a parameter of the case.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import os
import sys

import numpy as np

RUN_DEFAULTS = {"steps_per_chunk": 25, "frame_every": 4, "checkpoint_every": 4}


def _resolve(case_name, config_file, sets):
    """Resolve case parameters, numerics and run settings from defaults, TOML and --set."""
    from jsph.cases import CASES
    from jsph.config import (
        PAPER_SCHEME,
        SCHEMES,
        Numerics,
        apply_overrides,
        check_choice,
        check_range,
        split_overrides,
    )

    if case_name not in CASES:
        import difflib

        hint = difflib.get_close_matches(case_name, list(CASES), n=1)
        raise ValueError(f"unknown case {case_name!r}" + (f"; did you mean {hint[0]!r}?" if hint
                         else "") + f" Known cases: {sorted(CASES)}")
    builder, case_defaults, _ = CASES[case_name]
    num_defaults = {f.name: f.default for f in dataclasses.fields(Numerics)}
    defaults = dict(case_defaults) | num_defaults | RUN_DEFAULTS
    given = {}
    if config_file:
        import tomllib

        with open(config_file, "rb") as fh:
            data = tomllib.load(fh)
        for k, v in data.items():
            if isinstance(v, dict):  # sections [case], [numerics], [run] are flattened
                given.update(v)
            else:
                given[k] = v
    given.update(split_overrides(sets or []))
    scheme = given.pop("scheme", None)  # scheme=paper: the paper's step and walls (PAPER_SCHEME)
    if scheme is not None:
        check_choice("scheme", scheme, SCHEMES)
        if scheme == "paper":
            given = dict(PAPER_SCHEME) | given  # explicit time_scheme / wall_pressure still win
    merged = apply_overrides(defaults, given, where=f"'{case_name}' configuration")
    for k in RUN_DEFAULTS:
        check_range(k, merged[k], 1, 10**7)
    numerics = Numerics(**{k: merged[k] for k in num_defaults})
    case_kw = {k: merged[k] for k in case_defaults}
    run_kw = {k: merged[k] for k in RUN_DEFAULTS}
    return builder, case_kw, numerics, run_kw, merged


def cmd_list(_args):
    from jsph.cases import CASES

    for name, (_, defaults, desc) in CASES.items():
        print(f"{name:12s} {desc}")
        print(f"{'':12s} parameters: " + ", ".join(f"{k}={v}" for k, v in defaults.items()))
    return 0


def cmd_run(args):
    import jax

    builder, case_kw, numerics, run_kw, merged = _resolve(args.case, args.config, args.set)
    jax.config.update("jax_enable_x64", args.precision == "float64")
    from jsph import plot
    from jsph.runner import SimulationError, run_case

    case = builder(**case_kw, numerics=numerics)
    out = args.out or os.path.join("runs", args.case)
    config = {"case": args.case, "parameters": merged, "precision": args.precision}
    logging.getLogger("jsph").info("%s: %d particles, output in %s", args.case, case.n, out)
    try:
        _, summary = run_case(case, numerics, out, t_end=case_kw.get("t_end"),
                              resume=args.resume, quiet=args.quiet, config=config, **run_kw)
    except SimulationError as e:
        logging.getLogger("jsph").error("%s", e)
        return 3
    except KeyboardInterrupt as e:  # Ctrl-C or SIGTERM: run_case saved a checkpoint
        return 128 + int(getattr(e, "signum", 2))
    figs = plot.plot_all(out)
    summary["figures"] = figs
    print(json.dumps(summary, indent=2))
    return 0


def parse_param(text):
    """``--param`` text 'NAME=V1,V2,...' -> (field name, values as a float64 array).

    NAME: an alias (V, cr, Re, D) or a field of :class:`jsph.case.Params`; every value must be a
    finite number inside the field's range (``jsph.sweep.PARAM_RANGES``). Raises ValueError
    naming the parameter and the offending value.
    """
    from jsph.sweep import check_sweep_values, resolve_param_name

    if "=" not in text:
        raise ValueError(f"--param expects NAME=V1,V2,... (for example V=1,3,10), got {text!r}")
    name, vals = (x.strip() for x in text.split("=", 1))
    field = resolve_param_name(name)
    items = [v.strip() for v in vals.split(",")]
    if not any(items):
        raise ValueError(f"--param {name}: no values given (expected {name}=V1,V2,...)")
    out = []
    for item in items:
        if not item:
            raise ValueError(f"--param {name}: empty value in {vals!r}")
        try:
            out.append(float(item))
        except ValueError:
            raise ValueError(f"--param {name}: value {item!r} is not a number") from None
    return field, check_sweep_values(field, out)


def _sweep_cases(args):
    """Resolve and check everything a sweep needs (host only, nothing compiles): the case built
    once per value, the stacked parameters and the configuration."""
    from jsph.config import check_range, split_overrides
    from jsph.sweep import PARAM_ALIASES, stack_params

    field, values = parse_param(args.param)
    builder, case_kw, numerics, run_kw, merged = _resolve(args.case, args.config, args.set)
    alias = {v: k for k, v in PARAM_ALIASES.items()}
    if field not in case_kw:
        have = [f"{alias[k]} ({k})" for k in case_kw if k in alias]
        raise ValueError(f"case {args.case!r} has no parameter {field!r} ({alias[field]}) to "
                         f"sweep; its sweepable parameters: {', '.join(have) or 'none'}")
    if field in split_overrides(args.set or []):
        raise ValueError(f"{field!r} is both swept (--param) and set (--set); give it once")
    if args.t_end is not None:
        check_range("--t-end", args.t_end, 0.0, 1e9, low_open=True)
    if args.steps is not None:
        check_range("--steps", args.steps, 1, 10**9)
    cases = [builder(**(case_kw | {field: float(v)}), numerics=numerics) for v in values]
    ref = cases[0]
    for v, c in zip(values[1:], cases[1:], strict=True):
        for attr in ("positions", "kind", "body", "wall_velocity", "box"):
            if not np.array_equal(getattr(c, attr), getattr(ref, attr)):
                raise ValueError(f"{field} = {v:g} changes the particle layout ({attr}) of case "
                                 f"{args.case!r}; a sweep needs one layout for every member")
    params = stack_params([c.params for c in cases])
    t_end = None if args.steps is not None else float(
        args.t_end if args.t_end is not None else case_kw.get("t_end", ref.t_end))
    label = args.param.split("=", 1)[0].strip()
    config = {"case": args.case, "parameters": merged | {field: values.tolist()},
              "precision": args.precision,
              "numerics": dataclasses.asdict(numerics),
              "sweep": {"param": field, "label": label, "values": values.tolist(),
                        "common_dt": not args.per_member_dt, "shard": args.shard,
                        "t_end": t_end, "steps": args.steps,
                        "steps_per_chunk": run_kw["steps_per_chunk"]}}
    return field, label, values, ref, params, numerics, run_kw, t_end, config


def cmd_sweep(args):
    import jax

    jax.config.update("jax_enable_x64", args.precision == "float64")
    from jsph import io
    from jsph.runner import SimulationError, _progress, terminate_as_interrupt
    from jsph.sweep import run_sweep, sweep_checkpoint_arrays, sweep_series

    field, label, values, case, params, numerics, run_kw, t_end, config = _sweep_cases(args)
    out = args.out or os.path.join("runs", f"sweep_{args.case}_{field}")
    labels = [f"member {m} ({label} = {v:g})" for m, v in enumerate(values)]
    logger = logging.getLogger("jsph")
    logger.info("%s: %d members x %d particles, %s = %s, output in %s", args.case, len(values),
                case.n, label, ", ".join(f"{v:g}" for v in values), out)
    total = t_end if t_end is not None else args.steps
    bar = _progress(float(total), args.quiet, f"sweep {args.case}")

    def on_chunk(info):
        if bar is not None:
            done = info["t"] if t_end is not None else info["step"]
            bar.set_postfix_str(f"{info['steps'] / max(info['wall'], 1e-9):.1f} steps/s, "
                                f"dt={info['dt']:.2e}", refresh=False)
            bar.update(min(done, total) - bar.n)

    ckpt = os.path.join(out, "sweep_checkpoint.npz")
    resume = None
    if args.resume and os.path.exists(ckpt):
        resume = _load_sweep_checkpoint(ckpt, config)
        logger.info("resuming the sweep from %s at step %d", ckpt, int(resume.states.step.min()))
    elif args.resume:  # as ``jsph run --resume``
        logger.warning("--resume given but no sweep checkpoint in %s; starting fresh", out)

    def save(res, status):
        series = sweep_series(res)
        files = io.write_sweep(out, field, values, series, config, case.summary(), label=label,
                               labels=labels, status=status)
        ckpt_arrays = sweep_checkpoint_arrays(res)
        ckpt_arrays["config"] = np.asarray(json.dumps(config, sort_keys=True, default=str))
        io.save_checkpoint(ckpt, ckpt_arrays)
        return series, files

    def on_checkpoint(res):
        save(res, f"running: t = {float(np.min(res.states.t)):.6g}")

    status, code = "complete", 0
    try:
        with terminate_as_interrupt():  # SIGTERM saves the accepted steps as Ctrl-C does
            res = run_sweep(case, numerics, params, t_end=t_end, n_steps=args.steps,
                            steps_per_chunk=run_kw["steps_per_chunk"],
                            common_dt=not args.per_member_dt, shard=args.shard, labels=labels,
                            on_chunk=on_chunk, resume=resume, on_checkpoint=on_checkpoint,
                            checkpoint_every=run_kw["checkpoint_every"])
    except (SimulationError, KeyboardInterrupt) as e:
        interrupted = isinstance(e, KeyboardInterrupt)
        msg = "interrupted" if interrupted else f"failed: {e}"
        logger.error("sweep %s; the accepted steps are kept (continue with --resume)"
                     if interrupted else "%s", "interrupted" if interrupted else e)
        res = getattr(e, "partial", None)
        status, code = msg, (128 + int(getattr(e, "signum", 2))) if interrupted else 3
        if res is None:
            return code
    finally:
        if bar is not None:
            bar.close()
    series, (h5, csv) = save(res, status)
    summary = {"case": args.case, "param": field, "values": values.tolist(), "status": status,
               "t": series["t"][:, -1].tolist(), "steps": series["step"][:, -1].tolist(),
               "n_particles": case.n, "wall_seconds": res.wall_seconds, "files": [h5, csv, ckpt]}
    print(json.dumps(summary, indent=2))
    return code


def _load_sweep_checkpoint(path, config):
    """The SweepResult saved in ``path``; ValueError when it is missing or from another set-up."""
    from jsph import io
    from jsph.sweep import sweep_from_checkpoint_arrays

    arrays = io.load_checkpoint(path)
    saved = json.loads(str(arrays.pop("config")))
    now = json.loads(json.dumps(config, sort_keys=True, default=str))
    if saved != now:
        diff = sorted(k for k in set(saved) | set(now) if saved.get(k) != now.get(k))
        raise ValueError(f"--resume: {path} was written with another configuration (differs in "
                         f"{', '.join(diff)}); resume with the same case, --param, --set and "
                         "stop options")
    return sweep_from_checkpoint_arrays(arrays)


def cmd_plot(args):
    from jsph import plot

    for p in plot.plot_all(args.dir):
        print(p)
    return 0


def cmd_info(args):
    import h5py

    path = os.path.join(args.dir, "output.h5")
    if not os.path.exists(path):
        raise ValueError(f"no output.h5 in {args.dir!r}")
    with h5py.File(path, "r") as f:
        info = {
            "case": json.loads(f.attrs["case"]),
            "config": json.loads(f.attrs["config"]),
            "frames": int(f["frames/time"].shape[0]),
            "steps": int(f["series/t"].shape[0]),
            "t_last": float(f["series/t"][-1]) if f["series/t"].shape[0] else 0.0,
        }
        if f["bodies/y"].shape[0] and f["bodies/y"].shape[1]:
            info["bodies_last"] = {k: f["bodies"][k][-1].tolist() for k in ("x", "y", "u", "v")}
    print(json.dumps(info, indent=2))
    return 0


def build_parser():
    p = argparse.ArgumentParser(prog="jsph", description=__doc__.split("\n")[0])
    p.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("list", help="list the cases").set_defaults(func=cmd_list)
    r = sub.add_parser("run", help="run a case")
    r.add_argument("case")
    r.add_argument("--config", help="TOML file of parameters")
    r.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    r.add_argument("--out", help="output folder (default runs/CASE)")
    r.add_argument("--resume", action="store_true", help="continue from out/checkpoint.npz")
    r.add_argument("--precision", choices=("float32", "float64"), default="float64")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_run)
    sw = sub.add_parser("sweep", help="run a case for several values of one parameter as one "
                                      "vmap-batched computation")
    sw.add_argument("case")
    sw.add_argument("--param", required=True, metavar="NAME=V1,V2,...",
                    help="swept parameter: V, cr, Re, D (or the field name) and its values")
    sw.add_argument("--config", help="TOML file of parameters")
    sw.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    sw.add_argument("--out", help="output folder (default runs/sweep_CASE_PARAM)")
    stop = sw.add_mutually_exclusive_group()
    stop.add_argument("--t-end", type=float, help="end time (default: the case's t_end)")
    stop.add_argument("--steps", type=int, help="run this many (common) steps instead")
    sw.add_argument("--per-member-dt", action="store_true",
                    help="each member keeps its own time step (default: one common step, the "
                         "smallest of the batch)")
    sw.add_argument("--shard", action="store_true",
                    help="split the batch over all local devices (a multiple of their count)")
    sw.add_argument("--resume", action="store_true",
                    help="continue from out/sweep_checkpoint.npz (written every checkpoint_every "
                         "chunks)")
    sw.add_argument("--precision", choices=("float32", "float64"), default="float64")
    sw.add_argument("--quiet", action="store_true", help="no progress bar")
    sw.set_defaults(func=cmd_sweep)
    pl = sub.add_parser("plot", help="figures from an output folder")
    pl.add_argument("dir")
    pl.set_defaults(func=cmd_plot)
    i = sub.add_parser("info", help="summary of an output folder")
    i.add_argument("dir")
    i.set_defaults(func=cmd_info)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(levelname)s %(name)s: %(message)s")
    logging.getLogger("jax").setLevel(logging.WARNING)
    try:
        return args.func(args)
    except (ValueError, FileNotFoundError) as e:
        print(f"jsph: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
