"""Number density, volume, density summation and the Tait equation of state (docs/method.md §2–3)."""
from __future__ import annotations

import jax.numpy as jnp

from ..kernels import kernel_functions
from ..model import Model, Params, Particles
from ..neighbours import Pairs


def number_density(pairs: Pairs, model: Model, weight=None):
    """σ_i = Σ_j ω_j W_ij over all particles j (fluid and wall), the self term W(0) included.

    ω_j (``weight`` ``[N]``, `number_weight`) is the number of fluid particles particle j stands
    for: 1 for fluid particles, w_w c_w for a wall particle of weight w_w (V_w/Δx^d,
    ``particles.wall_weight``) compressed by c_w = ρ_w/ρ0 (`wall_compression`).
    ``weight=None`` means ω ≡ 1.
    """
    self_term = kernel_functions(model.kernel)[2](model.h, model.dim)  # a Python float: keeps the model's dtype
    w = pairs.w if weight is None else pairs.w * pairs.gather(weight)
    return self_term + pairs.sum(w)


def wall_compression(pressure, particles: Particles, params: Params, model: Model):
    """c_w = ρ_w/ρ0 = [(p_w − χ)/p0 + 1]^(1/γ) from the wall pressure (Adami 2012 eq. 28; the
    ratio is the same for every phase because p0 and χ are common); 1 for fluid particles.
    Wall particles, fixed in place, count as compressed like the fluid they hold (a hydrostatic
    column sees a wall as dense as itself)."""
    ratio = jnp.clip((pressure - params.chi) / params.p0 + 1.0, 1e-3) ** (1.0 / model.gamma)
    return jnp.where(particles.is_wall, ratio, 1.0)


def wall_weight(particles: Particles):
    """``[N]``: w_w = V_w/Δx^d (``particles.wall_weight``) on the wall particles, 1 on fluid ones."""
    ones = jnp.ones_like(particles.mass)
    return ones.at[particles.wall_ids].set(particles.wall_weight.astype(ones.dtype))


def number_weight(particles: Particles, compression=None):
    """ω_j of `number_density`: w_w c_w on wall particles (`wall_weight`, ``compression`` c_w
    from `wall_compression`; None: c ≡ 1), 1 on fluid particles."""
    weight = wall_weight(particles)
    return weight if compression is None else weight * compression


def particle_volume(sigma_n, particles: Particles, model: Model, compression=None):
    """V_i = 1/σ_i for fluid particles; V_w = Δx^d w_w/c_w for wall particles (`wall_weight`,
    ``compression`` c_w from `wall_compression`; None: c ≡ 1)."""
    wall_volume = jnp.asarray(model.dx**model.dim, dtype=sigma_n.dtype) * wall_weight(particles).astype(sigma_n.dtype)
    if compression is not None:
        wall_volume = wall_volume / compression
    return jnp.where(particles.is_wall, wall_volume, 1.0 / sigma_n)


def density_summation(sigma_n, particles: Particles):
    """ρ_i = m_i Σ_j W_ij (paper eq. 1): only neighbour *numbers* enter, so density jumps stay sharp."""
    return particles.mass * sigma_n


def phase_reference_density(particles: Particles, params: Params):
    """ρ0 of each particle's phase (wall particles get the first phase's, unused)."""
    fluid_phase = jnp.clip(particles.phase, 0, params.rho0.shape[-1] - 1)
    return params.rho0[fluid_phase]


def tait_pressure(rho, rho0, params: Params, model: Model):
    """p = p0 [(ρ/ρ0)^γ − 1] + χ (paper eq. 2), γ = `model.TAIT_GAMMA`, one p0 and χ for all phases."""
    return params.p0 * ((rho / rho0) ** model.gamma - 1.0) + params.chi


def tait_density(p, rho0, params: Params, model: Model):
    """Inverse of `tait_pressure`: ρ = ρ0 [(p − χ)/p0 + 1]^(1/γ)."""
    return rho0 * ((p - params.chi) / params.p0 + 1.0) ** (1.0 / model.gamma)
