"""jax-sph 0.1.0 (PyPI wheel) on the peer benchmarks (see README.md): Poiseuille start-up and the
Taylor-Green vortex.

The wheel ships the library (``jax_sph.case_setup``, ``solver``, ``integrator``, ``partition``) but
not the repository's ``main.py`` or ``cases/``. This driver therefore defines its own
``SimulationSetup`` subclass for the channel and assembles the pieces the way the library's
``jax_sph.simulate.simulate`` does (WCSPH solver, jax-md sparse neighbour list, semi-implicit Euler
``si_euler``), without file output.

Set-up (scaled to H = 1, nu = 1, F = 8, so the steady centreline speed is 1 and Re = 1):
2-D, dx = 1/R, periodic box L x (1 + 6 dx) with 3 wall layers below and above the fluid (the
library default ``solver.n_walls = 3``, quintic spline with h = dx, cutoff 3 dx), standard "SPH"
solver (WCSPH, Tait EoS with gamma = 1, density summation, no transport velocity), Adami et al.
(2012) generalised wall BC (``is_bc_trick=True``), artificial speed of sound
c = ``c_ref_factor`` * u_ref = 10 * 1, time step from the library's rule
min(CFL h/(c+u_ref), CFL h^2/nu, CFL sqrt(h/g)) with CFL = 0.25 (its default).
The number of steps is ceil(T / dt), so the final time is the first time level >= T.

``--problem tgv``: the settings of jax-sph's own ``cases/tgv.yaml`` (v0.1.0), which only sets
dx and t_end over the library defaults: unit periodic box, particles on the Cartesian lattice,
u = (-cos 2 pi x sin 2 pi y, sin 2 pi x cos 2 pi y) (its ``cases/tgv.py``), dynamic viscosity
0.01 with rho = 1 (Re = 100), u_ref = 1, c = 10 u_ref, "SPH" solver, no transport velocity
(``tvf = 0``, its default; ``--tvf 1`` for the variant of its ``validation/tgv2d.sh``, which that
script runs from a relaxed, not a lattice, start), quintic spline h = dx, CFL 0.25. The TGV set-up
class below is our own, written to that case's description.

``--problem cavity``: the settings of jax-sph's own ``cases/ldc.yaml`` / ``cases/ldc.py`` (lid-
driven cavity): box (1 + 6 dx)^2 with 3 wall layers on every side, fluid the unit square inside, the
top 3 rows (corner blocks included) a MOVING_WALL at u = (1, 0), the other walls SOLID_WALL at rest,
fluid from rest, dynamic viscosity 0.01 with rho = 1 (Re = 100, library default), u_ref = 1, c = 10
u_ref, "SPH" solver, tvf 0 (library default), Adami 2012 wall BC (``is_bc_trick``), background
pressure ``eos.p_bg_factor = 0.01``. ldc.yaml fixes dt = 4e-4 at its dx = 0.02 (0.88x the library
rule there) and t_end = 5; here dt is the library rule at every dx (so that one rule covers all
resolutions) and the end time is the benchmark's (PySPH's cavity example runs to 10). The cavity
set-up class below is our own, written to that case's description.

Timing: ``--loop python`` (default) is the library's own driver pattern: a Python loop calling
the jitted ``advance`` once per step (neighbour-buffer overflow checked every step, reallocating
as ``simulate`` does). ``--loop scan`` runs the same ``advance`` inside one jitted ``lax.scan``
(overflow checked once at the end; reallocate and rerun if needed). Compile (the first
``advance(0.0, ...)`` call, which also initialises the accelerations as ``simulate`` does) is timed
separately.

Usage: python run_jaxsph.py --resolution 20 [--problem poiseuille|tgv|cavity]
                            [--length 1] [--t-end 0.2] [--loop python|scan] [--tvf 0]
                            [--out /tmp/jaxsph.json]
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
import warnings

warnings.filterwarnings("ignore", message="scatter inputs have incompatible types")

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from omegaconf import OmegaConf  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _common as C  # noqa: E402
from jax_sph import partition  # noqa: E402
from jax_sph.case_setup import SimulationSetup  # noqa: E402
from jax_sph.defaults import set_defaults  # noqa: E402
from jax_sph.integrator import si_euler  # noqa: E402
from jax_sph.jax_md.partition import Sparse  # noqa: E402
from jax_sph.solver import WCSPH  # noqa: E402
from jax_sph.utils import Tag, pos_init_cartesian_2d  # noqa: E402


class WalledFromRest(SimulationSetup):
    """2-D walled set-ups started from rest; no wall normals (no free slip, "SPH" solver)."""

    def _box_size3D(self, n_walls):
        raise NotImplementedError("2-D benchmark")

    def _init_walls_2d(self):
        raise NotImplementedError("wall normals are not used (no free slip, SPH solver)")

    def _init_walls_3d(self):
        raise NotImplementedError

    def _init_velocity2D(self, r):
        return jnp.zeros_like(r)

    def _init_velocity3D(self, r):
        return jnp.zeros_like(r)


class Channel(WalledFromRest):
    """Body-force-driven channel: fluid 0 <= y - yw <= 1 (yw = n_walls dx), walls outside."""

    def _wall_band(self):
        return self.cfg.solver.n_walls * self.case.dx

    def _box_size2D(self, n_walls):
        return np.array([self.special.length, C.HEIGHT + 2 * n_walls * self.case.dx])

    def _init_pos2D(self, box_size, dx, n_walls):
        r = pos_init_cartesian_2d(box_size, dx)
        yw = n_walls * dx
        wall = (r[:, 1] < yw) | (r[:, 1] > box_size[1] - yw)
        tag = jnp.where(wall, Tag.SOLID_WALL, Tag.FLUID).astype(int)
        return r, tag

    def _external_acceleration_fn(self, r):
        yw = self._wall_band()
        top = C.HEIGHT + yw
        fluid = (r[:, 1] > yw) & (r[:, 1] < top)
        fx = jnp.where(fluid, self.case.g_ext_magnitude, 0.0)
        return jnp.stack([fx, jnp.zeros_like(fx)], axis=1)

    def _boundary_conditions_fn(self, state):
        wall = (state["tag"] == Tag.SOLID_WALL)[:, None]
        for k in ("u", "v", "dudt", "dvdt"):
            state[k] = jnp.where(wall, 0.0, state[k])
        return state


class TaylorGreen(SimulationSetup):
    """Periodic unit box, fluid only, the library's default Cartesian lattice."""

    def _box_size2D(self, n_walls):
        return np.array([1.0, 1.0])

    def _box_size3D(self, n_walls):
        raise NotImplementedError("2-D benchmark")

    def _init_walls_2d(self):
        pass

    def _init_walls_3d(self):
        pass

    def _init_velocity2D(self, r):
        x, y = r
        k = 2.0 * jnp.pi
        return jnp.array([-jnp.cos(k * x) * jnp.sin(k * y), jnp.sin(k * x) * jnp.cos(k * y)])

    def _init_velocity3D(self, r):
        raise NotImplementedError

    def _external_acceleration_fn(self, r):
        return jnp.zeros_like(r)

    def _boundary_conditions_fn(self, state):
        return state


