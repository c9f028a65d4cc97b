"""Matplotlib figures of particles and histories (Agg only: nothing is ever shown).

    save_snapshot_png("drop.png", result.state, result.scene, history=result.history)

Figures are made with `matplotlib.figure.Figure` directly, never through pyplot, so these
functions neither open windows nor change the pyplot backend of a notebook using them.
"""
from __future__ import annotations

import math

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

WALL_COLOUR = "0.6"
MAX_ARROWS = 1500


def phase_colour(k: int):
    """Colour of fluid phase ``k`` (0-based)."""
    return colormaps["tab10"](k % 10)


def _new_axes(ax, figsize=(5.0, 5.0)):
    if ax is not None:
        return ax
    return Figure(figsize=figsize).subplots()


def _marker_size(ax, n: int) -> float:
    """Point area (pt²) so that ~n points roughly tile the axes without hiding each other."""
    width_pt = ax.figure.get_figwidth() * 72.0 * 0.8
    return float(np.clip((width_pt / math.sqrt(max(n, 1))) ** 2 * 0.6, 0.05, 30.0))


def arrow_subset(n: int, max_arrows: int = MAX_ARROWS) -> np.ndarray:
    """Indices of an evenly strided subset of ``range(n)`` with at most ``max_arrows`` entries."""
    stride = max(1, math.ceil(n / max_arrows))
    return np.arange(0, n, stride)


def plot_particles(state, scene, ax=None, arrows=True):
    """Particles as points coloured by phase (walls grey), optional velocity arrows, equal aspect.

    In 3-D the x–y projection is drawn. At most ~1500 arrows are drawn (an even subset of the
    fluid particles). Returns the axes.
    """
    ax = _new_axes(ax)
    x = np.asarray(state.position)
    phase = np.asarray(scene.particles.phase)
    wall = np.asarray(scene.particles.is_wall)
    size = _marker_size(ax, len(x))
    if wall.any():
        ax.scatter(x[wall, 0], x[wall, 1], s=size, c=WALL_COLOUR, marker="s", linewidths=0, label="wall")
    for k in range(scene.model.n_phases):
        sel = (phase == k) & ~wall
        if sel.any():
            ax.scatter(x[sel, 0], x[sel, 1], s=size, color=phase_colour(k), linewidths=0, label=f"phase {k + 1}")
    v = np.asarray(state.velocity)[~wall]
    if arrows:
        _velocity_arrows(ax, x[~wall], v)
    lo, hi = scene.model.domain.lo, scene.model.domain.hi
    ax.set_xlim(min(lo[0], x[:, 0].min()), max(hi[0], x[:, 0].max()))
    ax.set_ylim(min(lo[1], x[:, 1].min()), max(hi[1], x[:, 1].max()))
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    u_max = float(np.sqrt(np.sum(v**2, axis=-1)).max()) if len(v) else 0.0
    ax.set_title(f"t = {float(state.time):.4g},  |u|max = {u_max:.3g}", fontsize=10)
    return ax


def _velocity_arrows(ax, x: np.ndarray, v: np.ndarray):
    """Quiver of a subset of the velocities; skipped when all are zero."""
    speed = np.sqrt(np.sum(v**2, axis=-1))
    if len(v) == 0 or not np.isfinite(speed).all() or speed.max() == 0:
        return
    idx = arrow_subset(len(x))
    ax.quiver(x[idx, 0], x[idx, 1], v[idx, 0], v[idx, 1], color="k", width=0.002, alpha=0.8)


def plot_history(history, ax=None):
    """Kinetic energy of each phase against time, log y (non-positive values are not drawn)."""
    ax = _new_axes(ax)
    t = np.asarray(history["t"])
    energy = np.asarray(history["kinetic_energy"])
    energy = energy.reshape(len(t), -1)
    for k in range(energy.shape[1]):
        e = np.where(energy[:, k] > 0, energy[:, k], np.nan)
        ax.plot(t, e, color=phase_colour(k), label=f"phase {k + 1}")
    if np.any(energy > 0):
        ax.set_yscale("log")
    ax.set_xlabel("t")
    ax.set_ylabel("kinetic energy")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    return ax


def save_snapshot_png(path, state, scene, title="", history=None, dpi=120):
    """Write a PNG: the particles, and beside them the kinetic-energy history when
    ``history`` is given. Returns the path."""
    panels = 2 if history is not None and len(history.get("t", ())) else 1
    fig = Figure(figsize=(5.5 * panels, 5.0))
    axes = np.atleast_1d(fig.subplots(1, panels))
    plot_particles(state, scene, ax=axes[0])
    if panels == 2:
        plot_history(history, ax=axes[1])
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    return path
