"""Batched sweeps (jsph.sweep.run_sweep / sweep and ``jsph sweep``), float64: the common-dt
batch against each member run on its own with the batch's dt sequence, a NaN member named, the
sharded batch against the unsharded one (4 host devices, subprocess), the CLI's sweep.h5 layout,
and bad --param input rejected before anything compiles."""

import json
import logging
import os
import signal
import subprocess
import sys
import textwrap

import h5py
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jsph import cli
from jsph import sweep as sweeps
from jsph.calibrate import set_param
from jsph.cases.box import build_box
from jsph.config import Numerics
from jsph.runner import SimulationError, Terminated
from jsph.step import make_stepper
from jsph.sweep import batch_params, run_sweep, stack_params

WALLS = {s: "wall" for s in ("left", "right", "bottom", "top")}
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BODY_FIELDS = ("body_x", "body_u", "body_theta", "body_omega")


def _case(x_center=1.5):
    """One disc settling in a 3 x 3.5 box at d/dp = 6 (750 particles, as the twin experiment)."""
    disc = ({"shape": "disc", "center": (x_center, 2.0), "radius": 0.5, "V": 3.0, "D": 1.5},)
    return build_box("sweep", 3.0, 3.5, 1 / 6, 39.1, WALLS, gravity=(0.0, -1.0), bodies=disc)


def _forced_dt_rollout(case, numerics):
    """Reference: one member on its own (no vmap, no pmin), stepping with a prescribed dt sequence.

    ``run(params, dts) -> (state, diag, raw)``; raw[k] is the eq-(18) step the member itself would
    have taken at step k (the value handed to ``dt_reduce``, which then returns dts[k]).
    """
    holder = {}
    stepper = make_stepper(case, numerics, dt_reduce=lambda dt: holder["reduce"](dt))
    nbrs0 = stepper.allocate()

    def run(params, dts):
        def body(carry, dt_k):
            seen = {}

            def reduce(dt):  # called while tracing this body: dt and dt_k are its tracers
                seen["raw"] = dt
                return dt_k

            holder["reduce"] = reduce
            new, diag = stepper.step(carry, params)
            return new, (diag, seen["raw"])

        s0 = stepper.init(params, nbrs0)
        (s, _), (d, raw) = jax.lax.scan(body, (s0, nbrs0), dts)
        return s, d, raw

    return jax.jit(run)


def _close(a, b, rtol, what):
    """|a - b| <= rtol max|b| elementwise (a scale-relative check: components such as the sideways
    velocity of a disc settling on the axis are near zero, where a pointwise rtol means nothing)."""
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, (what, a.shape, b.shape)
    err = float(np.max(np.abs(a - b))) if a.size else 0.0
    scale = float(np.max(np.abs(b))) if b.size else 0.0
    assert err <= rtol * max(scale, 1e-300), (what, err, scale)


def test_common_dt_batch_equals_separate_runs_with_the_batch_dt_sequence(caplog):
    """Re = 2, 5, 39.1: the viscous limit of eq (18) differs by a factor 20 between members, so a
    common step really changes the large-Re members. The batch starts with a too-small
    neighbour list, so the overflow recovery (reallocate, redo the chunk) is part of the check.
    The last member has its own geometry (the disc two spacings right of the others': a batch
    over geometries, ``run_sweep(cases=...)``), checked against its own case's stepper."""
    case, num = _case(), Numerics()
    moved = _case(1.5 + 2 / 6)
    values = [2.0, 5.0, 39.1]
    params = batch_params(case.params, "re", values)
    with caplog.at_level(logging.WARNING, logger="jsph"):
        res = run_sweep(case, num, params, t_end=0.2, steps_per_chunk=4, initial_capacity=20000,
                        cases=[case, case, moved])
    assert res.reallocations >= 1 and "overflow" in caplog.text
    dt, t = res.diags.dt, res.diags.t
    # one common step: identical bits in every member (the pmin result is broadcast)
    np.testing.assert_array_equal(dt, np.broadcast_to(dt[0], dt.shape))
    np.testing.assert_array_equal(t, np.broadcast_to(t[0], t.shape))
    assert np.all(dt > 0) and dt.shape[1] >= 8
    assert t[0, -1] >= 0.2 > t[0, -2]  # stopped at the first step reaching t_end

    ref = _forced_dt_rollout(case, num)
    raws = []
    for b, v in enumerate(values):
        run_ref = _forced_dt_rollout(moved, num) if b == 2 else ref
        s, d, raw = run_ref(set_param(case.params, "re", v), jnp.asarray(dt[0]))
        assert not np.any(d.overflow)
        raws.append(np.asarray(raw))
        # Same arithmetic per member; the batch differs only in summation order and fusion (and
        # neighbour lists rebuilt at other steps after the reallocation), i.e. roundoff of 1e-16
        # amplified over ~10 steps; measured differences are ~1e-14 of the scale. 1e-10 would
        # still catch any real coupling between members (a wrong dt alone changes y by ~1e-4).
        for k in BODY_FIELDS:
            _close(getattr(res.diags, k)[b], getattr(d, k), 1e-10, f"{k}[{b}]")
        _close(res.states.r[b], s.r, 1e-10, f"r[{b}]")
        _close(res.states.u[b], s.u, 1e-10, f"u[{b}]")
        _close(res.states.p[b], s.p, 1e-8, f"p[{b}]")  # pressure: CG to cg_tol 1e-6, warm-started
    raws = np.stack(raws)
    # the common step is the smallest eq-(18) step of the batch at every step ...
    np.testing.assert_allclose(dt[0], raws.min(axis=0), rtol=1e-10)
    # ... and it did constrain the other members (Re 39.1 alone would step > 5 times further)
    assert np.all(raws[2] > 5 * dt[0])
    # the members are different runs: the viscous time scale changes the settling speed
    assert abs(res.states.body_u[0, 0, 1] - res.states.body_u[2, 0, 1]) > 1e-3
    # and the last one runs its own geometry: its disc started (and stays) 2 dp to the right
    assert abs(res.states.body_x[2, 0, 0] - res.states.body_x[1, 0, 0] - 2 / 6) < 0.01