class Cavity(WalledFromRest):
    """Lid-driven cavity: fluid in the unit square inside n_walls wall layers on every side."""

    def _box_size2D(self, n_walls):
        return np.ones(2) + 2 * n_walls * self.case.dx

    def _init_pos2D(self, box_size, dx, n_walls):
        r = pos_init_cartesian_2d(box_size, dx)
        lid = r[:, 1] > box_size[1] - n_walls * dx
        fluid = jnp.max(jnp.abs(r - jnp.asarray(box_size) / 2), axis=1) < 0.5
        tag = jnp.where(fluid, Tag.FLUID, Tag.SOLID_WALL)
        tag = jnp.where(lid, Tag.MOVING_WALL, tag).astype(int)
        return r, tag

    def _external_acceleration_fn(self, r):
        return jnp.zeros_like(r)

    def _boundary_conditions_fn(self, state):
        rest = (state["tag"] == Tag.SOLID_WALL)[:, None]
        lid = (state["tag"] == Tag.MOVING_WALL)[:, None]
        u_lid = jnp.array([C.CAVITY_LID_SPEED, 0.0])
        for k in ("u", "v"):
            state[k] = jnp.where(rest, 0.0, jnp.where(lid, u_lid, state[k]))
        for k in ("dudt", "dvdt"):
            state[k] = jnp.where(rest | lid, 0.0, state[k])
        return state


