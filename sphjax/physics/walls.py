"""Generalized wall boundary condition of Adami, Hu & Adams (2012), METHOD.md §6.

Wall particles are fixed. At each force evaluation each wall particle w takes a pressure and a
ghost velocity extrapolated from its fluid neighbours f (sums over fluid only):

    Σ_W = Σ_f W_wf
    p_w = [ Σ_f p_f W_wf + (g − a_w) · Σ_f ρ_f (x_w − x_f) W_wf ] / Σ_W        (Adami 2012 eq. 27)
    ṽ_w = Σ_f v_f W_wf / Σ_W                                                  (eq. 22)
    v_w = 2 v_prescribed − ṽ_w = −ṽ_w   for a fixed no-slip wall              (eq. 23)

A wall particle without fluid neighbours gets p_w = χ and ṽ_w = 0. With a surface stress the
pressure is then corrected so that the normal traction, not the pressure alone, is continuous
(`traction_wall_pressure`; Model.wall_pressure = "traction", the default). Every sum runs over the
wall particles' rows of the pair list only (``particles.wall_ids``), and the results are
written into the wall entries of the per-particle arrays.
"""
from __future__ import annotations

import jax.numpy as jnp

from ..model import Params, Particles
from ..neighbours import Pairs


def _fluid_weights(wall_pairs: Pairs, particles: Particles):
    """W_wf restricted to fluid neighbours, and Σ_W (guarded against 0), on wall rows."""
    w = wall_pairs.w * ~wall_pairs.gather(particles.is_wall)
    total = wall_pairs.sum(w)
    return w, total, total > 0


def wall_pressure(pairs: Pairs, pressure, density, particles: Particles, params: Params, gravity: bool):
    """Extrapolated wall pressure p_w (Adami 2012 eq. 27); fluid entries are returned unchanged."""
    rows = pairs.rows(particles.wall_ids)
    w, total, has_fluid = _fluid_weights(rows, particles)
    num = rows.sum(w * rows.gather(pressure))
    if gravity:
        rho_x = rows.sum((w * rows.gather(density))[..., None] * rows.x_ij)
        num = num + rho_x @ params.gravity
    p_w = jnp.where(has_fluid, num / jnp.where(has_fluid, total, 1.0), params.chi)
    return pressure.at[particles.wall_ids].set(p_w)


def traction_wall_pressure(pairs: Pairs, pressure, surface_stress, particles: Particles):
    """Wall pressure that makes the normal traction −p + Π_nn continuous across the wall,

        p_w ← p_w + Π_w,nn − Σ_f Π_f,nn W_wf / Σ_f W_wf ,   Π_nn = n_w · Π · n_w ,

    for surface stresses ``surface_stress[N, d, d]`` (wall rows: the wall particles' own stress)
    and the Adami pressure p_w already in ``pressure``; fluid entries are returned unchanged.

    Why: Adami's p_w (eq. 27) extrapolates the momentum balance ∇p = ρ(g − a), which holds
    for the pressure alone only where there is no surface stress. In a fluid–wall layer the
    fluid's normal balance lowers p by the isotropic part of the CSS stress (Π_nn = −σ|∇C|/2 in
    2-D), and eq. 27 copies that dip into every wall row, whose own |∇C| decays into the wall:
    the wall half of the layer then carries more than σ/2 of tangential tension, and the wall
    tensions act too strongly on the contact line (cos θ ≈ 1.2 (σ²ʷ − σ¹ʷ)/σ¹², measured). The
    same balance with the full stress, ∇·(−p I + Π) = ρ(g − a) along n_w, gives the correction
    above; on a flat wall each half of the layer then carries σ/2 (experiments/README.md).
    Walls without fluid in reach (zero normal) are unchanged."""
    n = wall_normal(pairs, particles)
    nn = n[:, :, None] * n[:, None, :]
    own = jnp.sum(surface_stress[particles.wall_ids] * nn, axis=(1, 2))
    fluid = jnp.sum(fluid_average(pairs, surface_stress, particles) * nn, axis=(1, 2))
    return pressure.at[particles.wall_ids].add(own - fluid)


def fluid_average(pairs: Pairs, values, particles: Particles):
    """Shepard average over fluid neighbours, Σ_f a_f W_wf / Σ_f W_wf (0 without fluid in reach),
    of per-particle ``values[N, ...]`` at each wall particle: ``[N_w, ...]``."""
    rows = pairs.rows(particles.wall_ids)
    w, total, has_fluid = _fluid_weights(rows, particles)
    extra = (1,) * (values.ndim - 1)
    num = rows.sum(w.reshape(w.shape + extra) * rows.gather(values))
    return jnp.where(has_fluid.reshape(has_fluid.shape + extra),
                     num / jnp.where(has_fluid, total, 1.0).reshape(total.shape + extra), 0.0)


def wall_velocity(pairs: Pairs, velocity, particles: Particles):
    """Ghost velocity of wall particles for the no-slip viscous term: −ṽ_w (eq. 22–23)."""
    return velocity.at[particles.wall_ids].set(-fluid_average(pairs, velocity, particles))


def wall_normal(pairs: Pairs, particles: Particles):
    """Unit normal of each wall particle ``[N_w, d]`` pointing into the fluid: n_w ∝ Σ_f ∇_w W_wf
    (the gradient points from w towards its fluid neighbours); zero without fluid in reach."""
    rows = pairs.rows(particles.wall_ids)
    w_fluid = ~rows.gather(particles.is_wall)
    g = rows.sum(jnp.where(w_fluid[..., None], rows.grad_w(), 0.0))
    norm2 = jnp.sum(g**2, axis=-1, keepdims=True)
    present = norm2 > 0
    return jnp.where(present, g / jnp.sqrt(jnp.where(present, norm2, 1.0)), 0.0)


def mirrored_wall_stress(pairs: Pairs, stress, particles: Particles):
    """Symmetry condition for a stress at the wall (wall-stress variant "S"), zero on fluid:

        Π_w = R Π̃_w R,   R = I − 2 n_w n_w,   Π̃_w = Σ_f Π_f W_wf / Σ_f W_wf

    the fluid stress extrapolated into the wall and reflected in its surface. The normal
    traction (Π_nn) is continuous across the wall, the shear traction (Π_nt) is odd, so the pair
    sum passes the fluid no tangential force from the fluid–fluid stress at the wall (a plain
    extrapolation, without the reflection, cancels the interface's pull on the contact line:
    120° drops then go to 139–163°).
    """
    mirrored = reflected_in_wall(fluid_average(pairs, stress, particles), wall_normal(pairs, particles))
    return jnp.zeros_like(stress).at[particles.wall_ids].set(mirrored)


def reflected_in_wall(stress, normal):
    """R Π R with R = I − 2 n n, for wall-row stresses ``stress[N_w, d, d]`` and unit normals
    ``normal[N_w, d]``: the normal traction Π_nn is kept, the shear traction Π_nt changes sign."""
    d = normal.shape[-1]
    reflect = jnp.eye(d, dtype=normal.dtype) - 2.0 * normal[:, :, None] * normal[:, None, :]
    return jnp.einsum("nab,nbc,ncd->nad", reflect, stress, reflect)
