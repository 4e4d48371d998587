"""Gradient-based calibration: differentiable trajectories and fits (optax and Gauss-Newton).

Contract: ``trajectory_fn(case, numerics, n_steps)`` returns a pure, jit-able
``f(params, nbrs) -> (final_state, diagnostics)``; losses are built on it and differentiated with
``jax.grad``/``jax.jvp`` (the CG solve is implicitly differentiated, each step is checkpointed).
``fit_positive`` fits positive parameters jointly in log space with optax, ``fit_scalar`` one;
``fit_gauss_newton`` (and ``fit_scalar_gauss_newton``) fit residuals by Gauss-Newton with
forward-mode Jacobians; ``calibrate_repulsion`` finds the c_r of eq (27) for a target closest
approach of two bodies. The vmap-batched sweeps are in :mod:`jsph.sweep`.
"""

from __future__ import annotations

import logging
import math
import types
from typing import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from jsph.case import Case, Params
from jsph.config import Numerics
from jsph.runner import SimulationError, grown_neighbor_list, solver_limit_message
from jsph.step import Diagnostics, State, Stepper, make_rollout, make_stepper, safe_norm

log = logging.getLogger("jsph")

PARAM_NAMES = ("re", "viscosity_ratio", "density_ratio", "repulsion", "wall_repulsion")


def set_param(params: Params, name: str, value) -> Params:
    """Return ``params`` with field ``name`` replaced (broadcast to the field's shape)."""
    if name not in PARAM_NAMES:
        raise ValueError(f"parameter {name!r} is not calibratable; choose one of {PARAM_NAMES}")
    old = getattr(params, name)
    new = jnp.broadcast_to(jnp.asarray(value, old.dtype), old.shape)
    return eqx.tree_at(lambda p: getattr(p, name), params, new)


def trajectory_fn(case: Case, numerics: Numerics | None, n_steps: int, checkpoint: bool = True,
                  light_carry: bool = True):
    """(stepper, nbrs0, f) with f(params, nbrs, arrays=None) -> ((state, nbrs), diag) over
    n_steps steps (``checkpoint``, ``light_carry``: see :func:`jsph.step.make_rollout`).

    ``arrays``: the case's :class:`~jsph.step.CaseArrays` (``stepper.arrays``, or another case's
    of equal shapes) as an argument. Left out, f reads ``stepper.arrays`` as constants of the
    compiled program; passed through ``jax.jit`` they are arguments instead, which keeps
    positions, kinds and wall data out of the program and lets one compiled program serve every
    case of equal shapes (XLA folds embedded arrays at compile time: 3 steps of a 3380-particle
    3-D sphere case compiled in 40 s with them as constants, 5 s as arguments). Pass ``nbrs``
    as an argument too: closed over, its index array is embedded as well.

    A gradient is only as good as the trajectory under it: a neighbour list that overflowed
    truncates pair rows, and an unconverged solve leaves the divergence in. ``diag`` reports
    both; :func:`checked_neighbors` runs the trajectory once at given parameters, reallocates on
    overflow and raises on an unconverged solve, and returns a list safe to differentiate with."""
    stepper = make_stepper(case, numerics)
    nbrs0 = stepper.allocate()
    rollout = make_rollout(stepper, n_steps, checkpoint=checkpoint, light_carry=light_carry)

    def f(params: Params, nbrs, arrays=None):
        if arrays is None:
            return rollout(stepper.init(params, nbrs), nbrs, params)
        bound = stepper.bind(arrays)
        run = make_rollout(bound, n_steps, checkpoint=checkpoint, light_carry=light_carry)
        return run(bound.init(params, nbrs), nbrs, params)

    return stepper, nbrs0, f


def trajectory_flags(diag: Diagnostics):
    """(4,) floats of a rollout's diagnostics, with no gradient: any neighbour-list overflow (1/0),
    the largest CG residual, the largest implicit-viscous residual, and 1 if every step stayed
    finite with no particle leaving the domain."""
    dt = diag.cg_residual.dtype
    ok = jnp.all(diag.finite) & jnp.all(diag.n_escaped == 0)
    return jax.lax.stop_gradient(jnp.stack([
        jnp.any(diag.overflow).astype(dt), jnp.max(diag.cg_residual),
        jnp.max(diag.visc_residual), ok.astype(dt)]))


