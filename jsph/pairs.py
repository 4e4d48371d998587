"""Neighbour pairs: the one place that talks to ``jax_md``.

Contract: ``make_neighbor_fns`` wraps ``jax_md.space.periodic`` and ``jax_md.partition`` (sparse format,
both directions of every pair listed, padding index N). ``pair_geometry`` turns a neighbour list and
positions into a :class:`Pairs` pytree with kernel values, masked so padded and out-of-support pairs
contribute exactly zero. All per-particle sums go through :func:`pair_sum` (or its contractions
:func:`pair_dot` and :func:`pair_outer`); :func:`at_i` reads a particle's own value on its pairs.

Layouts: the time step uses the row layout (``width`` given): the in-support pairs of particle i
fill the slots i * width ... (i + 1) * width - 1 of the buffer, padded with masked self-pairs, so a
per-particle sum is a reshape to (N, width) and a row sum, with no scatter-add (on XLA:CPU a
``segment_sum`` is a serial scatter; the PPE matvec as a row sum ran 3.0-3.2x faster than as a
segment_sum, benchmarks/bench_bandwidth.py). Without ``width`` the pairs are jax-md's list (or, with
``capacity``, its in-support part compacted in order) and sums are ``segment_sum`` over ``i``.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.util
import math
import sys
import types
from typing import Callable, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from jsph import kernels


def _import_space_and_partition():
    """``jax_md.space`` and ``jax_md.partition`` without running ``jax_md/__init__.py``.

    The package's ``__init__`` imports every jax-md module (nn with e3nn, energy, rigid_body),
    which took 14 s on this 2-core CPU (``python -X importtime``) against 0.1 s for the two
    modules jsph uses, in every process (the CLI, each test worker and subprocess). While they
    load, a bare package module with jax-md's search path stands in for ``jax_md``; it is removed
    afterwards, so a later ``import jax_md`` runs the real ``__init__`` and reuses the loaded
    submodules. If jax-md is already imported it is used as it is."""
    if "jax_md" in sys.modules:
        from jax_md import partition, space

        return space, partition
    spec = importlib.util.find_spec("jax_md")
    if spec is None or not spec.submodule_search_locations:
        raise ImportError("jax-md is not installed (pip install jax-md)")
    stand_in = types.ModuleType("jax_md")
    stand_in.__path__ = list(spec.submodule_search_locations)
    stand_in.__spec__ = spec
    sys.modules["jax_md"] = stand_in
    try:
        from jax_md import partition, space
    finally:
        if sys.modules.get("jax_md") is stand_in:
            del sys.modules["jax_md"]
    return space, partition


space, partition = _import_space_and_partition()


class Pairs(eqx.Module):
    """Geometry of all candidate pairs (length = neighbour-list capacity P).

    i, j: (P,) int particle indices (padded pairs point at N and have mask False);
    x_ij: (P, d) minimum-image r_i - r_j (d = 2 or 3, the positions' dimension);
    r: (P,) |x_ij| (1 on masked pairs);
    mask: (P,) bool, True for 0 < r < 3h; w, dw: quintic W and dW/dr; wc: cubic W (colour, eq 6);
    overflow: () bool, the compacted buffer (or a row) was too small; sorted: i is non-decreasing;
    width: slots per row in the row layout (then i = repeat(arange(N), width)), None otherwise.
    """

    i: jax.Array
    j: jax.Array
    x_ij: jax.Array
    r: jax.Array
    mask: jax.Array
    w: jax.Array
    dw: jax.Array
    wc: jax.Array
    overflow: jax.Array
    sorted: bool = eqx.field(static=True, default=False)
    width: int | None = eqx.field(static=True, default=None)

    @property
    def dim(self) -> int:
        """The space dimension d (static: the last axis of x_ij)."""
        return int(self.x_ij.shape[-1])

    @property
    def grad_w(self):
        """grad_i W_ij = dW/dr x_ij / r, shape (P, d)."""
        return (self.dw / self.r)[:, None] * self.x_ij

    @property
    def f_ij(self):
        """F_ij = x_ij . grad_i W_ij / r_ij^2 = (dW/dr) / r (the Laplacian pair factor, eqs 14-15)."""
        return self.dw / self.r


def _box_key(box) -> tuple:
    return tuple(float(b) for b in np.asarray(box, dtype=np.float64).ravel())


def make_space(box, periodic):
    """Displacement and shift functions on a box, periodic in every direction.

    Non-periodic directions are made non-wrapping by the caller, who pads the box there by more
    than the neighbour cutoff, so the minimum image never crosses a wall. Equal boxes get the
    same function objects (see :func:`make_neighbor_fns`).
    """
    del periodic  # padding handles the walled directions
    return _space(_box_key(box), jax.config.jax_enable_x64)


@functools.lru_cache(maxsize=64)
def _space(box: tuple, x64: bool):
    del x64  # part of the key only: the box array takes the default float dtype
    return space.periodic(jnp.asarray(box))


class NeighborFns(NamedTuple):
    """``allocate(position, extra_capacity=0)`` on the host and ``update(position, nbrs)`` inside
    jit, as jax-md's, with the list's cell-list functions shared by every list of equal box,
    cell size and capacity multiplier."""

    allocate: Callable
    update: Callable


def make_neighbor_fns(displacement, box, cutoff, skin, capacity_multiplier=1.3) -> NeighborFns:
    """jax-md sparse neighbour-list functions (allocate on the host, update inside jit).

    The list holds pairs closer than ``cutoff + skin`` and is rebuilt by ``update`` only when some
    particle moved more than ``skin / 2`` since the last rebuild. Equal arguments give the same
    functions, and every allocated list carries the same (cached) cell-list functions: their
    identity is static pytree data of the list, so without this each new allocation (a second
    run of a case, another case of equal shapes) would retrace and recompile a jitted step that
    takes the list as an argument.
    """
    return _neighbor_fns(displacement, _box_key(box), float(cutoff), float(skin),
                         float(capacity_multiplier))


@functools.lru_cache(maxsize=64)
def _neighbor_fns(displacement, box: tuple, cutoff: float, skin: float, multiplier: float):
    fns = partition.neighbor_list(
        displacement,
        np.asarray(box, dtype=np.float64),
        r_cutoff=cutoff,
        dr_threshold=skin,
        capacity_multiplier=multiplier,
        format=partition.Sparse,
    )

    def allocate(position, extra_capacity: int = 0, **kwargs):
        nbrs = fns.allocate(position, extra_capacity=extra_capacity, **kwargs)
        if nbrs.cell_list_fn is not None:  # jax-md makes a new one per allocation
            shared = _cell_list_fns(box, float(nbrs.cell_size), multiplier)
            nbrs = dataclasses.replace(nbrs, cell_list_fn=shared)
        return nbrs

    return NeighborFns(allocate=allocate, update=fns.update)


@functools.lru_cache(maxsize=64)
def _cell_list_fns(box: tuple, cell_size: float, multiplier: float):
    """jax-md's cell-list functions as its neighbour list builds them (box, cell size = the list
    radius, capacity multiplier), one object per distinct argument set."""
    return partition.cell_list(np.asarray(box, dtype=np.float64), cell_size, multiplier)


def support_capacity(max_occupancy: int, h, skin, slack: float = 1.1, dim: int = 2) -> int:
    """Static size of the compacted in-support pair buffer for a neighbour list of
    ``max_occupancy`` slots: the area (2-D) or volume (3-D) ratio (3h)^d / (3h + skin)^d of the
    slots, times ``slack`` (``Numerics.row_slack``, default 1.1)."""
    cut = 3.0 * h
    frac = (cut / (cut + skin)) ** dim
    return int(max_occupancy * min(1.0, slack * frac)) + 1


def row_width(capacity: int, n: int) -> int:
    """Slots per row of the row layout for an in-support buffer of ``capacity`` pairs
    (:func:`support_capacity`): capacity / N, about 1.65 x the mean in-support neighbour count
    with the default ``row_slack`` 1.1. The widest rows exceed the mean: measured at t = 0, 49
    in-support neighbours against a mean of 42.3 in SDD at d/dp 6 (width 70), 44 against 42.5 on
    a lattice (width 71), 62 against 43.3 round the SED ellipse. It grows with every
    reallocation of the neighbour list. This is the rule of the paths that do not measure their
    rows; ``run_case`` and ``advance_until`` size them to the densest row they find
    (``jsph.runner.measured_row_width``)."""
    return max(1, int(math.ceil(capacity / max(n, 1))))


def pair_geometry(positions, idx, displacement, h, capacity: int | None = None,
                  width: int | None = None) -> Pairs:
    """Pair vectors and kernels for a jax-md sparse index array ``idx`` (2, P).

    jax-md lists the pairs sorted by its sender row ``idx[1]``, which we call i. With ``capacity``
    the pairs inside the support (r < 3h) are compacted, in order, into a buffer of that static
    size, so every later sum runs over in-support pairs only (about half the list); with
    ``width`` they go into the row layout (N rows of ``width`` slots; the rank of a pair among
    the in-support pairs of its row is its slot). ``overflow`` is set when they do not fit, and
    the host then reallocates.
    """
    n, dim = positions.shape
    i, j = idx[1], idx[0]
    support = kernels.QUINTIC_SUPPORT * h

    def geo(i, j, r_i=None):
        valid = (i < n) & (j < n)
        ii = jnp.where(valid, i, n - 1)
        jj = jnp.where(valid, j, n - 1)
        r_i = positions[ii] if r_i is None else r_i
        x_ij = jax.vmap(displacement)(r_i, positions[jj])
        r2 = vdot(x_ij, x_ij)
        mask = valid & (r2 < support * support) & (r2 > 0.0)
        return ii, jj, x_ij, r2, mask

    ii, jj, x_ij, r2, mask = geo(i, j)
    overflow = jnp.zeros((), bool)
    if width is not None:
        one = mask.astype(jnp.int32)
        counts = jax.ops.segment_sum(one, ii, num_segments=n, indices_are_sorted=True)
        first = jnp.cumsum(counts) - counts  # in-support pairs in the rows before i
        slot = jnp.cumsum(one) - 1 - first[ii]
        row = jnp.where(mask & (slot < width), ii, n)  # row n is out of range: dropped
        own = jnp.broadcast_to(jnp.arange(n, dtype=ii.dtype)[:, None], (n, width))
        cj = own.at[row, slot].set(jj.astype(ii.dtype), mode="drop")
        overflow = jnp.max(counts, initial=0) > width
        r_own = jnp.broadcast_to(positions[:, None], (n, width, dim)).reshape(-1, dim)
        ii, jj, x_ij, r2, mask = geo(own.reshape(-1), cj.reshape(-1), r_own)  # rows: no i gather
    elif capacity is not None:
        pos = jnp.cumsum(mask) - 1
        target = jnp.where(mask, pos, capacity)  # out-of-range targets are dropped
        fill = jnp.full((capacity,), n - 1, dtype=ii.dtype)
        ci = fill.at[target].set(ii, mode="drop")
        cj = fill.at[target].set(jj, mode="drop")
        overflow = jnp.sum(mask) > capacity
        ii, jj, x_ij, r2, mask = geo(ci, cj)
    r = jnp.sqrt(jnp.where(mask, r2, 1.0))  # double-where: finite gradients at r = 0 / padding
    x_ij = jnp.where(mask[:, None], x_ij, 0.0)
    w = jnp.where(mask, kernels.quintic_w(r, h, dim), 0.0)
    dw = jnp.where(mask, kernels.quintic_dw(r, h, dim), 0.0)
    wc = jnp.where(mask, kernels.cubic_w(r, h, dim), 0.0)
    return Pairs(i=ii, j=jj, x_ij=x_ij, r=r, mask=mask, w=w, dw=dw, wc=wc, overflow=overflow,
                 sorted=capacity is not None or width is not None, width=width)


def vdot(a, b):
    """sum_k a^k b^k over the last (space) axis, written out component by component: on XLA:CPU
    a reduction over an axis of length 2 or 3 ran about 10x slower than the explicit sum (pair
    arrays of the 20k-particle channel, float64, 2-core CPU: 10 ms against 1.1 ms)."""
    out = a[..., 0] * b[..., 0]
    for k in range(1, a.shape[-1]):
        out = out + a[..., k] * b[..., k]
    return out


def pair_sum(pairs: Pairs, values, n):
    """sum_j values_ij into particle i (values zero on masked pairs): in the row layout a
    contraction of the row axis (a dot with ones for floating values, which XLA:CPU runs as a
    vectorised matrix product; a plain row sum for integer or boolean ones), otherwise
    segment_sum over Pairs.i. Measured on the 20k-particle channel (float64, 2-core CPU): a
    (P, d) sum 8 ms as a contraction against 51 ms as ``jnp.sum`` of the reshaped rows."""
    if pairs.width is not None:
        rows = values.reshape((n, pairs.width, -1))
        if jnp.issubdtype(values.dtype, jnp.floating):
            out = jnp.einsum("nwk,w->nk", rows, jnp.ones((pairs.width,), values.dtype))
        else:
            out = jnp.sum(rows, axis=1)
        return out.reshape((n,) + values.shape[1:])
    return jax.ops.segment_sum(values, pairs.i, num_segments=n,
                               indices_are_sorted=pairs.sorted)


def at_i(pairs: Pairs, f):
    """f_i on every pair, (P, ...) for f (N, ...): in the row layout a broadcast of each
    particle's value over its row (no gather), otherwise ``f[pairs.i]``."""
    if pairs.width is not None:
        n = f.shape[0]
        rows = jnp.broadcast_to(f[:, None], (n, pairs.width) + f.shape[1:])
        return rows.reshape((n * pairs.width,) + f.shape[1:])
    return f[pairs.i]