def base_cfg(name, resolution, t_end):
    """The library defaults with this benchmark's common settings (float64, CPU, 2-D, dx)."""
    cfg = set_defaults(OmegaConf.create({}))
    cfg.config = name  # only its base name is used (case name)
    cfg.dtype = "float64"
    cfg.gpu = -1
    cfg.case.dim = 2
    cfg.case.dx = 1.0 / resolution
    cfg.solver.t_end = float(t_end)
    return cfg


def make_cfg_cavity(resolution, t_end):
    cfg = base_cfg("ldc_bench.yaml", resolution, t_end)
    cfg.case.viscosity = 1.0 / C.CAVITY_RE  # library default 0.01 (Re = 100)
    cfg.case.u_ref = C.CAVITY_LID_SPEED
    cfg.solver.is_bc_trick = True
    cfg.eos.p_bg_factor = 0.01  # cases/ldc.yaml
    return cfg


def make_cfg_tgv(resolution, t_end, tvf):
    cfg = base_cfg("tgv_bench.yaml", resolution, t_end)
    cfg.case.viscosity = 1.0 / C.TGV_RE  # library default 0.01 (Re = 100)
    cfg.solver.tvf = float(tvf)
    return cfg


def make_cfg(resolution, length, t_end):
    cfg = base_cfg("channel_bench.yaml", resolution, t_end)
    cfg.case.viscosity = C.NU  # dynamic viscosity, rho_ref = 1
    cfg.case.u_ref = 1.0  # steady centreline speed
    cfg.case.c_ref_factor = 10.0
    cfg.case.g_ext_magnitude = C.FORCE
    cfg.case.special = OmegaConf.create({"length": float(length)})
    cfg.solver.is_bc_trick = True
    return cfg


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--resolution", type=int, default=20)
    ap.add_argument("--length", type=float, default=1.0)
    ap.add_argument("--t-end", type=float, default=0.2)
    ap.add_argument("--loop", choices=("python", "scan"), default="python")
    ap.add_argument("--out", default=None)
    ap.add_argument("--problem", choices=("poiseuille", "tgv", "cavity"), default="poiseuille")
    ap.add_argument("--tvf", type=float, default=0.0, help="transport velocity (tgv only)")
    a = ap.parse_args(argv)

    if a.problem == "tgv":
        cfg = make_cfg_tgv(a.resolution, a.t_end, a.tvf)
        case = TaylorGreen(cfg)
    elif a.problem == "cavity":
        cfg = make_cfg_cavity(a.resolution, a.t_end)
        case = Cavity(cfg)
    else:
        cfg = make_cfg(a.resolution, a.length, a.t_end)
        case = Channel(cfg)
    (cfg, box_size, state, g_ext_fn, bc_fn, nw_fn, eos_fn, key, displacement_fn,
     shift_fn) = case.initialize()
    dt = float(cfg.solver.dt)
    n_steps = int(math.ceil(a.t_end / dt - 1e-9))
    solver = WCSPH(
        displacement_fn, eos_fn, g_ext_fn, cfg.case.dx, cfg.case.dim, dt, cfg.case.c_ref,
        cfg.solver.eta_limiter, cfg.solver.name, cfg.kernel.name, cfg.solver.is_bc_trick,
        cfg.solver.density_evolution, cfg.solver.artificial_alpha, cfg.solver.free_slip,
        cfg.solver.density_renormalize, cfg.solver.heat_conduction)
    forward = solver.forward_wrapper()
    neighbor_fn = partition.neighbor_list(
        displacement_fn, box_size, r_cutoff=solver._kernel_fn.cutoff, backend=cfg.nl.backend,
        capacity_multiplier=1.25, mask_self=False, format=Sparse,
        num_particles_max=state["r"].shape[0], num_partitions=cfg.nl.num_partitions,
        pbc=np.array(cfg.case.pbc))
    num_particles = int((state["tag"] != Tag.PAD_VALUE).sum())
    neighbors = neighbor_fn.allocate(state["r"], num_particles=num_particles)
    advance = jax.jit(si_euler(cfg.solver.tvf, forward, shift_fn, bc_fn, nw_fn))

    t0 = time.perf_counter()
    state, neighbors = advance(0.0, state, neighbors)  # compile + initial accelerations
    jax.block_until_ready(state["v"])
    t_compile = time.perf_counter() - t0
    reallocs = 0

    if a.loop == "python":
        with C.Timer() as tm:
            for _ in range(n_steps):
                state_, neighbors_ = advance(dt, state, neighbors)
                if neighbors_.did_buffer_overflow:  # as jax_sph.simulate does
                    reallocs += 1
                    neighbors = neighbor_fn.allocate(state["r"], num_particles=num_particles)
                    state, neighbors = advance(dt, state, neighbors)
                else:
                    state, neighbors = state_, neighbors_
            jax.block_until_ready(state["u"])
        scan_compile = 0.0
    else:
        def roll(state, neighbors):
            def body(c, _):
                s, nb = c
                s, nb = advance(dt, s, nb)
                return (s, nb), nb.did_buffer_overflow
            (s, nb), ovf = jax.lax.scan(body, (state, neighbors), None, length=n_steps)
            return s, nb, jnp.any(ovf)

        roll = jax.jit(roll)
        s_init, nb_init = state, neighbors
        for _ in range(4):
            t0 = time.perf_counter()
            compiled = roll.lower(s_init, nb_init).compile()
            scan_compile = time.perf_counter() - t0
            with C.Timer() as tm:
                s, nb, ovf = compiled(s_init, nb_init)
                jax.block_until_ready(s["u"])
            if not bool(ovf):
                break
            reallocs += 1
            nb_init = neighbor_fn.allocate(s_init["r"], num_particles=num_particles,
                                           extra_capacity=16 * reallocs)
        else:
            raise RuntimeError("neighbour buffer keeps overflowing")
        state = s
    t_final = n_steps * dt

    tag = np.asarray(state["tag"])
    fluid = tag == Tag.FLUID
    r = np.asarray(state["r"])[fluid]
    u = np.asarray(state["u"])[fluid]
    if not np.all(np.isfinite(u)):
        raise RuntimeError("non-finite velocity")
    if a.problem == "tgv":
        err = C.tgv_errors(r, u, t_final)
        scheme = (f"WCSPH ('SPH' solver, Tait gamma=1, density summation, tvf={a.tvf:g}, "
                  "QSK h=dx; cases/tgv.yaml settings)")
    elif a.problem == "cavity":
        off = cfg.solver.n_walls * cfg.case.dx  # the cavity is [off, off + 1]^2 in the box
        wall = (tag == Tag.SOLID_WALL) | (tag == Tag.MOVING_WALL)
        err = C.cavity_errors(r - off, u, np.asarray(state["r"])[wall] - off,
                              np.asarray(state["u"])[wall], cfg.case.dx)
        scheme = ("WCSPH ('SPH' solver, Tait gamma=1, density summation, tvf=0, "
                  "p_bg_factor=0.01, Adami 2012 wall BC, QSK h=dx; cases/ldc.yaml settings, "
                  "dt by the library rule)")
    else:
        yw = cfg.solver.n_walls * cfg.case.dx
        err = C.l2_error(r[:, 1] - yw, u[:, 0], t_final)
        scheme = ("WCSPH ('SPH' solver, Tait gamma=1, density summation, "
                  "Adami 2012 wall BC, QSK h=dx)")
    n = int(len(tag))
    rec = dict(
        code="jax-sph", problem=a.problem, scheme=scheme, loop=a.loop, resolution=a.resolution,
        dx=cfg.case.dx, length=a.length, t_end=a.t_end, t_final=t_final,
        n_fluid=int(fluid.sum()), n_wall=int(n - fluid.sum()), n_particles=n, steps=n_steps,
        dt_mean=dt, c_ref=float(cfg.case.c_ref), compile_seconds=t_compile + scan_compile,
        wall_seconds=tm.seconds, sim_time_per_wall_second=t_final / tm.seconds,
        particle_steps_per_second=n * n_steps / tm.seconds,
        load_before=tm.load_before, load_after=tm.load_after, neighbour_reallocations=reallocs,
        timing=("python loop of jit(advance), one dispatch per step (the library's driver "
                "pattern)" if a.loop == "python" else "one jit(lax.scan) of advance")
        + "; compile excluded",
        precision="float64" if state["u"].dtype == jnp.float64 else str(state["u"].dtype),
        machine=C.machine(), versions=C.versions(["jax-sph", "jax", "jaxlib", "numpy"]),
        jax_backend=jax.default_backend(), **err)
    C.emit(rec, a.out)


if __name__ == "__main__":
    main()
