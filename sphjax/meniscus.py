"""The meniscus in a slot between two vertical plates (2-D): raised area, rise height, angles.

All functions take ``(state, scene)`` like the other observables and read the slot from
``scene.info["slot"]`` (written by `sphjax.scenes.capillary.capillary_rise`): the plates' inner
faces at x = ``left`` and ``right`` (the slot of width d = right − left, its centre ``centre``),
the height ``reference`` (a height inside the slot, below any meniscus and above the plates'
bottom ends), and the far band ``far`` ± ``far_width``/2 in x (half a period from the slot)
where the reservoir's level is measured. The liquid is fluid phase 0 (user phase 1). Every
quantity is an area from the particle volumes V_i = m_i/ρ_i, summed over fixed bands of x
(static on the host), so the functions are jittable with the scene closed over
(``jax.jit(functools.partial(fn, scene=scene))``); they change by a particle's volume when a
particle crosses a band's edge, so they are not differentiable there.

* `reservoir_level` — the far level y_∞: the liquid area in the far band over its width (the
  liquid stands on the floor y = 0).
* `column_heights` — the liquid's height in columns of x: y_ref + (liquid area above y_ref)/width.
* `raised_area` — the liquid area in the slot above y_∞, A = A_slot(y > y_ref) − d (y_∞ − y_ref);
  compare with `theory.capillary_rise_area` = 2σ cos θ/(Δρ g).
* `rise_height` — the meniscus at the slot's centre above y_∞ (a column of width d/5 about the centre).
* `meniscus_angles` — θ at the left and right plate ``[2]`` (degrees, inside the liquid), from a
  circle fitted to the (hat-averaged) liquid heights across the slot (the meniscus is an arc at
  small Bond number and close to one up to Bo ~ 1): cos θ = n_i·n_w with n_i the interface
  normal out of the liquid and n_w the plate's normal into the slot, i.e. θ = 90° − atan(y') at
  the right plate and 90° + atan(y') at the left one, y' = dy/dx of the circle at the face.
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .model import Scene, State

__all__ = ["reservoir_level", "column_heights", "raised_area", "rise_height", "meniscus_angles", "OBSERVABLES"]


def _slot(scene: Scene) -> dict:
    slot = scene.info.get("slot")
    if slot is None:
        raise ValueError(f"scene '{scene.info.get('name')}' has no info['slot'] (build it with scenes.capillary_rise)")
    return slot


def _liquid(state: State, scene: Scene):
    """Positions ``[N_l, 2]`` and volumes V_i = m_i/ρ_i ``[N_l]`` of the liquid (fluid phase 0)."""
    liquid = np.flatnonzero((np.asarray(scene.particles.phase) == 0) & ~np.asarray(scene.particles.is_wall))
    return state.position[liquid], scene.particles.mass[liquid] / state.density[liquid]


def _band_area(x, volume, lo: float, hi: float, period: float | None, above=None):
    """Σ V_i over the particles with lo <= x_i < hi (x taken modulo ``period`` about lo when
    periodic) and, if given, y above ``above``."""
    s = x[:, 0] - lo
    if period is not None:
        s = jnp.mod(s, period)
    inside = (s >= 0.0) & (s < hi - lo)
    if above is not None:
        inside &= x[:, 1] > above
    return jnp.sum(jnp.where(inside, volume, 0.0))


def _period(scene: Scene):
    domain = scene.model.domain
    return float(domain.hi[0] - domain.lo[0]) if domain.periodic[0] else None


def reservoir_level(state: State, scene: Scene):
    """The far reservoir level y_∞: liquid area in the band ``far`` ± ``far_width``/2 over its width."""
    slot = _slot(scene)
    x, volume = _liquid(state, scene)
    half = 0.5 * slot["far_width"]
    return _band_area(x, volume, slot["far"] - half, slot["far"] + half, _period(scene)) / slot["far_width"]


def column_heights(state: State, scene: Scene, edges):
    """Liquid heights ``[K]`` in the columns between consecutive x ``edges`` ``[K + 1]`` (inside
    the slot): y_ref + (liquid area above y_ref in the column)/(its width)."""
    slot = _slot(scene)
    x, volume = _liquid(state, scene)
    edges = np.asarray(edges, dtype=float)
    areas = jnp.stack([_band_area(x, volume, lo, hi, None, above=slot["reference"])
                       for lo, hi in zip(edges[:-1], edges[1:])])
    return slot["reference"] + areas / jnp.asarray(np.diff(edges), areas.dtype)


def raised_area(state: State, scene: Scene):
    """Liquid area per unit depth in the slot above the far level: A_slot(y > y_ref) − d (y_∞ − y_ref)."""
    slot = _slot(scene)
    x, volume = _liquid(state, scene)
    in_slot = _band_area(x, volume, slot["left"], slot["right"], None, above=slot["reference"])
    return in_slot - (slot["right"] - slot["left"]) * (reservoir_level(state, scene) - slot["reference"])


def rise_height(state: State, scene: Scene):
    """The meniscus at the slot's centre above the far level: the liquid height of the central
    column (width d/5) minus y_∞."""
    slot = _slot(scene)
    w = 0.1 * (slot["right"] - slot["left"])
    centre = column_heights(state, scene, [slot["centre"] - w, slot["centre"] + w])[0]
    return centre - reservoir_level(state, scene)


def _wall_slopes(heights, x, walls):
    """Slopes dy/dx at the walls x = ``walls`` ``(x_l, x_r)`` of the circle through the points
    (x_k, y_k), fitted algebraically (Kåsa: x² + y² + a x + b y + c = 0 by linear least squares,
    heights relative to their mean): at the circle's point y_w above each wall nearest the
    outermost height on that side, y' = −(2 x_w + a)/(2 y_w + b) (±inf where the circle does not
    reach the wall: a vertical tangent)."""
    x = jnp.asarray(x, heights.dtype)
    y = heights - jnp.mean(heights)
    a, b, c = jnp.linalg.lstsq(jnp.stack([x, y, jnp.ones_like(x)], axis=-1), -(x * x + y * y))[0]
    slopes = []
    for x_w, y_end in zip(walls, (y[0], y[-1])):
        root = jnp.sqrt(jnp.maximum(0.25 * (a * a + b * b) - c - (x_w + 0.5 * a) ** 2, 0.0))
        upper, lower = -0.5 * b + root, -0.5 * b - root
        y_w = jnp.where(jnp.abs(upper - y_end) < jnp.abs(lower - y_end), upper, lower)
        slopes.append(-(2.0 * x_w + a) / (2.0 * y_w + b))
    return slopes


def _hat_heights(state: State, scene: Scene, distance, wall: float, inward: float):
    """Liquid heights at the ``distance``s ``[K]`` from the plate face x = ``wall`` (``inward`` = ±1
    toward the slot): y_ref + Σ V_i Λ((x_i − x_k)/w)/w over the liquid above y_ref, with the hat
    Λ(u) = max(0, 1 − |u|) of half-width w = 2Δx (on a lattice of spacing Δx its samples sum to
    exactly 1, so a staircase of lattice columns is averaged to its local mean height)."""
    slot = _slot(scene)
    x, volume = _liquid(state, scene)
    w = 2.0 * float(scene.model.dx)
    centres = wall + inward * jnp.asarray(distance, x.dtype)
    hat = jnp.maximum(0.0, 1.0 - jnp.abs(x[None, :, 0] - centres[:, None]) / w)  # [K, N_l]
    above = x[:, 1] > slot["reference"]
    return slot["reference"] + jnp.sum(jnp.where(above, volume, 0.0) * hat, axis=-1) / w


def meniscus_angles(state: State, scene: Scene):
    """θ at the left and the right plate ``[2]`` in degrees (inside the liquid): a circle fitted
    (`_wall_slopes`) to the hat-averaged heights (`_hat_heights`) across the slot, at the
    distances (k + ½)Δx, k = 2 .. n − 3 (n = d/Δx columns), from the left plate's face (the
    columns at the faces, whose particles feel the wall layer, have no weight); then θ = 90° +
    atan(y') at the left plate and 90° − atan(y') at the right one, y' = dy/dx of the circle."""
    slot = _slot(scene)
    dx = float(scene.model.dx)
    n = int(round((slot["right"] - slot["left"]) / dx))
    if n < 10:
        raise ValueError(f"meniscus_angles: the slot must be at least 10 dx wide, got {n} dx")
    distance = (np.arange(2, n - 2) + 0.5) * dx
    heights = _hat_heights(state, scene, distance, slot["left"], 1.0)
    half = 0.5 * (slot["right"] - slot["left"])
    left, right = _wall_slopes(heights, distance - half, (-half, half))
    return jnp.stack([90.0 + jnp.degrees(jnp.arctan(left)), 90.0 - jnp.degrees(jnp.arctan(right))])


OBSERVABLES = {"raised_area": raised_area, "rise_height": rise_height, "meniscus_angles": meniscus_angles,
               "reservoir_level": reservoir_level}  # for ``simulate(scene, ..., observables=meniscus.OBSERVABLES)``