def check_flags(flags, numerics: Numerics, where: str) -> bool:
    """Host check of :func:`trajectory_flags`: raise :class:`SimulationError` when a step diverged
    or a solve ended above 100 times its tolerance (the runner's rule); return True when the
    neighbour list overflowed (the caller reallocates and redoes), else False."""
    over, cg, visc, ok = (float(x) for x in np.asarray(flags))
    if over > 0:
        return True
    if ok < 1:
        raise SimulationError(f"the trajectory diverged {where} (non-finite values or particles "
                              "leaving the domain): its gradient would be meaningless")
    # the runner's rule, on the largest residuals of the trajectory
    largest = types.SimpleNamespace(cg_residual=np.array([cg]), visc_residual=np.array([visc]))
    msg = solver_limit_message(largest, np.array([True]), numerics, where)
    if msg:
        raise SimulationError("unconverged solve: " + msg
                              + "; raise cg_maxiter / visc_maxiter or loosen the tolerance")
    return False


def checked_neighbors(stepper: Stepper, f: Callable, params: Params, nbrs,
                      max_reallocations: int = 4):
    """Run ``f(params, nbrs, stepper.arrays)`` of :func:`trajectory_fn` forward once (jit, the
    arrays as arguments) and return a neighbour list that does not overflow over it, reallocated
    with more capacity as often as needed (at most ``max_reallocations`` times). Raises
    :class:`SimulationError` when the trajectory diverged, a solve did not converge, or the list
    still overflows."""
    run = jax.jit(lambda p, nb, arrays: trajectory_flags(f(p, nb, arrays)[1]))
    for _ in range(max_reallocations + 1):
        if not check_flags(run(params, nbrs, stepper.arrays), stepper.numerics,
                           "in the trajectory"):
            return nbrs
        log.warning("neighbour list overflow in the trajectory (capacity %d): reallocating",
                    int(nbrs.idx.shape[1]))
        nbrs = grown_neighbor_list(stepper, nbrs, None)
    raise SimulationError(f"the neighbour list still overflows after {max_reallocations} "
                          "reallocations")


def _log_start(init: dict, who: str):
    """(names, log of the initial values) of a fit in log space; positive values required."""
    names = list(init)
    if not names:
        raise ValueError(f"{who} needs at least one parameter in init")
    for k in names:
        if not float(init[k]) > 0:
            raise ValueError(f"{who}: init[{k!r}] = {init[k]!r}; allowed: > 0 (the fit is in "
                             "log space)")
    return names, jnp.log(jnp.asarray([float(init[k]) for k in names],
                                      dtype=jnp.result_type(float)))


