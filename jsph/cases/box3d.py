"""Generic rectangular box in three dimensions: each face a wall (own tangential velocity) or
periodic, with optional rigid spheres and ellipsoids. The 3-D counterpart of
:func:`jsph.cases.box.build_box`.

Faces are named ``x-``, ``x+``, ``y-``, ``y+``, ``z-``, ``z+`` (the low and high face of each
axis). Lengths are in units of the case's l_c.
"""

from __future__ import annotations

import math

import numpy as np

from jsph import geometry
from jsph.case import Case, Params
from jsph.cases.box import check_body_clears_walls, check_box_numbers, wall_layer_count
from jsph.config import Numerics, check_choice, check_range
from jsph.phases import FLUID, SOLID, WALL

FACES = ("x-", "x+", "y-", "y+", "z-", "z+")


def _vector3(name, value):
    v = np.asarray(value, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"{name} = {value!r}: a finite 3-vector is needed")
    return v


def shape_volume_and_inertia_3d(spec):
    """Exact volume and inertia tensor (per unit density, about the centre, in the world frame at
    t = 0) of a body's shape: a sphere 4/3 pi r^3 and (2/5) V r^2 1; an ellipsoid 4/3 pi a b c and
    R diag(b^2 + c^2, a^2 + c^2, a^2 + b^2) V / 5 R^T (R its orientation)."""
    if spec["shape"] == "sphere":
        r = float(spec["radius"])
        vol = 4.0 / 3.0 * math.pi * r**3
        return vol, 0.4 * vol * r * r * np.eye(3)
    a, b, c = (float(x) for x in spec["axes"])
    vol = 4.0 / 3.0 * math.pi * a * b * c
    rot = geometry.quaternion_matrix(spec.get("orientation", (1.0, 0.0, 0.0, 0.0)))
    body = np.diag([b * b + c * c, a * a + c * c, a * a + b * b]) * vol / 5.0
    return vol, rot @ body @ rot.T


def _check_body(k, spec):
    shape = spec.get("shape")
    check_choice(f"bodies[{k}].shape", shape, ("sphere", "ellipsoid"))
    _vector3(f"bodies[{k}].center", spec.get("center"))
    if shape == "sphere":
        check_range(f"bodies[{k}].radius", spec.get("radius"), 0.0, math.inf, low_open=True)
    else:
        axes = _vector3(f"bodies[{k}].axes", spec.get("axes"))
        if np.any(axes <= 0):
            raise ValueError(f"bodies[{k}].axes = {tuple(axes)}: semi-axes must be positive")
        q = np.asarray(spec.get("orientation", (1.0, 0.0, 0.0, 0.0)), float)
        if q.shape != (4,) or not np.isfinite(q).all() or np.linalg.norm(q) == 0:
            raise ValueError(f"bodies[{k}].orientation = {spec.get('orientation')!r}: a non-zero "
                             "quaternion (w, x, y, z) is needed")
    check_range(f"bodies[{k}].V", spec.get("V", 100.0), 1.0, 1e6)
    check_range(f"bodies[{k}].D", spec.get("D", 1.0), 0.0, 1e3, low_open=True)


def _body_points(spec, dp):
    if spec["shape"] == "sphere":
        return geometry.sphere_particles(spec["center"], spec["radius"], dp)
    return geometry.ellipsoid_particles(spec["center"], spec["axes"],
                                        spec.get("orientation", (1.0, 0.0, 0.0, 0.0)), dp)


def _body_contains(spec, pts):
    c = np.asarray(spec["center"], float)
    if spec["shape"] == "sphere":
        return np.linalg.norm(pts - c, axis=1) < spec["radius"]
    return geometry.inside_ellipsoid(pts, c, spec["axes"],
                                     spec.get("orientation", (1.0, 0.0, 0.0, 0.0)))


def _extent(spec):
    c = np.asarray(spec["center"], float)
    if spec["shape"] == "sphere":
        return c - spec["radius"], c + spec["radius"]
    return geometry.ellipsoid_extent(c, spec["axes"], spec.get("orientation", (1.0, 0, 0, 0)))


