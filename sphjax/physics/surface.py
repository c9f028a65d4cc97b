"""Colour gradients and the continuum-surface-stress (CSS) tensor, docs/method.md §5.

Colour gradient of particle i towards the particles j that count as phase l (paper eq. 5; the
V_i² C_i^l term vanishes because i is not of phase l):

    ∇C_i^l = (1/V_i) Σ_j V_j² C_j^l ∇_i W_ij

Interfacial stress (paper eq. 6 with α^{kl} = σ^{kl}/|∇C^{kl}|):

    Π_i = Σ_{l≠k} σ^{kl} S(∇C_i^{kl}),   S(g) = (|g|² I/d − g ⊗ g)/|g|,  S(0) = 0

S is traceless: Π = σ|g|(I − n n) − (1 − 1/d) σ|g| I, a CSS stress plus an isotropic part that
lowers the pressure inside the interface layer (hence the background pressure χ).
"""
from __future__ import annotations

import jax.numpy as jnp

from ..neighbours import Pairs


def colour_gradient(pairs: Pairs, volume, colour):
    """∇C_i^t for every colour channel t: ``colour`` is ``[N, T]`` (C_j^t), result ``[N, T, d]``."""
    weight = pairs.gather(volume**2)[..., None] * pairs.gather(colour)  # [N, K, T]
    weight = jnp.where(pairs.mask[..., None], weight, 0.0)
    return jnp.einsum("nkt,nkd->ntd", weight, pairs.grad_w()) / volume[:, None, None]


def interface_stress(g, eps: float):
    """S(g) = (|g|² I/d − g ⊗ g)/|g| for gradients ``g[..., d]``; zero where |g| < eps."""
    d = g.shape[-1]
    g2 = jnp.sum(g**2, axis=-1)
    present = g2 > eps**2
    norm = jnp.sqrt(jnp.where(present, g2, 1.0))
    eye = jnp.eye(d, dtype=g.dtype)
    s = (g2[..., None, None] * eye / d - g[..., :, None] * g[..., None, :]) / norm[..., None, None]
    return jnp.where(present[..., None, None], s, 0.0)


def surface_stress(gradients, coefficients, eps: float):
    """Π_i = Σ_t c_it S(∇C_i^t): ``gradients[N, T, d]``, ``coefficients[N, T]`` -> ``[N, d, d]``."""
    return jnp.einsum("nt,ntab->nab", coefficients, interface_stress(gradients, eps))