def fit_positive(
    loss: Callable,
    init: dict,
    steps: int = 50,
    method: str = "lbfgs",
    learning_rate: float = 0.1,
    rtol: float = 1e-4,
    callback: Callable | None = None,
    linesearch: str = "backtracking",
    args: tuple = (),
):
    """Minimise ``loss(values, *args)`` jointly over positive parameters, optimising their logs
    with optax.

    ``init``: {name: initial value}; ``loss`` takes {name: value} (traced scalars) and returns a
    scalar; ``args``: arrays it reads, passed to the compiled optimiser step as arguments rather
    than closed over as constants (a case's :class:`~jsph.step.CaseArrays` and neighbour list,
    see :func:`trajectory_fn`; XLA folds embedded arrays at compile time).
    method 'lbfgs' (default): ``optax.lbfgs`` with a line search (each iteration may call the
    loss a few times): ``linesearch`` 'backtracking' (default; Armijo backtracking,
    ``optax.scale_by_backtracking_linesearch``) or 'zoom' (optax's default strong-Wolfe zoom,
    whose program holds more copies of the loss: the notebook's twin fit took 99 s with it
    against 70 s, compilation included, and 7 against 8 iterations, on this CPU); 'adam': Adam
    with a cosine-decayed learning rate. Stops when the largest relative change of a value
    falls below ``rtol`` or after ``steps`` optimiser steps.
    Returns (values: {name: float}, history: list of dicts with step, values, loss, grad_log).
    """
    names, theta = _log_start(init, "fit_positive")

    def obj(th, extra):
        return loss({k: jnp.exp(th[i]) for i, k in enumerate(names)}, *extra)

    if method == "lbfgs":
        if linesearch == "backtracking":
            opt = optax.lbfgs(linesearch=optax.scale_by_backtracking_linesearch(
                max_backtracking_steps=20, store_grad=True))
        elif linesearch == "zoom":
            opt = optax.lbfgs()
        else:
            raise ValueError(f"linesearch must be 'backtracking' or 'zoom', got {linesearch!r}")
    elif method == "adam":
        opt = optax.adam(optax.cosine_decay_schedule(learning_rate, steps, alpha=0.01))
    else:
        raise ValueError(f"method must be 'lbfgs' or 'adam', got {method!r}")
    # optax starts some counters as weakly typed scalars that come back strongly typed from the
    # first update, which would compile opt_step twice: make them strongly typed from the start
    state = jax.tree_util.tree_map(lambda x: jnp.asarray(x, dtype=jnp.asarray(x).dtype),
                                   opt.init(theta))

    @jax.jit
    def opt_step(theta, state, extra):
        def value_fn(th):
            return obj(th, extra)

        if method == "lbfgs":
            val, g = optax.value_and_grad_from_state(value_fn)(theta, state=state)
            upd, state = opt.update(g, state, theta, value=val, grad=g, value_fn=value_fn)
        else:
            val, g = jax.value_and_grad(value_fn)(theta)
            upd, state = opt.update(g, state, theta)
        return optax.apply_updates(theta, upd), state, val, g

    hist = []
    for k in range(steps):
        new, state, val, g = opt_step(theta, state, tuple(args))
        g_np, vals = np.asarray(g), np.exp(np.asarray(theta))
        if not np.isfinite(float(val)) or not np.all(np.isfinite(g_np)):
            raise FloatingPointError(f"non-finite loss or gradient at step {k}: {val}, {g_np}")
        hist.append({"step": k, "values": dict(zip(names, map(float, vals), strict=True)),
                     "loss": float(val), "grad_log": [float(x) for x in g_np]})
        if callback is not None:
            callback(hist[-1])
        change = float(np.max(np.abs(np.exp(np.asarray(new)) - vals) / vals))
        theta = new
        if change < rtol:
            break
    return dict(zip(names, map(float, np.exp(np.asarray(theta))), strict=True)), hist


def fit_scalar(loss: Callable, init: float, callback: Callable | None = None, **options):
    """Minimise ``loss(value, *args)`` over one positive scalar: :func:`fit_positive` with one
    parameter (``options``: its steps, method, learning_rate, rtol, linesearch, args).
    Returns (value, history: list of dicts with step, value, loss, grad_log)."""
    values, hist = _one_parameter(fit_positive, lambda p, *a: loss(p["value"], *a), init,
                                  callback, **options)
    return values["value"], hist


def _one_parameter(fit: Callable, objective: Callable, init: float, callback, **options):
    """``fit`` (fit_positive or fit_gauss_newton) over the one parameter ``"value"``, its history
    entries flattened for a scalar: ``value`` for ``values``, the single element of each list."""
    def scalar_entry(h):
        out = {k: (v[0] if isinstance(v, list) else v) for k, v in h.items() if k != "values"}
        return {"value": h["values"]["value"], **out}

    cb = None if callback is None else (lambda h: callback(scalar_entry(h)))  # noqa: E731
    values, hist = fit(objective, {"value": init}, callback=cb, **options)
    return values, [scalar_entry(h) for h in hist]


