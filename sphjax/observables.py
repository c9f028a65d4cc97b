"""Measured quantities: kinetic energy per phase, density error, Laplace jump, drop geometry.

Every function takes ``(state, scene)`` (or arrays) and is jittable unless it says otherwise
(`young_laplace_angle`, the contact angle of a drop under gravity, is a host-side shape fit).
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from .drop_shape import (base_width, contact_angle, contact_angle_simple, contact_angles, drop_height,  # noqa: F401
                         wetted_length)
from . import meniscus
from .model import Model, Params, Particles, Scene, State
from .neighbours import displacement_fn
from .shape_fit import young_laplace_angle  # noqa: F401  (host-side: the angle of a drop under gravity)


def kinetic_energy(state: State, particles: Particles, model: Model):
    """E_k = Σ_{i in phase k} ½ m_i |v_i|², one entry per fluid phase ``[P]``."""
    e = 0.5 * particles.mass * jnp.sum(state.velocity**2, axis=-1)
    onehot = (particles.phase[:, None] == jnp.arange(model.n_phases)) & ~particles.is_wall[:, None]
    return jnp.sum(jnp.where(onehot, e[:, None], 0.0), axis=0)


def run_observables(state: State, particles: Particles, params: Params, model: Model) -> dict:
    """What every run records: t, kinetic energy per phase, max |v|, max |ρ/ρ0 − 1|, min p."""
    fluid = ~particles.is_wall
    rho0 = params.rho0[jnp.clip(particles.phase, 0, model.n_phases - 1)]
    speed = jnp.sqrt(jnp.sum(state.velocity**2, axis=-1))
    return {
        "t": state.time,
        "kinetic_energy": kinetic_energy(state, particles, model),
        "max_speed": jnp.max(jnp.where(fluid, speed, 0.0)),
        "density_error": jnp.max(jnp.where(fluid, jnp.abs(state.density / rho0 - 1.0), 0.0)),
        "min_pressure": jnp.min(jnp.where(fluid, state.pressure, jnp.inf)),
    }


def drop_centroid(state: State, scene: Scene, phase: int = 0):
    """Centre of mass of phase ``phase`` (0-based), periodic axes handled by the circular mean."""
    m = scene.model
    sel = (scene.particles.phase == phase) & ~scene.particles.is_wall
    x = state.position
    lo, length = jnp.asarray(m.domain.lo), jnp.asarray(m.domain.length)
    ang = 2 * jnp.pi * (x - lo) / length
    w = sel.astype(x.dtype)[:, None]
    circ = lo + length * (jnp.arctan2(jnp.sum(w * jnp.sin(ang), 0), jnp.sum(w * jnp.cos(ang), 0)) % (2 * jnp.pi)) / (2 * jnp.pi)
    lin = jnp.sum(w * x, 0) / jnp.sum(w)
    return jnp.where(jnp.asarray(m.domain.periodic), circ, lin)


def _distance_to(state: State, scene: Scene, centre):
    disp = displacement_fn(scene.model.domain)
    return jnp.sqrt(jnp.sum(disp(state.position, centre) ** 2, axis=-1))


def drop_radius(state: State, scene: Scene, phase: int = 0):
    """Equivalent radius of phase ``phase`` from its particle volumes: (Σ V_i / π)^(1/2) in 2-D."""
    m = scene.model
    sel = (scene.particles.phase == phase) & ~scene.particles.is_wall
    volume = jnp.sum(jnp.where(sel, scene.particles.mass / state.density, 0.0))
    if m.dim == 2:
        return jnp.sqrt(volume / jnp.pi)
    return (3 * volume / (4 * jnp.pi)) ** (1 / 3)


def laplace_jump(state: State, scene: Scene, phase: int = 0, exclude: float = 3.0):
    """Δp = mean p over r < R − 3h (inside phase ``phase``) − mean p over r > R + 3h (outside).

    The interface layer carries the isotropic part of the CSS stress (a pressure dip), so it is
    excluded; ``exclude`` is the half-width of the excluded band in units of h.
    """
    m = scene.model
    centre = drop_centroid(state, scene, phase)
    radius = drop_radius(state, scene, phase)
    r = _distance_to(state, scene, centre)
    fluid = ~scene.particles.is_wall
    band = exclude * m.h
    inside = fluid & (scene.particles.phase == phase) & (r < radius - band)
    outside = fluid & (scene.particles.phase != phase) & (r > radius + band)
    p = state.pressure
    mean_in = jnp.sum(jnp.where(inside, p, 0.0)) / jnp.maximum(jnp.sum(inside), 1)
    mean_out = jnp.sum(jnp.where(outside, p, 0.0)) / jnp.maximum(jnp.sum(outside), 1)
    return mean_in - mean_out


def spurious_current(state: State, scene: Scene):
    """Capillary number of the spurious currents, max |u| η / σ (η of the drop phase, σ = σ¹²)."""
    fluid = ~np.asarray(scene.particles.is_wall)
    speed = np.sqrt(np.sum(np.asarray(state.velocity)[fluid] ** 2, axis=-1)).max()
    return float(speed * float(scene.params.eta[0]) / float(scene.params.sigma[0, 1]))


# Shape observables a scene can ask `simulate` to record (`Scene.observables` names them): each
# is ``fn(state, scene) -> array``, jittable. A stored run names them, so `resume` finds them here.
SHAPE_OBSERVABLES = {"contact_angle": contact_angle, "contact_angles": contact_angles, "wetted_length": wetted_length,
                     "drop_height": drop_height, "base_width": base_width, **meniscus.OBSERVABLES}
