"""Provenance of a result: the source revision and the machine it was computed on.

Contract: ``git_info(root)`` and ``machine_info()`` return small JSON-serialisable dicts for the
benchmark and experiment scripts to store next to their numbers. Neither raises: a missing git is
reported in the dict. ``machine_info`` imports JAX, so call it after the precision is set.
"""

from __future__ import annotations

import os
import platform
import socket
import subprocess
import sys

# the rigid-body fix (eqs 9-10 about the centre of the current weights 1/psi, not the carried
# reference point); experiment runs that recorded no jsph_commit were made before it
RIGID_FIX = "665a1e1"


def code_label(info) -> str:
    """The solver revision of an experiment run (its JSON ``info``): the first 7 characters of
    its ``jsph_commit``, or 'before 665a1e1' for a run that recorded none."""
    commit = info.get("jsph_commit")
    return commit[:7] if commit else f"before {RIGID_FIX}"


def git_info(root, paths=("jsph",)):
    """Commit of the checkout at ``root`` and whether ``paths`` (the solver) have uncommitted
    changes: ``commit``, ``jsph_dirty``, ``jsph_status`` (``git status --porcelain`` lines)."""

    def git(*args):
        return subprocess.run(["git", *args], cwd=root, capture_output=True, text=True,
                              check=True).stdout.strip()

    try:
        commit = git("rev-parse", "HEAD")
        dirty = git("status", "--porcelain", "--", *paths)
        return dict(commit=commit, jsph_dirty=bool(dirty), jsph_status=dirty.splitlines())
    except Exception as e:  # noqa: BLE001 - provenance must never stop a run
        return dict(commit=None, error=str(e))


def machine_info():
    """Platform, CPUs, Python/JAX/jaxlib versions, backend, device kind and the x64 flag."""
    import jax

    try:
        import jaxlib

        jaxlib_version = jaxlib.__version__
    except Exception:  # noqa: BLE001
        jaxlib_version = None
    devices = jax.devices()
    affinity = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else None
    return dict(
        platform=platform.platform(), processor=platform.processor(), machine=platform.machine(),
        hostname=socket.gethostname(), cpu_count=os.cpu_count(),
        cpu_affinity=len(affinity) if affinity is not None else None,
        python=sys.version.split()[0], jax=jax.__version__, jaxlib=jaxlib_version,
        backend=jax.default_backend(), device_kind=devices[0].device_kind if devices else None,
        devices=[str(d) for d in devices], x64=bool(jax.config.read("jax_enable_x64")),
        xla_flags=os.environ.get("XLA_FLAGS", ""),
    )
