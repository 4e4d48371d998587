"""Figures from an output folder (host only, matplotlib with the Agg backend)."""

from __future__ import annotations

import json
import os

import h5py
import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_bodies(out_dir, path=None):
    """Height and vertical velocity of every body against time (y, u_y in 2-D; z, u_z in 3-D)
    -> ``out_dir/bodies.png``. Returns the path or None."""
    h5 = os.path.join(out_dir, "output.h5")
    with h5py.File(h5, "r") as f:
        t = f["bodies/t"][()]
        three_d = "z" in f["bodies"]
        y = f["bodies/z" if three_d else "bodies/y"][()]
        v = f["bodies/w" if three_d else "bodies/v"][()]
    up = "z" if three_d else "y"
    if y.ndim != 2 or y.shape[1] == 0 or len(t) == 0:
        return None
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for b in range(y.shape[1]):
        ax[0].plot(t, y[:, b], label=f"body {b}")
        ax[1].plot(t, v[:, b], label=f"body {b}")
    ax[0].set(xlabel="t", ylabel=f"{up} (centre)")
    ax[1].set(xlabel="t", ylabel=f"u_{up} (centre)")
    for a in ax:
        a.grid(alpha=0.3)
    if y.shape[1] <= 8:
        ax[0].legend()
    fig.tight_layout()
    path = path or os.path.join(out_dir, "bodies.png")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_frame(out_dir, frame=-1, path=None):
    """Particles of one frame coloured by speed, solids in black -> ``out_dir/frame.png``; in 3-D
    the x-z slice of the particles within one spacing of the middle plane in y."""
    h5 = os.path.join(out_dir, "output.h5")
    with h5py.File(h5, "r") as f:
        r = f["frames/position"][frame]
        u = f["frames/velocity"][frame]
        t = f["frames/time"][frame]
        kind = f["particles/kind"][()]
        dp = json.loads(f.attrs["case"]).get("dp") if "case" in f.attrs else None
    plt = _plt()
    speed = np.linalg.norm(u, axis=1)
    title = f"t = {t:.3f}"
    if r.shape[1] == 3:
        mid = 0.5 * (r[:, 1].min() + r[:, 1].max())
        half = dp if dp else 0.05 * np.ptp(r[:, 1])
        sel = np.abs(r[:, 1] - mid) < half
        r, speed, kind = r[sel][:, [0, 2]], speed[sel], kind[sel]
        title += f", slice |y - {mid:.3g}| < {half:.3g} (x, z)"
    ext = np.ptp(r, axis=0)
    fig, ax = plt.subplots(figsize=(4 + 4 * ext[0] / max(ext[1], 1e-9), 6))
    s = max(0.2, 2e4 / len(r))
    fl = kind == 0
    sc = ax.scatter(r[fl, 0], r[fl, 1], c=speed[fl], s=s, cmap="viridis", linewidths=0)
    ax.scatter(r[kind == 1, 0], r[kind == 1, 1], c="0.6", s=s, linewidths=0)
    ax.scatter(r[kind == 2, 0], r[kind == 2, 1], c="k", s=s, linewidths=0)
    fig.colorbar(sc, ax=ax, label="|u|")
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    path = path or os.path.join(out_dir, "frame.png")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_series(out_dir, path=None):
    """Time step, CG residual and max divergence against time -> ``out_dir/series.png``."""
    h5 = os.path.join(out_dir, "output.h5")
    with h5py.File(h5, "r") as f:
        s = {k: f["series"][k][()] for k in f["series"]}
    if len(s["t"]) == 0:
        return None
    plt = _plt()
    fig, ax = plt.subplots(1, 3, figsize=(12, 3.5))
    ax[0].semilogy(s["t"], s["dt"])
    ax[0].set(xlabel="t", ylabel="dt")
    ax[1].semilogy(s["t"], np.maximum(s["cg_residual"], 1e-300))
    ax[1].set(xlabel="t", ylabel="CG relative residual")
    ax[2].semilogy(s["t"], np.maximum(s["div_max"], 1e-300))
    ax[2].set(xlabel="t", ylabel="max |div u| (fluid)")
    fig.tight_layout()
    path = path or os.path.join(out_dir, "series.png")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_all(out_dir):
    """Every figure the output supports; returns the list of paths written."""
    paths = [plot_bodies(out_dir), plot_frame(out_dir), plot_series(out_dir)]
    return [p for p in paths if p]