def pair_dot(pairs: Pairs, s, v, n):
    """sum_j s_ij v_ij^l: the pair sum of a scalar (P,) times a vector (P, d) field, (N, d),
    through :func:`pair_sum` (a batched contraction "nw,nwl->nl" ran 4x slower on XLA:CPU)."""
    return pair_sum(pairs, s[:, None] * v, n)


def pair_outer(pairs: Pairs, a, b, s, n):
    """sum_j s_ij a_ij^m b_ij^l: the pair sum of an outer product of two vectors (P, d) weighted
    by a scalar (P,), (N, d, d). In the row layout one contraction over the row axis (on the
    20k-particle channel, float64, 2-core CPU: 8 ms for the correction tensor of eq (17)
    against 68 ms as a row sum of the (P, d, d) products)."""
    if pairs.width is not None:  # scalar folded into a first: a two-operand contraction (the
        # three-operand einsum ran 3-4x slower on XLA:CPU)
        w, d = pairs.width, a.shape[-1]
        return jnp.einsum("nwm,nwl->nml", (s[:, None] * a).reshape(n, w, d), b.reshape(n, w, d))
    vals = s[:, None, None] * a[:, :, None] * b[:, None, :]
    return jax.ops.segment_sum(vals, pairs.i, num_segments=n, indices_are_sorted=pairs.sorted)
