"""Generic rectangular box: each side a wall (own tangential speed) or periodic, optional bodies.

Every named case is built from :func:`build_box`. Lengths are in units of the case's l_c.
"""

from __future__ import annotations

import math

import numpy as np

from jsph import geometry
from jsph.case import Case, Params
from jsph.config import Numerics, check_choice, check_range
from jsph.phases import FLUID, SOLID, WALL

SIDES = ("left", "right", "bottom", "top")


def wall_layer_count(numerics: Numerics) -> int:
    """Layers of dummy wall particles needed to fill the quintic support 3h."""
    return int(math.ceil(3.0 * numerics.h_factor - 1e-9))


def _body_points(spec, dp):
    if spec["shape"] == "disc":
        return geometry.disc_particles(spec["center"], spec["radius"], dp)
    if spec["shape"] == "ellipse":
        return geometry.ellipse_particles(spec["center"], spec["a"], spec["b"], spec["angle"], dp)
    raise ValueError(f"body shape must be 'disc' or 'ellipse', got {spec['shape']!r}")


def _body_contains(spec, pts, margin=0.0):
    c = np.asarray(spec["center"], dtype=float)
    if spec["shape"] == "disc":
        return np.linalg.norm(pts - c, axis=1) < spec["radius"] + margin
    return geometry.inside_ellipse(pts, c, spec["a"] + margin, spec["b"] + margin, spec["angle"])


def shape_volume_and_inertia(spec):
    """Exact area and polar moment of area about the centre of a body's shape: a disc pi r^2 and
    pi r^4 / 2, an ellipse pi a b and pi a b (a^2 + b^2) / 4."""
    if spec["shape"] == "disc":
        r = spec["radius"]
        return math.pi * r * r, 0.5 * math.pi * r**4
    a, b = spec["a"], spec["b"]
    return math.pi * a * b, 0.25 * math.pi * a * b * (a * a + b * b)


def _extent(spec):
    c = np.asarray(spec["center"], dtype=float)
    if spec["shape"] == "disc":
        return c - spec["radius"], c + spec["radius"]
    a, b, t = spec["a"], spec["b"], spec["angle"]
    ex = math.sqrt((a * math.cos(t)) ** 2 + (b * math.sin(t)) ** 2)
    ey = math.sqrt((a * math.sin(t)) ** 2 + (b * math.cos(t)) ** 2)
    return c - np.array([ex, ey]), c + np.array([ex, ey])


def check_box_numbers(lengths, dp: float, re: float, repulsion: float, wall_repulsion: float,
                      numerics: Numerics):
    """The scalar inputs shared by the 2-D and 3-D box builders, each against its allowed range,
    and the resolution: every box length must hold at least 8 spacings and two kernel supports
    (the periodic minimum image and the wall layers need them)."""
    axes = "xyz"[:len(lengths)]
    for axis, length in zip(axes, lengths, strict=True):
        check_range(f"l{axis}", float(length), 0.0, math.inf, low_open=True)
    check_range("re", re, 0.0, math.inf, low_open=True)
    check_range("dp", dp, 0.0, math.inf, low_open=True)
    check_range("repulsion", repulsion, 0.0, 1e6)
    check_range("wall_repulsion", wall_repulsion, 0.0, 1e6)
    support = 3.0 * numerics.h_factor * dp
    for axis, length in zip(axes, lengths, strict=True):
        if length / dp < 8 or length < 2.0 * support + dp:
            raise ValueError(
                f"resolution too coarse: l{axis} = {length} holds {length / dp:.1f} spacings of "
                f"dp = {dp}; at least 8 spacings and 2 kernel supports ({2 * support:.3g}) are "
                "needed")


def check_body_clears_walls(k: int, spec: dict, lo, hi, periodic, lengths, dp: float):
    """Body ``k`` (extent [lo, hi]) must stay half a spacing inside every walled direction."""
    for ax, (per, length) in enumerate(zip(periodic, lengths, strict=True)):
        if not per and (lo[ax] < 0.5 * dp or hi[ax] > length - 0.5 * dp):
            raise ValueError(
                f"body {k} ({spec['shape']} at {tuple(spec['center'])}) crosses a wall: its "
                f"extent [{lo[ax]:.4g}, {hi[ax]:.4g}] along axis {'xyz'[ax]} leaves "
                f"[0, {length:g}]")


