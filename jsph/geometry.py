"""Particle layouts built on the host with NumPy (section 3.1 and 3.5).

Contract: Cartesian fluid lattices, dummy wall layers, discs as concentric circles and ellipses as
concentric shrunk ellipses; overlap and resolution checks raise ValueError with the offending values.
"""

from __future__ import annotations

import math

import numpy as np

MIN_RINGS = 3


def lattice(lo, hi, dp):
    """Cell-centred Cartesian lattice filling the box [lo, hi] (2-D or 3-D) at spacing dp, (M, d),
    x varying fastest."""
    axes = [lo_k + (np.arange(int(round((hi_k - lo_k) / dp))) + 0.5) * dp
            for lo_k, hi_k in zip(lo, hi, strict=True)]
    grids = np.meshgrid(*axes[::-1], indexing="ij")  # last axis slowest, x fastest
    return np.stack([g.ravel() for g in grids[::-1]], axis=-1)


def wall_shell(box, dp, n_layers, walled_lo, walled_hi):
    """Dummy wall particles outside the box [0, L_1] x ... x [0, L_d] on its walled faces.

    walled_lo, walled_hi: (d,) bools, the faces x_k = 0 and x_k = L_k that are walls. Edge and
    corner blocks are filled where their faces are walls, and belong to the face of the lowest
    axis they lie outside of (in 2-D the corner blocks go to the left/right walls, so a moving
    lid ends at the corners). Returns (M, d) positions and (M,) face labels 2 k (low face of
    axis k) or 2 k + 1 (high face)."""
    box = np.asarray(box, float)
    t = n_layers * dp
    lo = np.where(walled_lo, -t, 0.0)
    hi = box + np.where(walled_hi, t, 0.0)
    pts = lattice(lo, hi, dp)
    inside = np.all((pts > 0) & (pts < box), axis=1)
    pts = pts[~inside]
    face = np.full(len(pts), -1)
    for k in range(len(box)):
        for side, out in ((0, pts[:, k] < 0), (1, pts[:, k] > box[k])):
            face[out & (face < 0)] = 2 * k + side
    return pts, face


def wall_layers(box, dp, n_layers, walled):
    """Dummy wall particles outside the box [0, Lx] x [0, Ly] on the walled sides.

    walled: dict side -> bool for 'left', 'right', 'bottom', 'top'. Corners are filled where both
    adjacent sides are walls. Returns (M, 2) positions and (M,) side labels (0 l, 1 r, 2 b, 3 t).
    """
    return wall_shell(box[:2], dp, n_layers, (walled["left"], walled["bottom"]),
                      (walled["right"], walled["top"]))


def disc_particles(center, radius, dp):
    """A disc as concentric circles at uniform radial spacing (section 3.1).

    Ring k sits at radius (k - 1/2) dr with dr = radius / n_rings, n_rings = round(radius / dp),
    holding round(2 pi r_k / dp) particles so the spacing along each ring is close to dp; each ring is
    offset by half a spacing from its neighbour. Returns (M, 2).
    """
    n_rings = int(round(radius / dp))
    if n_rings < MIN_RINGS:
        raise ValueError(
            f"disc radius {radius} resolves to {n_rings} rings at dp = {dp}; at least {MIN_RINGS} "
            f"rings are needed (increase the resolution)"
        )
    dr = radius / n_rings
    pts = []
    for k in range(n_rings):
        rk = (k + 0.5) * dr
        m = max(1, int(round(2 * math.pi * rk / dp)))
        phase = 0.5 * (k % 2) * 2 * math.pi / m
        ang = phase + 2 * math.pi * np.arange(m) / m
        pts.append(np.stack([rk * np.cos(ang), rk * np.sin(ang)], axis=-1))
    return np.concatenate(pts) + np.asarray(center, dtype=float)


def ellipse_perimeter(a, b):
    """Ramanujan's approximation of the perimeter of an ellipse with semi-axes a, b."""
    h = ((a - b) / (a + b)) ** 2
    return math.pi * (a + b) * (1 + 3 * h / (10 + math.sqrt(4 - 3 * h)))


def ellipse_particles(center, a, b, angle, dp):
    """An ellipse (semi-axes a >= b) as concentric ellipses shrunk by dp (section 3.5).

    The outer ellipse has semi-axes (a - dp/2, b - dp/2) so particles sit half a spacing inside the
    surface; each next one is shrunk by dp, ceil(b / dp) of them. Particles are evenly spaced in arc
    length at about dp. When the innermost minor semi-axis is thinner than dp/2, its particles go on
    the major axis instead (the paper's 100 x 800 SED lattice gives 7 ellipses this way).
    Rotated by ``angle`` about the centre. Returns (M, 2).
    """
    if b > a:
        raise ValueError(f"ellipse semi-axes need a >= b, got a = {a}, b = {b}")
    n_rings = int(math.ceil(b / dp - 1e-9))
    if n_rings < MIN_RINGS:
        raise ValueError(
            f"ellipse minor semi-axis {b} resolves to {n_rings} rings at dp = {dp}; at least "
            f"{MIN_RINGS} are needed (increase the resolution)"
        )
    pts = []
    for k in range(n_rings):
        ak = a - (k + 0.5) * dp
        bk = b - (k + 0.5) * dp
        if bk < 0.5 * dp:
            m = max(1, int(round(2 * ak / dp)) + 1)
            xs = np.linspace(-ak, ak, m)
            pts.append(np.stack([xs, np.zeros_like(xs)], axis=-1))
            break
        # even arc-length spacing along the ellipse by inverting the cumulative arc length
        s = np.linspace(0, 2 * math.pi, 4001)
        ds = np.sqrt((ak * np.sin(s)) ** 2 + (bk * np.cos(s)) ** 2)
        arc = np.concatenate([[0], np.cumsum(0.5 * (ds[1:] + ds[:-1]) * np.diff(s))])
        m = max(1, int(round(arc[-1] / dp)))
        target = (np.arange(m) + 0.5 * (k % 2)) * arc[-1] / m
        th = np.interp(target, arc, s)
        pts.append(np.stack([ak * np.cos(th), bk * np.sin(th)], axis=-1))
    p = np.concatenate(pts)
    c, s_ = math.cos(angle), math.sin(angle)
    rot = np.array([[c, -s_], [s_, c]])
    return p @ rot.T + np.asarray(center, dtype=float)