def test_nan_member_stops_the_sweep_and_is_named():
    case = _case()
    members = [set_param(case.params, "viscosity_ratio", 3.0),
               set_param(case.params, "viscosity_ratio", float("nan"))]
    labels = ["member 0 (V = 3)", "member 1 (V = nan)"]
    with pytest.raises(SimulationError, match=r"member 1 \(V = nan\) diverged at step 1") as e:
        run_sweep(case, Numerics(), stack_params(members), n_steps=4, labels=labels)
    # the common step skips the non-finite member's own step, so member 0 did not diverge with it
    assert "member 0" not in str(e.value)
    assert e.value.partial.diags.t.shape == (2, 0)


SHARDED = textwrap.dedent("""
    import json, sys
    import jax
    import numpy as np
    jax.config.update("jax_enable_x64", True)
    from jsph import sweep as sweeps
    from jsph.cases.box import build_box
    from jsph.config import Numerics

    out = {"devices": len(jax.devices())}
    walls = {s: "wall" for s in ("left", "right", "bottom", "top")}
    disc = ({"shape": "disc", "center": (1.5, 2.0), "radius": 0.5, "V": 3.0, "D": 1.5},)
    case = build_box("sweep", 3.0, 3.5, 1 / 6, 39.1, walls, gravity=(0.0, -1.0), bodies=disc)
    values = [2.0, 3.0, 5.0, 39.1]
    try:
        sweeps.sweep(case, Numerics(), 6, "re", values[:3], common_dt=True, shard=True)
    except ValueError as e:
        out["error"] = str(e)

    # record how the batched outputs are laid out over the devices
    layouts, jit = [], sweeps._jit
    def spy(fn, sharding):
        f = jit(fn, sharding)
        def call(*args):
            res = f(*args)
            leaf = jax.tree_util.tree_leaves(res)[0]
            layouts.append([len(leaf.sharding.device_set),
                            int(leaf.addressable_shards[0].data.shape[0])])
            return res
        return call
    sweeps._jit = spy
    runs = {}
    for key, kw in {"sharded": dict(shard=True, common_dt=True),
                    "plain": dict(shard=False, common_dt=True),
                    "own_dt": dict(shard=False, common_dt=False)}.items():
        n = len(layouts)
        s, d = sweeps.sweep(case, Numerics(), 6, "re", values, **kw)
        runs[key] = {"r": s.r, "u": s.u, "p": s.p, "dt": d.dt, "t": d.t, "body_x": d.body_x,
                     "body_u": d.body_u, "body_omega": d.body_omega}
        out[key + "_layouts"] = layouts[n:]
    out["diff"] = {k: float(np.max(np.abs(runs["sharded"][k] - runs["plain"][k])))
                   for k in runs["plain"]}
    out["scale"] = {k: float(np.max(np.abs(runs["plain"][k]))) for k in runs["plain"]}
    out["dt"] = runs["plain"]["dt"].tolist()
    out["dt_sharded"] = runs["sharded"]["dt"].tolist()
    out["dt_own"] = runs["own_dt"]["dt"].tolist()
    print("RESULT " + json.dumps(out))
""")


