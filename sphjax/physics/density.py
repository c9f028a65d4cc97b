"""Number density, volume, density summation and the Tait equation of state (METHOD.md §2–3)."""
from __future__ import annotations

import jax.numpy as jnp

from ..kernels import quintic_w_origin
from ..model import Model, Params, Particles
from ..neighbours import Pairs


def number_density(pairs: Pairs, model: Model):
    """σ_i = Σ_j W_ij over all particles j (fluid and wall), the self term W(0) included."""
    self_term = quintic_w_origin(model.h, model.dim)  # a Python float: keeps the model's dtype
    return self_term + pairs.sum(pairs.w)


def particle_volume(sigma_n, particles: Particles, model: Model):
    """V_i = 1/σ_i for fluid particles; V_w = Δx^d for (static, lattice) wall particles."""
    wall_volume = jnp.asarray(model.dx**model.dim, dtype=sigma_n.dtype)
    return jnp.where(particles.is_wall, wall_volume, 1.0 / sigma_n)


def density_summation(sigma_n, particles: Particles):
    """ρ_i = m_i Σ_j W_ij (paper eq. 1): only neighbour *numbers* enter, so density jumps stay sharp."""
    return particles.mass * sigma_n


def phase_reference_density(particles: Particles, params: Params):
    """ρ0 of each particle's phase (wall particles get the first phase's, unused)."""
    fluid_phase = jnp.clip(particles.phase, 0, params.rho0.shape[-1] - 1)
    return params.rho0[fluid_phase]


def tait_pressure(rho, rho0, params: Params, model: Model):
    """p = p0 [(ρ/ρ0)^γ − 1] + χ (paper eq. 2), γ = 7, one p0 and χ for all phases."""
    return params.p0 * ((rho / rho0) ** model.gamma - 1.0) + params.chi


def tait_density(p, rho0, params: Params, model: Model):
    """Inverse of `tait_pressure`: ρ = ρ0 [(p − χ)/p0 + 1]^(1/γ)."""
    return rho0 * ((p - params.chi) / params.p0 + 1.0) ** (1.0 / model.gamma)
