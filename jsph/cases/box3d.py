"""Generic rectangular box in three dimensions: each face a wall (own tangential velocity) or
periodic. The 3-D counterpart of :func:`jsph.cases.box.build_box` (single phase so far: rigid
bodies in 3-D are not implemented yet, and the stepper refuses them).

Faces are named ``x-``, ``x+``, ``y-``, ``y+``, ``z-``, ``z+`` (the low and high face of each
axis). Lengths are in units of the case's l_c.
"""

from __future__ import annotations

import math

import numpy as np

from jsph import geometry
from jsph.case import Case, Params
from jsph.cases.box import wall_layer_count
from jsph.config import Numerics, check_choice, check_range
from jsph.phases import FLUID, WALL

FACES = ("x-", "x+", "y-", "y+", "z-", "z+")


def _vector3(name, value):
    v = np.asarray(value, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} = {value!r}: a finite 3-vector is needed")
    return v


def build_box3d(
    name: str,
    lengths,
    dp: float,
    re: float,
    faces: dict,
    wall_velocity: dict | None = None,
    body_force=(0.0, 0.0, 0.0),
    gravity=(0.0, 0.0, 0.0),
    t_end: float = 1.0,
    numerics: Numerics | None = None,
    initial_velocity=None,
    info: dict | None = None,
) -> Case:
    """Build a 3-D box case [0, L_x] x [0, L_y] x [0, L_z] filled with fluid on a Cartesian lattice.

    faces: face -> 'wall' | 'periodic' (opposite faces alike); wall_velocity: face -> the
    velocity (3-vector) of that wall, tangential to it (a normal component is refused: the walls
    do not move through the box); body_force, gravity: 3-vectors as in
    :class:`jsph.case.Params`; initial_velocity: optional callable (M, 3) positions -> (M, 3)
    velocities for the fluid.
    """
    numerics = numerics or Numerics()
    lengths = _vector3("lengths", lengths)
    for axis, length in zip("xyz", lengths, strict=True):
        check_range(f"l{axis}", float(length), 0.0, math.inf, low_open=True)
    check_range("re", re, 0.0, math.inf, low_open=True)
    check_range("dp", dp, 0.0, math.inf, low_open=True)
    for f in FACES:
        check_choice(f"faces.{f}", faces.get(f), ("wall", "periodic"))
    for axis in "xyz":
        lo, hi = faces[axis + "-"], faces[axis + "+"]
        if (lo == "periodic") != (hi == "periodic"):
            raise ValueError(f"face {axis}- is {lo!r} but face {axis}+ is {hi!r}: a periodic face "
                             "must be paired with a periodic opposite face")
    support = 3.0 * numerics.h_factor * dp
    for length, axis in zip(lengths, "xyz", strict=True):
        if length / dp < 8 or length < 2.0 * support + dp:
            raise ValueError(
                f"resolution too coarse: l{axis} = {length} holds {length / dp:.1f} spacings of "
                f"dp = {dp}; at least 8 spacings and 2 kernel supports ({2 * support:.3g}) are "
                "needed")
    wall_velocity = dict(wall_velocity or {})
    for f in wall_velocity:
        check_choice("wall_velocity face", f, FACES)
        if faces[f] != "wall":
            raise ValueError(f"wall_velocity given for face {f!r}, which is {faces[f]!r}")
    face_vel = {f: _vector3(f"wall_velocity[{f!r}]", wall_velocity.get(f, (0.0, 0.0, 0.0)))
                for f in FACES}
    for code, f in enumerate(FACES):
        if abs(face_vel[f][code // 2]) > 0.0:
            raise ValueError(f"wall_velocity[{f!r}] = {tuple(face_vel[f])} has a component "
                             f"normal to the face ({'xyz'[code // 2]}); walls move tangentially")
    body_force = _vector3("body_force", body_force)
    gravity = _vector3("gravity", gravity)
    periodic = tuple(faces[a + "-"] == "periodic" for a in "xyz")
    walled_lo = tuple(faces[a + "-"] == "wall" for a in "xyz")
    walled_hi = tuple(faces[a + "+"] == "wall" for a in "xyz")

    fluid = geometry.lattice((0.0, 0.0, 0.0), lengths, dp)
    wall, face = geometry.wall_shell(lengths, dp, wall_layer_count(numerics), walled_lo,
                                     walled_hi)
    wall_vel = np.zeros_like(wall)
    for code, f in enumerate(FACES):
        wall_vel[face == code] = face_vel[f]
    positions = np.concatenate([fluid, wall])
    kind = np.concatenate([np.full(len(fluid), FLUID), np.full(len(wall), WALL)]).astype(np.int32)
    body = np.zeros(len(positions), np.int32)  # body id 0 = n_bodies: no body
    vel = np.zeros_like(positions)
    if initial_velocity is not None:
        v0 = np.asarray(initial_velocity(fluid), dtype=float)
        if v0.shape != fluid.shape:
            raise ValueError(f"initial_velocity returned shape {v0.shape}, expected {fluid.shape}")
        vel[: len(fluid)] = v0
    wv = np.zeros_like(positions)
    wv[len(fluid):] = wall_vel
    vel[len(fluid):] = wall_vel
    params = Params.make(re=re, gravity=gravity, body_force=body_force)
    return Case(
        name=name, positions=positions, velocities=vel, kind=kind, body=body, wall_velocity=wv,
        box=lengths.copy(), periodic=periodic, dp=float(dp), n_bodies=0, params=params,
        t_end=float(t_end),
        info=dict(info or {}) | {"faces": dict(faces),
                                 "wall_velocity": {f: face_vel[f].tolist() for f in FACES}},
        body_volume=np.zeros(0), body_inertia=np.zeros(0),
    )