def fit_gauss_newton(
    residual: Callable,
    init: dict,
    steps: int = 20,
    rtol: float = 1e-6,
    max_log_step: float = 1.5,
    callback: Callable | None = None,
    args: tuple = (),
):
    """Least squares over positive parameters jointly: minimise |residual(values, *args)|^2 by
    Gauss-Newton in theta = log p. ``residual`` takes {name: value} (traced scalars) and returns
    an array (``args``: arrays it reads, passed to its compiled program as arguments rather than
    closed over as constants, for example a case's :class:`~jsph.step.CaseArrays`, see
    :func:`trajectory_fn`); its Jacobian J (M, K) in theta comes from K forward-mode tangents
    of one pass (``jax.jvp`` under ``jax.vmap``) per iteration, and theta -= (J^T J)^+ J^T r,
    the step scaled down so that no component exceeds ``max_log_step``. Converges in a few
    evaluations when the model fits (zero residual at the optimum), where L-BFGS needs line
    searches of reverse-mode gradients. Stops when the largest |step in theta| falls below
    ``rtol`` or after ``steps`` iterations.

    Each history entry also holds ``formal_std_log``: sqrt(diag(s^2 (J^T J)^-1)) with
    s^2 = |r|^2 / (M - K), the standard errors of log p that independent residual noise of
    variance s^2 would give. Where the residual is model error (a coarse model against finer
    data) it is a formal figure, not a confidence interval.
    Returns (values: {name: float}, history: list of dicts with step, values, loss = |r|^2,
    step_log, formal_std_log).
    """
    names, theta = _log_start(init, "fit_gauss_newton")

    def res(th, extra):
        return jnp.ravel(residual({k: jnp.exp(th[i]) for i, k in enumerate(names)}, *extra))

    @jax.jit
    def lin(th, extra):
        """The residual and its Jacobian (M, K) from one primal pass with K tangents."""
        basis = jnp.eye(th.size, dtype=th.dtype)
        r, cols = jax.vmap(lambda t: jax.jvp(lambda x: res(x, extra), (th,), (t,)),
                           out_axes=(None, 0))(basis)
        return r, cols.T

    hist = []
    for k in range(steps):
        r, jac = (np.asarray(x, dtype=np.float64) for x in lin(theta, tuple(args)))
        loss = float(r @ r)
        jtj = jac.T @ jac
        if not (np.isfinite(loss) and np.all(np.isfinite(jtj))) or not np.any(np.diag(jtj) > 0):
            vals = dict(zip(names, map(float, np.exp(np.asarray(theta))), strict=True))
            raise FloatingPointError(f"Gauss-Newton at {vals}: residual {loss}, diag(J^T J) "
                                     f"{np.diag(jtj)} (the residual must depend on the "
                                     "parameters)")
        cov = np.linalg.pinv(jtj)
        d = -cov @ (jac.T @ r)
        big = float(np.max(np.abs(d)))
        if big > max_log_step:
            d *= max_log_step / big
        dof = max(r.size - len(names), 1)
        std = np.sqrt(np.maximum(np.diag(cov), 0.0) * loss / dof)
        hist.append({"step": k,
                     "values": dict(zip(names, map(float, np.exp(np.asarray(theta))),
                                        strict=True)),
                     "loss": loss, "step_log": [float(x) for x in d],
                     "formal_std_log": [float(x) for x in std]})
        if callback is not None:
            callback(hist[-1])
        theta = theta + jnp.asarray(d, dtype=theta.dtype)
        if float(np.max(np.abs(d))) < rtol:
            break
    return dict(zip(names, map(float, np.exp(np.asarray(theta))), strict=True)), hist


def fit_scalar_gauss_newton(
    residual: Callable,
    init: float,
    steps: int = 20,
    rtol: float = 1e-6,
    max_log_step: float = 1.5,
    callback: Callable | None = None,
    args: tuple = (),
):
    """Least squares over one positive scalar p: :func:`fit_gauss_newton` with one parameter
    (one jvp per iteration; ``residual(p, *args)``). Returns (p, history: list of dicts with
    step, value, loss = |r|^2, step_log, formal_std_log)."""
    values, hist = _one_parameter(fit_gauss_newton, lambda p, *a: residual(p["value"], *a),
                                  init, callback, steps=steps, rtol=rtol,
                                  max_log_step=max_log_step, args=args)
    return values["value"], hist


# ----------------------------------------------------------------------------------------------
# repulsion coefficient from a target minimum gap (replaces the manual Table 2 sweep)
# ----------------------------------------------------------------------------------------------


def surface_gap(body_x, pair=(0, 1), contact: float = 1.0):
    """Gap between the surfaces of two discs, |x_i - x_j| - ``contact`` (``contact`` = sum of the
    radii: the diameter d for two equal discs), for body positions ``body_x`` (..., B, 2)."""
    i, j = pair
    return safe_norm(body_x[..., i, :] - body_x[..., j, :]) - contact