def test_sharded_sweep_equals_unsharded_on_four_host_devices():
    env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=4",
               JAX_PLATFORMS="cpu")
    p = subprocess.run([sys.executable, "-c", SHARDED], env=env, cwd=ROOT, capture_output=True,
                       text=True, timeout=600)
    assert p.returncode == 0, p.stderr[-4000:]
    line = [x for x in p.stdout.splitlines() if x.startswith("RESULT ")][-1]
    out = json.loads(line[len("RESULT "):])
    assert out["devices"] == 4
    # batch of 3 on 4 devices: a clear error naming the values
    assert "multiple of 4" in out["error"] and "re = 5" in out["error"], out["error"]
    # sharded: every batched output spread over the 4 devices, one member each
    assert out["sharded_layouts"] and all(lay == [4, 1] for lay in out["sharded_layouts"])
    assert all(lay[0] == 1 for lay in out["plain_layouts"])
    # Same program per member on every device; only XLA's partitioning differs, which can change
    # fusion and summation order (roundoff, ~1e-16 per operation; measured <= 1e-16 here).
    # 1e-12 relative to each field's scale, absolute 1e-12 for fields below 1 (the disc's angular
    # velocity is ~1e-6 on the symmetry axis: its relative roundoff is not a useful measure).
    for k, diff in out["diff"].items():
        assert diff <= 1e-12 * max(out["scale"][k], 1.0), (k, diff, out["scale"][k])
    dt, dt_own, dt_sh = (np.asarray(out[k]) for k in ("dt", "dt_own", "dt_sharded"))
    # common across devices: the Re = 2 member's step on device 0 sets everyone's step, bit for
    # bit within the sharded run (and to roundoff, as above, against the unsharded one)
    np.testing.assert_array_equal(dt_sh, np.broadcast_to(dt_sh[0], dt.shape))
    np.testing.assert_allclose(dt_sh, dt, rtol=1e-12)
    # per-member mode: the Re = 2 member takes the same steps, the Re = 39.1 one much larger ones
    np.testing.assert_allclose(dt_own[0], dt[0], rtol=1e-12)
    assert np.all(dt_own[3] > 5 * dt[3])


def _cli_sweep(tmp_path, *extra):
    tiny = ["--set", "resolution=6", "--set", "width=3", "--set", "height=3.5", "--set", "x0=1.5",
            "--set", "y0=2"]
    return cli.main(["sweep", "sdd", *tiny, "--out", str(tmp_path), "--quiet", *extra])