def build_box(
    name: str,
    lx: float,
    ly: float,
    dp: float,
    re: float,
    sides: dict,
    wall_speed: dict | None = None,
    body_force=(0.0, 0.0),
    gravity=(0.0, 0.0),
    bodies: tuple = (),
    repulsion: float = 0.0,
    wall_repulsion: float = 0.0,
    t_end: float = 1.0,
    numerics: Numerics | None = None,
    initial_velocity=None,
    info: dict | None = None,
) -> Case:
    """Build a box case.

    sides: side -> 'wall' | 'periodic'; wall_speed: side -> tangential speed of that wall (x speed
    for bottom/top, y speed for left/right). bodies: dicts with 'shape' ('disc' with 'radius', or
    'ellipse' with 'a', 'b', 'angle'), 'center', 'V' (viscosity ratio), 'D' (density ratio).
    initial_velocity: optional callable (M, 2) positions -> (M, 2) velocities for the fluid.
    repulsion: c_r of eq (27) between bodies; wall_repulsion: c_w of the body-wall contact force
    (:func:`jsph.rigid.wall_contact_force`, beyond the paper; 0 = off).
    """
    numerics = numerics or Numerics()
    check_box_numbers((lx, ly), dp, re, repulsion, wall_repulsion, numerics)
    for s in SIDES:
        check_choice(f"sides.{s}", sides.get(s), ("wall", "periodic"))
    for a, b in (("left", "right"), ("bottom", "top")):
        if (sides[a] == "periodic") != (sides[b] == "periodic"):
            raise ValueError(
                f"side {a!r} is {sides[a]!r} but side {b!r} is {sides[b]!r}: a periodic side must "
                "be paired with a periodic opposite side"
            )
    wall_speed = {s: 0.0 for s in SIDES} | dict(wall_speed or {})
    walled = {s: sides[s] == "wall" for s in SIDES}
    periodic = (sides["left"] == "periodic", sides["bottom"] == "periodic")

    fluid = geometry.lattice((0.0, 0.0), (lx, ly), dp)
    body_pts, body_ids = [], []
    for k, spec in enumerate(bodies):
        lo, hi = _extent(spec)
        check_body_clears_walls(k, spec, lo, hi, periodic, (lx, ly), dp)
        for m in range(k):
            other = bodies[m]
            pts_k = _body_points(spec, dp)
            if np.any(_body_contains(other, pts_k)):
                raise ValueError(f"bodies {m} and {k} overlap")
        pts = _body_points(spec, dp)
        if any(periodic):
            pts = np.mod(pts, [lx, ly])
        body_pts.append(pts)
        body_ids.append(np.full(len(pts), k))
        fluid = fluid[~_body_contains(spec, fluid)]
    nb = len(bodies)

    n_layers = wall_layer_count(numerics)
    wall, side = geometry.wall_layers((lx, ly), dp, n_layers, walled)
    wall_vel = np.zeros_like(wall)
    for code, s in enumerate(SIDES):
        sel = side == code
        if s in ("bottom", "top"):
            wall_vel[sel, 0] = wall_speed[s]
        else:
            wall_vel[sel, 1] = wall_speed[s]

    parts = [fluid] + body_pts + [wall]
    positions = np.concatenate(parts) if parts else np.zeros((0, 2))
    kind = np.concatenate(
        [np.full(len(fluid), FLUID)] + [np.full(len(p), SOLID) for p in body_pts]
        + [np.full(len(wall), WALL)]
    ).astype(np.int32)
    body = np.concatenate(
        [np.full(len(fluid), nb)] + body_ids + [np.full(len(wall), nb)]
    ).astype(np.int32)
    vel = np.zeros_like(positions)
    if initial_velocity is not None:
        f = kind == FLUID
        vel[f] = np.asarray(initial_velocity(positions[f]), dtype=float)
    wv = np.zeros_like(positions)
    wv[kind == WALL] = wall_vel
    vel[kind == WALL] = wall_vel
    for spec in bodies:
        check_range("V", spec.get("V", 100.0), 1.0, 1e6)
        check_range("D", spec.get("D", 1.0), 0.0, 1e3, low_open=True)
    params = Params.make(
        re=re,
        viscosity_ratio=[b.get("V", 100.0) for b in bodies],
        density_ratio=[b.get("D", 1.0) for b in bodies],
        repulsion=repulsion,
        wall_repulsion=wall_repulsion,
        gravity=gravity,
        body_force=body_force,
    )
    return Case(
        name=name,
        positions=positions,
        velocities=vel,
        kind=kind,
        body=body,
        wall_velocity=wv,
        box=np.array([lx, ly], dtype=float),
        periodic=periodic,
        dp=float(dp),
        n_bodies=nb,
        params=params,
        t_end=float(t_end),
        info=dict(info or {}) | {"sides": dict(sides), "wall_speed": wall_speed,
                                 "bodies": [dict(b) for b in bodies]},
        body_volume=np.array([shape_volume_and_inertia(b)[0] for b in bodies], dtype=float),
        body_inertia=np.array([shape_volume_and_inertia(b)[1] for b in bodies], dtype=float),
    )
