"""Accelerations of fluid particles: Hu & Adams (2006) pressure, viscous and surface-stress terms.

For every fluid particle i, with S_i = −p_i I + Π_i the total particle stress (docs/method.md §4):

    dv_i/dt = g + (1/m_i) Σ_j (V_i² S_i + V_j² S_j) · ∇_i W_ij
                + (1/m_i) Σ_j η̄_ij (V_i² + V_j²) F_ij v_ij ,   η̄_ij = 2 η_i η_j/(η_i + η_j)

Each pair term times m_i is antisymmetric in i ↔ j, so linear momentum is conserved exactly
between fluid particles. Wall neighbours enter with their extrapolated pressure, ghost velocity
(no-slip) and η_j → η_i (`walls`). Wall particles themselves get zero acceleration.
"""
from __future__ import annotations

import jax.numpy as jnp

from ..model import Model, Params, Particles
from ..neighbours import Pairs, pair_geometry
from . import contact_line, density, surface, walls


def stress_pair_force(pairs: Pairs, stress, volume):
    """(V_i² S_i + V_j² S_j) · ∇_i W_ij of every pair, ``[N, K, d]``, for particle stresses
    ``stress[N, d, d]``. Pair terms, not their sum: `acceleration` sums them together with the
    viscous pair terms in one pass over the pairs (written as an explicit product and sum, which
    XLA:CPU fuses with the gathers; an einsum becomes batched tiny matmuls, slower)."""
    a = (volume**2)[:, None, None] * stress
    a_sum = a[:, None] + pairs.gather(a)  # [N, K, d, d]
    return jnp.sum(a_sum * pairs.grad_w()[:, :, None, :], axis=-1)


def viscous_pair_force(pairs: Pairs, velocity, volume, eta, is_wall):
    """η̄_ij (V_i² + V_j²) F_ij v_ij per pair, ``[N, K, d]``, with η̄ = η_i for wall neighbours."""
    eta_j = pairs.gather(eta)
    eta_i = eta[:, None]
    eta_bar = jnp.where(pairs.gather(is_wall), eta_i, 2.0 * eta_i * eta_j / (eta_i + eta_j))
    coef = eta_bar * ((volume**2)[:, None] + pairs.gather(volume**2)) * pairs.f
    v_ij = velocity[:, None, :] - pairs.gather(velocity)
    return coef[..., None] * v_ij


def particle_surface_stress(pairs: Pairs, volume, image, particles: Particles, params: Params, model: Model,
                            wall=None):
    """Π_i of every particle, ``[N, d, d]`` (docs/method.md §5, §7.2): the fluid–fluid and
    fluid–wall CSS stresses of the model's wall treatment (`Model.contact_line`), for the walls'
    image colour ``image`` (`contact_line.image_colour`) and, with walls, their
    `walls.wall_neighbours` ``wall``; "smooth_image" adds the fluid stress mirrored in the wall."""
    colour = contact_line.colour_channels(particles, image, model)
    grads = surface.colour_gradient(pairs, volume, colour)
    coefficients = contact_line.stress_coefficients(particles, image, params, model)
    stress = surface.surface_stress(grads, coefficients, eps=1e-8 / model.h)
    if model.walls and model.contact_line == "smooth_image":
        stress = stress + walls.mirrored_wall_stress(wall, stress, particles)
    return stress


def acceleration(position, velocity, nbrs, particles: Particles, params: Params, model: Model,
                 previous_pressure=None):
    """dv/dt of every particle (zero on walls) and the density and pressure it used.

    Implements the force evaluation of docs/method.md §9 steps 3–6: density summation, EOS,
    wall extrapolation, image colours, colour gradients and stress, then the momentum equation.
    With surface tension and walls the wall pressure is corrected after the surface stress is
    known (`walls.traction_wall_pressure`).
    ``previous_pressure`` (the last step's pressures) sets the wall particles' compression in
    the density sum (`density.wall_compression`); None counts walls at reference density.
    """
    pairs = pair_geometry(position, nbrs, model)
    compression = None
    if model.walls and previous_pressure is not None:
        compression = density.wall_compression(previous_pressure, particles, params, model)
    weight = density.number_weight(particles, compression) if model.walls else None
    sigma_n = density.number_density(pairs, model, weight)
    volume = density.particle_volume(sigma_n, particles, model, compression)
    rho = density.density_summation(sigma_n, particles)
    pressure = density.tait_pressure(rho, density.phase_reference_density(particles, params), params, model)
    v_eff = velocity
    wall = None
    if model.walls:
        wall = walls.wall_neighbours(pairs, particles, model)
        pressure = walls.wall_pressure(wall, pressure, rho, particles, params, model.gravity)
        if model.no_slip:
            v_eff = walls.wall_velocity(wall, velocity, particles)

    eye = jnp.eye(model.dim, dtype=position.dtype)
    surface_stress = None
    if model.surface_tension:
        image = contact_line.image_colour(pairs, particles, model, volume.dtype, wall)
        surface_stress = particle_surface_stress(pairs, volume, image, particles, params, model, wall)
    if surface_stress is not None and model.walls:
        pressure = walls.traction_wall_pressure(wall, pressure, surface_stress, particles)
    stress = -pressure[:, None, None] * eye
    if surface_stress is not None:
        stress = stress + surface_stress

    eta = params.eta[jnp.clip(particles.phase, 0, model.n_phases - 1)]
    viscous_pairs = pairs
    if model.walls and not model.no_slip:  # free slip: no viscous exchange with wall particles
        viscous_pairs = pairs.replace_f(pairs.f * ~pairs.gather(particles.is_wall))
    pair_force = (stress_pair_force(pairs, stress, volume)
                  + viscous_pair_force(viscous_pairs, v_eff, volume, eta, particles.is_wall))
    acc = pairs.sum(pair_force) / particles.mass[:, None]
    if model.gravity:
        acc = acc + params.gravity
    acc = jnp.where(particles.is_wall[:, None], 0.0, acc)
    return acc, rho, pressure