def interbody_min_distance(case: Case, state: State) -> float:
    """Smallest distance between solid particles of different bodies (host, NumPy; no periodic
    images). While it exceeds the colour support 2h no pair of eq (27) is active, so nothing up
    to this state depends on c_r."""
    r = np.asarray(state.r)
    body = np.asarray(case.body)
    best = math.inf
    for b in range(case.n_bodies):
        mine, others = r[body == b], r[(body != b) & (body < case.n_bodies)]
        if len(mine) and len(others):
            d2 = ((mine[:, None, :] - others[None, :, :]) ** 2).sum(-1)
            best = min(best, float(np.sqrt(d2.min())))
    return best


def min_gap_fn(case: Case, numerics: Numerics | None, n_steps: int, pair=(0, 1),
               contact: float = 1.0, checkpoint: bool = True, diagnostics: bool = False):
    """(stepper, f) with f(c_r, state, nbrs, params) -> the minimum over ``n_steps`` steps from
    ``state`` of ``surface_gap`` (hard minimum over the step sequence: its derivative is that of
    the gap at the closest step, exact almost everywhere). With ``diagnostics``, f returns
    (gap, :func:`trajectory_flags`) for :func:`check_flags`."""
    stepper = make_stepper(case, numerics)
    rollout = make_rollout(stepper, n_steps, checkpoint=checkpoint)

    def f(c_r, state, nbrs, params):
        _, diag = rollout(state, nbrs, set_param(params, "repulsion", c_r))
        gap = jnp.min(surface_gap(diag.body_x, pair, contact))
        return (gap, trajectory_flags(diag)) if diagnostics else gap

    return stepper, f


