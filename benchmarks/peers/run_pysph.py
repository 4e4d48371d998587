"""PySPH on the peer benchmarks (see README.md): Poiseuille start-up and the Taylor-Green vortex.

Set-up (H = 1, nu = 1, F = 8: steady centreline speed Vmax = 1, Re = 1), laid out the way PySPH's
own ``pysph/examples/poiseuille.py`` lays out its channel: fluid on the lattice (i + 1/2) dx inside
0 < y < H, five wall layers (ghost extent 5 dx) below y = 0 and above y = H, periodic in x via
``DomainManager(periodic_in_x=True)``, quintic spline with h = dx, rho0 = 1.

Schemes (PySPH's ``pysph.sph.scheme`` / ``pysph.sph.isph.sisph`` classes):
* ``tvf``  : ``TVFScheme`` - the transport-velocity WCSPH formulation that the Poiseuille example
             uses (summation density, Adami wall BC, PEC integrator with TransportVelocityStep),
             c0 = 10 Vmax, p0 = pb = c0^2 rho0; dt as in that example:
             min(0.25 h/(c0 + Vmax), 0.125 h^2/nu, 0.25 sqrt(h/F)); ``--viscous-dt 0.25``
             replaces 0.125 by jax-sph's 0.25 (both codes then step at 0.25 dx^2 here).
* ``sisph``: ``SISPHScheme`` (shifted incompressible SPH, GTVF, internal flow, periodic ghosts) with
             the options its periodic Taylor-Green example uses; dt as in that example for the
             ISPH schemes: min(0.25 h/Vmax, 0.125 h^2/nu, 0.25 sqrt(h/F)). The wall normals that
             the scheme computes by an SPH sum over the solid alone (no periodic images, and a
             5-layer slab has two faces, so they are skewed at the end columns and cancel or
             flip inside the slab) are replaced by the exact channel normals, +y on the bottom
             wall and -y on the top wall (the scheme's solid-to-fluid convention).

Timing: ``Application.setup()`` (which generates and compiles the Cython code; cached across
runs) is reported as ``compile_seconds``; the timed part is ``solver.solve()`` alone, output
disabled. Serial unless ``--openmp`` (then OMP_NUM_THREADS threads).

``--problem tgv``: PySPH's own example application ``pysph.examples.taylor_green.TaylorGreen``
run unchanged with ``--nx R --re 100 --scheme tvf|sisph`` (its defaults otherwise: lattice start,
no perturbation, hdx = 1, quintic spline, c0 = 10 U, dt = min(0.25 h/(c0 + U), 0.125 h^2/nu) for
TVF and 0.25 h/U in the CFL part for SISPH); only its hard-coded end time (tf = 2) is replaced by
--t-end, and the timing and error measurement wrap it as for the channel.

``--problem cavity``: PySPH's own example application ``pysph.examples.cavity.LidDrivenCavity``
run unchanged with ``--nx R --re 100 --scheme tvf|edac`` (its two schemes: TVFScheme, the
default, and EDACScheme; hdx = 1, quintic spline, c0 = 10 Umax, p0 = pb = c0^2, five ghost layers
on every side, the solid rows above y = 1 (corner blocks included) moving at u = 1,
dt = min(0.25 h/(c0 + Umax), 0.125 h^2/nu)); only its end time (tf = 10, set in
consume_user_options) is replaced by --t-end (compare.py's default for the cavity is also 10).

Usage: python run_pysph.py --resolution 20 [--problem poiseuille|tgv|cavity]
                           [--length 1] [--t-end 0.2] [--scheme tvf|sisph|edac] [--openmp]
                           [--out /tmp/pysph.json]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import _common as C  # noqa: E402
from pysph.base.kernels import QuinticSpline  # noqa: E402
from pysph.base.nnps import DomainManager  # noqa: E402
from pysph.base.utils import get_particle_array  # noqa: E402
from pysph.solver.application import Application  # noqa: E402
from pysph.sph.isph.sisph import SISPHScheme  # noqa: E402
from pysph.sph.scheme import TVFScheme  # noqa: E402

N_WALL_LAYERS = 5
HDX = 1.0


class Channel(Application):
    bench: dict = {}  # set by main() before the Application is constructed

    def consume_user_options(self):
        b = self.bench
        self.dx = 1.0 / b["resolution"]
        self.h0 = HDX * self.dx
        self.L = b["length"]
        self.rho0 = 1.0
        self.nu = C.NU
        self.vmax = C.FORCE * C.HEIGHT**2 / (8.0 * C.NU)
        self.fx = C.FORCE
        self.c0 = 10.0 * self.vmax
        self.p0 = self.c0**2 * self.rho0
        u_cfl = self.vmax if b["scheme"] == "sisph" else self.c0 + self.vmax
        self.dt = min(0.25 * self.h0 / u_cfl, b["viscous_dt"] * self.h0**2 / self.nu,
                      0.25 * np.sqrt(self.h0 / self.fx))

    def create_scheme(self):
        if self.bench["scheme"] == "tvf":
            return TVFScheme(["fluid"], ["channel"], dim=2, rho0=1.0, c0=10.0, nu=C.NU,
                             p0=100.0, pb=100.0, h0=1.0, gx=C.FORCE)
        return SISPHScheme(["fluid"], ["channel"], dim=2, nu=C.NU, rho0=1.0, c0=10.0,
                           alpha=0.0, gx=C.FORCE, has_ghosts=True, pref=100.0,
                           rho_cutoff=0.2, internal_flow=True, gtvf=True)

    def configure_scheme(self):
        s = self.scheme
        if self.bench["scheme"] == "tvf":
            s.configure(h0=self.h0, nu=self.nu, c0=self.c0, p0=self.p0, pb=self.p0)
        else:
            s.configure(nu=self.nu, c0=self.c0, pref=self.p0)
        s.configure_solver(kernel=QuinticSpline(dim=2), tf=self.bench["t_end"], dt=self.dt,
                           pfreq=10**9)

    def create_domain(self):
        return DomainManager(xmin=0.0, xmax=self.L, periodic_in_x=True)

    def create_particles(self):
        dx, L, H = self.dx, self.L, C.HEIGHT
        xs = np.arange(dx / 2, L, dx)
        fx, fy = [a.ravel() for a in np.meshgrid(xs, np.arange(dx / 2, H, dx))]
        ext = N_WALL_LAYERS * dx
        top = np.arange(H + dx / 2, H + ext, dx)
        bot = np.arange(-dx / 2, -ext, -dx)
        wx, wy = [a.ravel() for a in np.meshgrid(xs, np.concatenate([top, bot]))]
        vol = dx * dx
        fluid = get_particle_array(name="fluid", x=fx, y=fy, m=vol * self.rho0, h=self.h0,
                                   rho=self.rho0)
        channel = get_particle_array(name="channel", x=wx, y=wy, m=vol * self.rho0,
                                     h=self.h0, rho=self.rho0)
        if self.bench["scheme"] == "sisph":
            fluid.add_property("gid")
            fluid.gid[:] = np.arange(fluid.get_number_of_particles())
        self.scheme.setup_properties([fluid, channel])
        for pa in (fluid, channel):
            if "V" in pa.properties:
                pa.V[:] = 1.0 / vol
        if "normal" in channel.properties:
            # exact channel normals in the scheme's convention: ComputeNormals takes
            # -sum_j V_j grad W_ij over the solid, which at the fluid-facing face of a wall
            # points from the solid into the fluid (+y on the bottom wall, -y on the top one)
            n = np.zeros((len(wy), 3))
            n[:, 1] = np.where(wy > H, -1.0, 1.0)
            channel.normal[:] = n.ravel()
        self.n_fluid = fluid.get_number_of_particles()
        self.n_wall = channel.get_number_of_particles()
        return [fluid, channel]


def tgv_app_class(t_end):
    """PySPH's Taylor-Green example with its end time set to ``t_end``."""
    from pysph.examples import taylor_green as example

    class TGVBench(example.TaylorGreen):
        def consume_user_options(self):
            super().consume_user_options()
            self.tf = t_end  # the example hard-codes tf = 2
            self.c0 = example.c0  # the example's module-level sound speed, for the record

    return TGVBench