def build_box3d(
    name: str,
    lengths,
    dp: float,
    re: float,
    faces: dict,
    wall_velocity: dict | None = None,
    body_force=(0.0, 0.0, 0.0),
    gravity=(0.0, 0.0, 0.0),
    bodies: tuple = (),
    repulsion: float = 0.0,
    wall_repulsion: float = 0.0,
    t_end: float = 1.0,
    numerics: Numerics | None = None,
    initial_velocity=None,
    info: dict | None = None,
) -> Case:
    """Build a 3-D box case [0, L_x] x [0, L_y] x [0, L_z] filled with fluid on a Cartesian lattice.

    faces: face -> 'wall' | 'periodic' (opposite faces alike); wall_velocity: face -> the
    velocity (3-vector) of that wall, tangential to it (a normal component is refused: the walls
    do not move through the box); body_force, gravity: 3-vectors as in
    :class:`jsph.case.Params`; bodies: dicts with 'shape' ('sphere' with 'radius', or
    'ellipsoid' with 'axes' (a, b, c) and 'orientation', a quaternion (w, x, y, z), default
    (1, 0, 0, 0)), 'center', 'V' (viscosity ratio), 'D' (density ratio); repulsion, wall_repulsion:
    c_r of eq (27) and c_w of the body-wall contact force, as in 2-D; initial_velocity: optional
    callable (M, 3) positions -> (M, 3) velocities for the fluid.
    """
    numerics = numerics or Numerics()
    lengths = _vector3("lengths", lengths)
    check_box_numbers(tuple(float(x) for x in lengths), dp, re, repulsion, wall_repulsion,
                      numerics)
    for k, spec in enumerate(bodies):
        _check_body(k, spec)
    for f in FACES:
        check_choice(f"faces.{f}", faces.get(f), ("wall", "periodic"))
    for axis in "xyz":
        lo, hi = faces[axis + "-"], faces[axis + "+"]
        if (lo == "periodic") != (hi == "periodic"):
            raise ValueError(f"face {axis}- is {lo!r} but face {axis}+ is {hi!r}: a periodic face "
                             "must be paired with a periodic opposite face")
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
    body_pts = []
    for k, spec in enumerate(bodies):
        lo, hi = _extent(spec)
        check_body_clears_walls(k, spec, lo, hi, periodic, lengths, dp)
        pts = _body_points(spec, dp)
        for m in range(k):
            if np.any(_body_contains(bodies[m], pts)):
                raise ValueError(f"bodies {m} and {k} overlap")
        fluid = fluid[~_body_contains(spec, fluid)]
        body_pts.append(np.mod(pts, lengths) if any(periodic) else pts)
    nb = len(bodies)
    wall, face = geometry.wall_shell(lengths, dp, wall_layer_count(numerics), walled_lo,
                                     walled_hi)
    wall_vel = np.zeros_like(wall)
    for code, f in enumerate(FACES):
        wall_vel[face == code] = face_vel[f]
    positions = np.concatenate([fluid] + body_pts + [wall])
    kind = np.concatenate([np.full(len(fluid), FLUID)] + [np.full(len(p), SOLID) for p in body_pts]
                          + [np.full(len(wall), WALL)]).astype(np.int32)
    body = np.concatenate([np.full(len(fluid), nb)] + [np.full(len(p), k)
                                                       for k, p in enumerate(body_pts)]
                          + [np.full(len(wall), nb)]).astype(np.int32)  # nb: no body
    vel = np.zeros_like(positions)
    if initial_velocity is not None:
        v0 = np.asarray(initial_velocity(fluid), dtype=float)
        if v0.shape != fluid.shape:
            raise ValueError(f"initial_velocity returned shape {v0.shape}, expected {fluid.shape}")
        vel[: len(fluid)] = v0
    wv = np.zeros_like(positions)
    wv[kind == WALL] = wall_vel
    vel[kind == WALL] = wall_vel
    params = Params.make(re=re, viscosity_ratio=[b.get("V", 100.0) for b in bodies],
                         density_ratio=[b.get("D", 1.0) for b in bodies], repulsion=repulsion,
                         wall_repulsion=wall_repulsion, gravity=gravity, body_force=body_force)
    shapes = [shape_volume_and_inertia_3d(b) for b in bodies]
    return Case(
        name=name, positions=positions, velocities=vel, kind=kind, body=body, wall_velocity=wv,
        box=lengths.copy(), periodic=periodic, dp=float(dp), n_bodies=nb, params=params,
        t_end=float(t_end),
        info=dict(info or {}) | {"faces": dict(faces),
                                 "wall_velocity": {f: face_vel[f].tolist() for f in FACES},
                                 "bodies": [dict(b) for b in bodies]},
        body_volume=np.array([v for v, _ in shapes], float),
        body_inertia=np.array([i for _, i in shapes], float).reshape(nb, 3, 3),
    )