def calibrate_repulsion(
    case: Case,
    target_gap: float,
    n_steps: int,
    numerics: Numerics | None = None,
    init: float | None = None,
    state: State | None = None,
    nbrs=None,
    pair=(0, 1),
    contact: float = 1.0,
    method: str = "newton",
    steps: int = 10,
    tol: float = 1e-3,
    max_log_step: float = 1.5,
    callback: Callable | None = None,
):
    """Find the repulsion coefficient c_r (eq 27) for which the closest approach of bodies
    ``pair`` over ``n_steps`` steps equals ``target_gap`` (same units as positions; the paper
    chose c_r so that it is about one particle spacing, Table 2).

    The run starts from ``state`` (default: the case's initial state) so that a long approach
    before the bodies come within reach of eq (27) need not be differentiated: if the solid
    particles of different bodies are farther apart than the colour support 2h at ``state``
    (check with ``interbody_min_distance``) and the gap there is the smallest so far, nothing
    before it depends on c_r and the window gives the same gap as the whole run.

    method 'newton' (default): Newton's method on r(theta) = gap(exp theta) - target in
    theta = log c_r, the derivative from forward mode (``jax.jvp``, one tangent solve per CG
    system), each step limited to ``max_log_step``; stops when |r| <= ``tol`` * target.
    'lbfgs' or 'adam': ``fit_scalar`` (optax) on ((gap - target) / target)^2; slower and less
    sharp here, since the minimum over steps has kinks where the closest step changes (measured
    on tests/test_gradients.py's pair, target 0.5 dp: Newton 6 evaluations, 28 s, gap to 1e-4;
    L-BFGS 7 iterations, 270 s, stalled 0.6 % off the target gap).
    Returns (c_r, history: list of dicts with step, value and gap, dgap_dlog (newton) or loss).
    """
    if not target_gap > 0:
        raise ValueError(f"target_gap = {target_gap!r} must be positive")
    if case.n_bodies < 2:
        raise ValueError(f"calibrate_repulsion needs at least two bodies; case {case.name!r} has "
                         f"{case.n_bodies}")
    if method not in ("newton", "lbfgs", "adam"):
        raise ValueError(f"method must be 'newton', 'lbfgs' or 'adam', got {method!r}")
    stepper, f = min_gap_fn(case, numerics, n_steps, pair, contact, diagnostics=True)
    num = stepper.numerics
    params = case.params
    if nbrs is None:
        nbrs = stepper.allocate(state)
    if state is None:
        state = jax.jit(stepper.init)(params, nbrs)
    c0 = float(params.repulsion) if init is None else float(init)
    if not c0 > 0:
        raise ValueError(f"initial c_r = {c0!r} must be positive (it is fitted in log space)")
    hist = []
    if method != "newton":
        flags_of = jax.jit(lambda c, s, nb, p: f(c, s, nb, p)[1])
        if check_flags(flags_of(c0, state, nbrs, params), num, f"at c_r = {c0:.4g}"):
            nbrs = grown_neighbor_list(stepper, nbrs, state)

        def loss(c, s, nb, p):  # the run's arrays as arguments of the optimiser step
            return ((f(c, s, nb, p)[0] - target_gap) / target_gap) ** 2

        def cb(h):
            # every optimiser step is checked at its value; the list cannot be reallocated inside
            # the optax loop, so an overflow there stops the fit
            flags = flags_of(h["value"], state, nbrs, params)
            if check_flags(flags, num, f"at c_r = {h['value']:.4g}"):
                raise SimulationError(f"neighbour list overflow at c_r = {h['value']:.4g}: pass "
                                      "nbrs with more capacity (stepper.allocate(state, extra))")
            hist.append({"step": h["step"], "value": h["value"], "loss": h["loss"]})
            if callback is not None:
                callback(hist[-1])

        c, _ = fit_scalar(loss, c0, steps=steps, method=method, callback=cb,
                          args=(state, nbrs, params))
        return c, hist

    # state, nbrs and params are arguments, not closure constants: XLA would otherwise embed the
    # particle arrays in the program and constant-fold over them at every compile
    @jax.jit
    def value_and_slope(theta, state, nbrs, params):
        (gap, flags), (slope, _) = jax.jvp(lambda th: f(jnp.exp(th), state, nbrs, params),
                                           (theta,), (jnp.ones_like(theta),))
        return gap, slope, flags

    theta = jnp.log(jnp.asarray(c0, dtype=params.re.dtype))
    k, reallocations = 0, 0
    while k < steps:
        gap, slope, flags = value_and_slope(theta, state, nbrs, params)
        if check_flags(flags, num, f"at c_r = {float(jnp.exp(theta)):.4g}"):
            if reallocations >= 4:
                raise SimulationError("the neighbour list still overflows after 4 reallocations")
            log.warning("calibrate_repulsion: neighbour list overflow (capacity %d): "
                        "reallocating and redoing the step", int(nbrs.idx.shape[1]))
            nbrs = grown_neighbor_list(stepper, nbrs, state)
            reallocations += 1
            continue
        gap, slope = float(gap), float(slope)
        k += 1
        if not (math.isfinite(gap) and math.isfinite(slope)):
            raise FloatingPointError(f"non-finite gap or slope at c_r = {float(jnp.exp(theta))}: "
                                     f"{gap}, {slope}")
        hist.append({"step": k - 1, "value": float(jnp.exp(theta)), "gap": gap,
                     "dgap_dlog": slope})
        if callback is not None:
            callback(hist[-1])
        res = gap - target_gap
        if abs(res) <= tol * target_gap:
            return float(jnp.exp(theta)), hist
        if slope <= 0:
            raise ValueError(
                f"the minimum gap does not grow with c_r (d gap / d log c_r = {slope:.3g} at "
                f"c_r = {float(jnp.exp(theta)):.4g}): the bodies do not come within reach of eq "
                f"(27) in these {n_steps} steps, so c_r cannot set the gap")
        theta = theta - float(np.clip(res / slope, -max_log_step, max_log_step))
    log.warning("calibrate_repulsion: |gap - target| = %.3g after %d Newton steps (tol %.3g)",
                abs(hist[-1]["gap"] - target_gap), steps, tol * target_gap)
    return float(jnp.exp(theta)), hist


#: names that moved to :mod:`jsph.sweep` (2026-12-18); importing them from here still works
_MOVED_TO_SWEEP = frozenset({
    "resolve_param_name",
    "check_sweep_values",
    "batch_params",
    "stack_params",
    "batch_size",
    "common_dt_reduce",
    "batch_sharding",
    "make_batched_advance",
    "stack_case_arrays",
    "SweepResult",
    "run_sweep",
    "sweep_series",
    "sweep_checkpoint_arrays",
    "sweep_from_checkpoint_arrays",
    "sweep",
    "BATCH_AXIS",
    "PARAM_ALIASES",
    "PARAM_RANGES",
})


def __getattr__(name):
    if name in _MOVED_TO_SWEEP:
        from jsph import sweep
        return getattr(sweep, name)
    raise AttributeError(f"module 'jsph.calibrate' has no attribute {name!r}")