def cavity_app_class(t_end):
    """PySPH's lid-driven cavity example with its end time set to ``t_end``."""
    from pysph.examples import cavity as example

    class CavityBench(example.LidDrivenCavity):
        def configure_scheme(self):
            self.tf = t_end  # consume_user_options hard-codes tf = 10
            self.c0 = example.c0  # the example's module-level sound speed, for the record
            super().configure_scheme()

    return CavityBench


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--resolution", type=int, default=20)
    ap.add_argument("--length", type=float, default=1.0)
    ap.add_argument("--t-end", type=float, default=0.2)
    ap.add_argument("--scheme", choices=("tvf", "sisph", "edac"), default="tvf",
                    help="edac: the cavity only")
    ap.add_argument("--openmp", action="store_true")
    ap.add_argument("--out", default=None)
    ap.add_argument("--problem", choices=("poiseuille", "tgv", "cavity"), default="poiseuille")
    ap.add_argument("--viscous-dt", type=float, default=0.125,
                    help="factor C of the viscous limit C h^2/nu (poiseuille; the example's "
                    "0.125, jax-sph's rule is 0.25)")
    a = ap.parse_args(argv)
    if not 0.0 < a.viscous_dt <= 0.5:
        ap.error(f"--viscous-dt must be in (0, 0.5], got {a.viscous_dt}")

    outdir = tempfile.mkdtemp(prefix="pysph_bench_")
    args = ["--disable-output", "-q", "-d", outdir]
    if a.problem == "tgv":
        app = tgv_app_class(a.t_end)(fname="tgv_bench", output_dir=outdir)
        args += ["--nx", str(a.resolution), "--re", str(C.TGV_RE), "--scheme", a.scheme]
    elif a.problem == "cavity":
        if a.scheme == "sisph":
            ap.error("PySPH's cavity example has the schemes tvf and edac")
        app = cavity_app_class(a.t_end)(fname="cavity_bench", output_dir=outdir)
        args += ["--nx", str(a.resolution), "--re", str(C.CAVITY_RE), "--scheme", a.scheme]
    else:
        Channel.bench = dict(resolution=a.resolution, length=a.length, t_end=a.t_end,
                             scheme=a.scheme, viscous_dt=a.viscous_dt)
        app = Channel(fname="channel_bench", output_dir=outdir)
    if a.openmp:
        args.append("--openmp")
    t0 = time.perf_counter()
    app.setup(args)
    t_setup = time.perf_counter() - t0
    solver = app.solver
    with C.Timer() as tm:
        solver.solve(False)
    steps = int(solver.count)
    t_final = float(solver.t)

    fluid = [pa for pa in app.particles if pa.name == "fluid"][0]
    y, ux = fluid.y.copy(), fluid.u.copy()
    if not np.all(np.isfinite(ux)) or not np.all(np.isfinite(fluid.v)):
        raise RuntimeError("non-finite velocity")
    if a.problem == "tgv":
        real = fluid.tag == 0  # the periodic ghost copies (tag != 0) are left out
        err = C.tgv_errors(np.stack([fluid.x[real], y[real]], 1),
                           np.stack([ux[real], fluid.v[real]], 1), t_final)
        app.n_fluid, app.n_wall = int(real.sum()), 0
    elif a.problem == "cavity":
        solid = [pa for pa in app.particles if pa.name == "solid"][0]
        err = C.cavity_errors(np.stack([fluid.x, y], 1), np.stack([ux, fluid.v], 1),
                              np.stack([solid.x, solid.y], 1), np.stack([solid.u, solid.v], 1),
                              app.dx)
        app.n_fluid = fluid.get_number_of_particles()
        app.n_wall = solid.get_number_of_particles()
    else:
        err = C.l2_error(y, ux, t_final)
    n = app.n_fluid + app.n_wall
    from compyle.config import get_config

    rec = dict(
        code="pysph", problem=a.problem, scheme={"tvf": "TVFScheme (transport-velocity WCSPH)",
                              "sisph": "SISPHScheme (shifted incompressible SPH, GTVF)",
                              "edac": "EDACScheme (entropically damped artificial "
                                      "compressibility)"}[a.scheme],
        scheme_key=a.scheme, resolution=a.resolution, dx=app.dx, length=a.length,
        t_end=a.t_end, t_final=t_final, n_fluid=int(app.n_fluid), n_wall=int(app.n_wall),
        n_particles=int(n), steps=steps, dt=app.dt,
        viscous_dt_factor=a.viscous_dt if a.problem == "poiseuille" else None,
        dt_mean=t_final / steps, c0=app.c0,
        compile_seconds=t_setup, compile_note="Application.setup(): code generation + Cython "
        "compile (cached in ~/.pysph after the first run) + particle set-up",
        wall_seconds=tm.seconds, sim_time_per_wall_second=t_final / tm.seconds,
        particle_steps_per_second=n * steps / tm.seconds,
        load_before=tm.load_before, load_after=tm.load_after,
        openmp=bool(get_config().use_openmp), omp_threads=os.environ.get("OMP_NUM_THREADS"),
        timing="solver.solve() only, output disabled",
        precision="float64 (PySPH default double)", machine=C.machine(),
        versions=C.versions(["pysph", "compyle", "cyarray", "Cython", "numpy", "mako"]), **err)
    C.emit(rec, a.out)


if __name__ == "__main__":
    main()
