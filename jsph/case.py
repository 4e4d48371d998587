"""A runnable problem: particle arrays built on the host, physical parameters as float leaves.

Contract: a :class:`Case` holds NumPy arrays and static metadata (built by ``jsph.cases``);
:class:`Params` holds the differentiable physical parameters (Re, V, D, c_r, forces), which
``jax.grad`` and ``jax.vmap`` can reach.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np


class Params(eqx.Module):
    """Physical parameters (dimensionless, paper eq 4-5).

    re: Reynolds number; viscosity_ratio V (B,) and density_ratio D (B,) per body;
    repulsion c_r (eq 27, between bodies); wall_repulsion c_w: the body-wall contact force of the
    same form (beyond the paper; 0 = off, the paper); gravity (2,): the gravitational
    acceleration vector g / (u_c^2 / l_c)
    (bodies feel (1 - 1/rho) g, eq 4 with PARAMETERS.md); body_force (2,): uniform acceleration on
    every fluid and solid particle (drives Poiseuille flow).
    """

    re: jax.Array
    viscosity_ratio: jax.Array
    density_ratio: jax.Array
    repulsion: jax.Array
    gravity: jax.Array
    body_force: jax.Array
    wall_repulsion: jax.Array

    @staticmethod
    def make(re, viscosity_ratio=(), density_ratio=(), repulsion=0.0, gravity=(0.0, 0.0),
             body_force=(0.0, 0.0), wall_repulsion=0.0, dtype=None):
        dtype = dtype or jnp.result_type(float)
        f = lambda x: jnp.asarray(x, dtype=dtype)  # noqa: E731
        return Params(f(re), f(viscosity_ratio), f(density_ratio), f(repulsion), f(gravity),
                      f(body_force), f(wall_repulsion))


@dataclasses.dataclass(frozen=True, eq=False)
class Case:
    """Host-side description of a problem (arrays are NumPy; shapes fix the compiled program).

    positions, velocities: (N, 2); kind, body: (N,) int (body = n_bodies for non-body particles);
    wall_velocity: (N, 2) prescribed velocity of wall particles; box: (2,) domain size;
    periodic: (bool, bool); dp: lattice spacing; t_end: default end time; info: free metadata;
    body_volume, body_inertia: (B,) the exact area and polar moment of area (about the centroid)
    of each body's shape, or None (used by ``Numerics(body_inertia='exact')``).
    """

    name: str
    positions: np.ndarray
    velocities: np.ndarray
    kind: np.ndarray
    body: np.ndarray
    wall_velocity: np.ndarray
    box: np.ndarray
    periodic: tuple
    dp: float
    n_bodies: int
    params: Params
    t_end: float
    info: dict = dataclasses.field(default_factory=dict)
    config: dict = dataclasses.field(default_factory=dict)
    body_volume: np.ndarray | None = None
    body_inertia: np.ndarray | None = None

    @property
    def n(self) -> int:
        return int(self.positions.shape[0])

    def summary(self) -> dict[str, Any]:
        from jsph.phases import FLUID, SOLID, WALL

        return {
            "name": self.name,
            "n_particles": self.n,
            "n_fluid": int(np.sum(self.kind == FLUID)),
            "n_wall": int(np.sum(self.kind == WALL)),
            "n_solid": int(np.sum(self.kind == SOLID)),
            "n_bodies": self.n_bodies,
            "dp": self.dp,
            "box": [float(b) for b in self.box],
            "periodic": list(self.periodic),
        }
