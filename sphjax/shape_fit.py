"""Contact angle of a drop under gravity from its whole outline: a 2-D Young–Laplace shape fit.

A drop flattened by gravity is not a circular cap, so the circle fit of
`drop_shape.contact_angle` does not apply to it. A fit near the contact line alone does not
work at SPH resolutions either: between the wall band of 3h, where the interface points are
faded out, and the capillary length l_c = R0/√Eo lie only a few particle rows.

Drop-shape analysis answers this the way experiments do (ADSA, Rotenberg, Boruvka & Neumann,
J. Colloid Interface Sci. 93, 169, 1983): the outline of a drop of known area A and Eötvös
number is the exact Young–Laplace solution of one free shape parameter, the contact angle.
`young_laplace_angle` takes the interface points of `drop_shape.interface_points` (pair
midpoints across the 1–2 interface, faded out within 3h of the wall, in the frame (s, z) of the
wall the drop sits on, `drop_shape.drop_coordinates`) and minimises the weighted mean squared
distance from them to the outline `theory.sessile_drop_2d_profile` of (Eo_A, θ), placed on the
wall (z = 0) and on the drop's axis (the mean s of its particles), over θ. The Eötvös number is
that of the drop's area radius,

    Eo_A = Δρ g_n r_A²/σ¹²,   r_A = (2A/π)^(1/2),   A = n_drop Δx²  (the start lattice's area),

with Δρ = ρ0₁ − ρ0₂ and g_n = −g·n the gravity towards the wall, all from ``scene.params``.

Host-side numpy/scipy: not jittable, not differentiable (use it on snapshots, not in
`simulate`'s recorded observables). Valid for a symmetric drop on a flat wall at any angle.
"""
from __future__ import annotations

import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
from scipy import optimize, spatial

from . import theory
from .drop_shape import drop_coordinates, interface_points, wall_frame
from .model import Scene, State

_PROFILE_POINTS = 2000  # per half: spacing ≲ 0.003 R0, far below Δx


@functools.lru_cache(maxsize=256)
def _outline(eotvos: float, theta_deg: float, r0: float):
    """Both halves of the exact outline, s from the axis, z above the wall: ``[2n, 2]``."""
    x, y = theory.sessile_drop_2d_profile(eotvos, theta_deg, r0, n=_PROFILE_POINTS)
    return np.concatenate([np.stack([x, y], 1), np.stack([-x, y], 1)])


def _interface(state: State, scene: Scene):
    """Interface points, weights and the drop's axis s (mean of its particles' s), wall frame."""
    points, weights = interface_points(state, scene)
    drop, _ = drop_coordinates(state, scene)
    return points, weights, jnp.mean(drop[:, 0])


_COMPILED: list = [None, None]  # the last scene and its jitted `_interface`: a run's snapshots share it


def _points(state: State, scene: Scene):
    """Host copies of the interface points with nonzero weight, their weights, and the axis."""
    if _COMPILED[0] is not scene:
        _COMPILED[:] = [scene, jax.jit(functools.partial(_interface, scene=scene))]
    points, weights, axis = _COMPILED[1](state)
    points = np.asarray(points, dtype=float)
    weights = np.asarray(weights, dtype=float)
    keep = weights > 0
    return points[keep], weights[keep], float(axis)


def eotvos_number(scene: Scene) -> float:
    """Eo_A = Δρ g_n r_A²/σ¹² of the module docstring, from ``scene.params`` and the drop's
    lattice area (g_n: the gravity's component towards the wall the drop starts on)."""
    p = scene.params
    drop = (np.asarray(scene.particles.phase) == 0) & ~np.asarray(scene.particles.is_wall)
    r_area2 = 2.0 * float(np.sum(drop)) * scene.model.dx**2 / math.pi
    rho0 = np.asarray(p.rho0, dtype=float)
    delta_rho = float(rho0[0] - rho0[1])
    _, normal, _ = wall_frame(scene.state, scene)
    g_normal = -float(np.dot(np.asarray(p.gravity, dtype=float), np.asarray(normal, dtype=float)))
    return delta_rho * g_normal * r_area2 / float(np.asarray(p.sigma)[0, 1])


def young_laplace_angle(state: State, scene: Scene, eotvos: float | None = None,
                        bounds: tuple[float, float] = (20.0, 160.0)) -> dict:
    """θ (degrees, inside the drop) of the Young–Laplace outline that best fits the drop.

    eotvos  Eo_A of the drop's area radius r_A (module docstring; default `eotvos_number`);
            must be > 0 (for Eo = 0 the outline is a circular cap: use `drop_shape.contact_angle`).
    bounds  the range of θ searched (bounded Brent minimisation).

    Returns ``{"angle", "rms_distance" (of the interface points from the fitted outline, in
    units of Δx), "height" (the fitted outline's e), "eotvos" (Eo_A used)}``.
    """
    eotvos = eotvos_number(scene) if eotvos is None else eotvos
    if not (math.isfinite(eotvos) and eotvos > 0):
        raise ValueError(f"eotvos must be a finite number > 0 (for Eo = 0 use drop_shape.contact_angle), got {eotvos}")
    lo, hi = bounds
    if not (0.0 < lo < hi < 180.0):
        raise ValueError(f"bounds must satisfy 0 < lo < hi < 180 (degrees), got {bounds}")
    drop = (np.asarray(scene.particles.phase) == 0) & ~np.asarray(scene.particles.is_wall)
    r0 = math.sqrt(2.0 * float(np.sum(drop)) * scene.model.dx**2 / math.pi)
    points, weights, axis = _points(state, scene)
    if points.shape[0] < 3:
        raise ValueError(f"scene '{scene.name}': fewer than 3 interface points above the wall band")
    local = points - np.array([axis, 0.0])

    def mean_square_distance(theta_deg):
        dist, _ = spatial.cKDTree(_outline(eotvos, float(theta_deg), r0)).query(local)
        return float(np.sum(weights * dist**2) / np.sum(weights))

    best = optimize.minimize_scalar(mean_square_distance, bounds=(lo, hi), method="bounded",
                                    options={"xatol": 1e-3})
    theta = float(best.x)
    return {"angle": theta, "rms_distance": math.sqrt(best.fun) / scene.model.dx,
            "height": theory.sessile_drop_2d(eotvos, theta, r0)["height"], "eotvos": float(eotvos)}


__all__ = ["eotvos_number", "young_laplace_angle"]