def test_cli_sweep_writes_one_batched_file(tmp_path, capsys):
    rc = _cli_sweep(tmp_path, "--param", "V=3,30", "--steps", "6", "--set", "steps_per_chunk=4")
    assert rc == 0, capsys.readouterr().err
    summary = json.loads(capsys.readouterr().out)
    assert summary["status"] == "complete" and summary["steps"] == [6, 6]
    with h5py.File(tmp_path / "sweep.h5", "r") as f:
        # 2 members, 7 frames (the initial state and 6 steps), 1 body
        for k in ("x", "y", "u", "v", "theta", "omega"):
            assert f[f"bodies/{k}"].shape == (2, 7, 1), k
        for k in ("bodies/t", "bodies/step", "series/dt", "series/cg_residual", "series/u_max"):
            assert f[k].shape == (2, 7), k
        np.testing.assert_array_equal(f["sweep/values"][()], [3.0, 30.0])
        assert f.attrs["param_name"] == "viscosity_ratio" and f.attrs["param_label"] == "V"
        assert f.attrs["status"] == "complete"
        config = json.loads(f.attrs["config"])
        assert config["sweep"]["values"] == [3.0, 30.0] and config["sweep"]["common_dt"]
        assert config["parameters"]["resolution"] == 6.0
        t, dt, y, v = (f[k][()] for k in ("bodies/t", "series/dt", "bodies/y", "bodies/v"))
        np.testing.assert_array_equal(f["bodies/step"][0], np.arange(7))
    np.testing.assert_array_equal(t[0], t[1])  # common time
    assert dt[0, 0] == 0 and np.all(dt[:, 1:] > 0)
    np.testing.assert_allclose(t[:, 1:], np.cumsum(dt[:, 1:], axis=1), rtol=1e-12)
    assert np.all(y[:, -1, 0] < y[:, 0, 0])  # the disc (D = 1.25) settles
    assert abs(v[0, -1, 0] - v[1, -1, 0]) > 1e-4  # and V changes how
    rows = np.loadtxt(tmp_path / "sweep.csv", delimiter=",", skiprows=1, ndmin=2)
    header = (tmp_path / "sweep.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["member", "viscosity_ratio", "t", "step"] and rows.shape == (2, 10)
    np.testing.assert_allclose(rows[:, header.index("y_0")], y[:, -1, 0], rtol=1e-15)


@pytest.mark.parametrize("args, message", [
    (["--param", "Vv=1,3"], "did you mean 'V'?"),
    (["--param", "V=1,x"], "value 'x' is not a number"),
    (["--param", "V=0.5,3"], "viscosity_ratio = 0.5 is out of range; allowed [1.0, 1000000.0]"),
    (["--param", "Re=0,1"], "re = 0.0 is out of range"),
    (["--param", "D=1.5,nan"], "value nan is not finite"),
    (["--param", "V="], "no values given"),
    (["--param", "V"], "expects NAME=V1,V2"),
    (["--param", "cr=0,1"], "case 'sdd' has no parameter 'repulsion'"),
    (["--param", "V=3,10", "--set", "viscosity_ratio=5"], "both swept (--param) and set"),
    (["--param", "V=3,10", "--t-end", "-1"], "--t-end = -1.0 is out of range"),
    (["--param", "D=1.5,200"], "density_ratio = 200.0 is out of range"),  # sdd's own bound
])
def test_bad_sweep_input_is_rejected_before_compiling(args, message, tmp_path, capsys,
                                                      monkeypatch):
    def never(*a, **k):
        raise AssertionError("run_sweep was reached")

    monkeypatch.setattr(sweeps, "run_sweep", never)
    assert _cli_sweep(tmp_path, *args) == 2
    err = capsys.readouterr().err
    assert message in err, err
    assert not (tmp_path / "sweep.h5").exists()


def test_cli_sweep_interrupted_then_resumed_equals_uninterrupted(tmp_path, capsys, monkeypatch):
    """A sweep stopped by SIGTERM (as by Ctrl-C) keeps its accepted steps (sweep.h5 with status 'interrupted' and
    sweep_checkpoint.npz) and ``--resume`` finishes it with the same result as one run without a
    stop. The resumed run reallocates the neighbour lists at the saved states; only the padding of
    the lists changes, so the pair sums, and hence the results, agree to rounding (1e-12)."""
    args = ("--param", "V=3,30", "--steps", "6", "--set", "steps_per_chunk=2",
            "--set", "checkpoint_every=1")
    full, cut = tmp_path / "full", tmp_path / "cut"
    assert _cli_sweep(full, *args) == 0, capsys.readouterr().err
    real = sweeps.run_sweep

    def stopped_after_two_chunks(*a, on_chunk=None, **kw):
        seen = []

        def chunk(info):
            on_chunk(info)
            seen.append(info)
            if len(seen) == 2:  # what SIGTERM raises inside jsph.runner.terminate_as_interrupt
                raise Terminated(signal.SIGTERM)

        return real(*a, on_chunk=chunk, **kw)

    monkeypatch.setattr(sweeps, "run_sweep", stopped_after_two_chunks)
    capsys.readouterr()
    assert _cli_sweep(cut, *args) == 128 + signal.SIGTERM
    with h5py.File(cut / "sweep.h5", "r") as f:
        assert f.attrs["status"] == "interrupted"
        assert f["bodies/t"].shape == (2, 5)  # the initial state and the 4 accepted steps
    assert (cut / "sweep_checkpoint.npz").exists()
    monkeypatch.setattr(sweeps, "run_sweep", real)
    # another configuration is refused before anything compiles, naming what differs
    assert _cli_sweep(cut, "--param", "V=3,31", *args[2:], "--resume") == 2
    assert "another configuration" in capsys.readouterr().err
    assert _cli_sweep(cut, *args, "--resume") == 0, capsys.readouterr().err
    summary = json.loads(capsys.readouterr().out)
    assert summary["status"] == "complete" and summary["steps"] == [6, 6]
    with h5py.File(full / "sweep.h5", "r") as a, h5py.File(cut / "sweep.h5", "r") as b:
        assert b.attrs["status"] == "complete"
        for k in ("bodies/t", "bodies/x", "bodies/y", "bodies/u", "bodies/v", "bodies/omega",
                  "series/dt", "series/u_max"):
            assert a[k].shape == b[k].shape == (2, 7, 1)[:a[k].ndim], k
            np.testing.assert_allclose(b[k][()], a[k][()], rtol=1e-12, atol=1e-14, err_msg=k)


def test_geometry_members_of_other_shapes_are_rejected_before_compiling():
    """run_sweep(cases=...) needs every member to share the case's program: a disc moved by
    0.1 d (not a whole spacing) changes the particle count, and the error names the field."""
    case = _case()
    params = batch_params(case.params, "re", [2.0, 5.0])
    with pytest.raises(ValueError, match=r"geometry member 1 .*n_particles"):
        run_sweep(case, Numerics(), params, n_steps=2, cases=[case, _case(1.6)])
    with pytest.raises(ValueError, match="2 geometry members .* batch of 3"):
        run_sweep(case, Numerics(), batch_params(case.params, "re", [1.0, 2.0, 3.0]),
                  n_steps=2, cases=[case, case])