def inside_ellipse(points, center, a, b, angle):
    """Boolean mask of points inside the rotated ellipse."""
    d = np.asarray(points) - np.asarray(center)
    c, s = math.cos(angle), math.sin(angle)
    x = c * d[:, 0] + s * d[:, 1]
    y = -s * d[:, 0] + c * d[:, 1]
    return (x / a) ** 2 + (y / b) ** 2 < 1.0


def box_wall_normals(positions, kind, box, periodic):
    """Unit normal into the box of each wall particle (from the particle to its nearest point of
    the box; corner blocks get the diagonal), 0 for the other particles. numpy (N, d)."""
    from jsph.phases import WALL

    r = np.asarray(positions, float)
    box = np.asarray(box, float)
    per = np.asarray(periodic, bool)
    lo = np.where(per, -np.inf, 0.0)
    hi = np.where(per, np.inf, box)
    d = np.clip(r, lo, hi) - r
    nrm = np.linalg.norm(d, axis=1, keepdims=True)
    out = np.where(nrm > 0, d / np.where(nrm > 0, nrm, 1.0), 0.0)
    return np.where((np.asarray(kind) == WALL)[:, None], out, 0.0)


GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


def sphere_particles(center, radius, dp):
    """A sphere as concentric spherical shells at uniform radial spacing (the 3-D counterpart of
    :func:`disc_particles`).

    Shell k sits at radius (k + 1/2) dr with dr = radius / n_shells, n_shells = round(radius / dp),
    holding round(4 pi r_k^2 / dp^2) particles on a Fibonacci spiral (golden-angle steps in
    azimuth, uniform steps in z), so each particle covers an area of about dp^2 of its shell;
    successive shells are turned by the golden angle so their points do not line up. Returns
    (M, 3)."""
    n_shells = int(round(radius / dp))
    if n_shells < MIN_RINGS:
        raise ValueError(
            f"sphere radius {radius} resolves to {n_shells} shells at dp = {dp}; at least "
            f"{MIN_RINGS} shells are needed (increase the resolution)")
    dr = radius / n_shells
    pts = []
    for k in range(n_shells):
        rk = (k + 0.5) * dr
        m = max(1, int(round(4.0 * math.pi * rk * rk / (dp * dp))))
        i = np.arange(m)
        z = 1.0 - (2.0 * i + 1.0) / m
        rho = np.sqrt(np.maximum(0.0, 1.0 - z * z))
        phi = GOLDEN_ANGLE * (i + k)
        pts.append(rk * np.stack([rho * np.cos(phi), rho * np.sin(phi), z], axis=-1))
    return np.concatenate(pts) + np.asarray(center, dtype=float)


def quaternion_matrix(q):
    """Rotation matrix (3, 3) of a quaternion (w, x, y, z) (normalised first). numpy."""
    w, x, y, z = np.asarray(q, float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def ellipsoid_particles(center, axes, orientation, dp):
    """An ellipsoid with semi-axes ``axes`` (a, b, c) along its body axes, turned by the unit
    quaternion ``orientation`` (w, x, y, z): the points of a Cartesian lattice of spacing dp in
    the body frame, symmetric about the centre, that lie inside it. Returns (M, 3)."""
    axes = np.asarray(axes, float)
    if np.min(axes) / dp < MIN_RINGS - 1e-9:
        raise ValueError(f"ellipsoid semi-axes {tuple(axes)} at dp = {dp}: the smallest holds "
                         f"fewer than {MIN_RINGS} spacings (increase the resolution)")
    k = int(math.ceil(np.max(axes) / dp))
    g = (np.arange(-k, k) + 0.5) * dp
    p = np.stack([c.ravel() for c in np.meshgrid(g, g, g, indexing="ij")], axis=-1)
    p = p[np.sum((p / axes) ** 2, axis=1) < 1.0]
    return p @ quaternion_matrix(orientation).T + np.asarray(center, dtype=float)


def inside_ellipsoid(points, center, axes, orientation, margin=0.0):
    """Boolean mask of points inside the ellipsoid grown by ``margin`` on each semi-axis."""
    d = (np.asarray(points, float) - np.asarray(center, float)) @ quaternion_matrix(orientation)
    return np.sum((d / (np.asarray(axes, float) + margin)) ** 2, axis=1) < 1.0


def ellipsoid_extent(center, axes, orientation):
    """Axis-aligned half widths of the turned ellipsoid: sqrt(sum_j (R_kj a_j)^2) per axis k."""
    r = quaternion_matrix(orientation)
    half = np.sqrt(np.sum((r * np.asarray(axes, float)[None, :]) ** 2, axis=1))
    c = np.asarray(center, float)
    return c - half, c + half
