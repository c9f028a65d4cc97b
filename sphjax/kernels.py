"""Smoothing kernels, both with support radius 3h (`Model.kernel` picks one).

**Quintic spline** of Morris et al. (1997), the default. With q = r/h:

    w(q) = (3-q)^5 - 6 (2-q)^5 + 15 (1-q)^5    0 <= q < 1
         = (3-q)^5 - 6 (2-q)^5                  1 <= q < 2
         = (3-q)^5                              2 <= q < 3
         = 0                                    q >= 3
    W(r, h) = α_d w(r/h),   dW/dr = (α_d / h) w'(r/h)

with the exact normalisation ∫ W dV = 1: α_1 = 1/(120 h), α_2 = 7/(478 π h²),
α_3 = 1/(120 π h³) (docs/method.md §1; the often-quoted 3/(359 π h³) is 0.28 % too large).

**Wendland C4** (Wendland 1995; Dehnen & Aly 2012), with support R = 3h and s = r/R:

    W(r, h) = β_d (1 − s)⁶ (1 + 6 s + 35 s²/3)      0 <= s < 1 ,     β_2 = 9/(π R²), β_3 = 495/(32 π R³)
    F(r) = (1/r) dW/dr = −(56/3) (β_d/R²) (1 − s)⁵ (1 + 5 s)

(positive definite in 2-D and 3-D, so its density sum has no pairing instability). When to
choose it: on the hexagonal lattice (`lattice="hexagonal"`), which is unstable with the quintic
spline under the background pressure and stable with C4; on the square lattice both kernels
have the same saddle (experiments/README.md, "Wendland C4 on the hexagonal lattice").
"""
from __future__ import annotations

import math

import jax.numpy as jnp

CUTOFF_RATIO = 3.0
KERNELS = ("quintic", "wendland_c4")


def quintic_normalisation(dim: int, h: float) -> float:
    """α_d of the quintic spline for dimension ``dim`` and smoothing length ``h``."""
    factors = {1: 1.0 / 120.0, 2: 7.0 / (478.0 * math.pi), 3: 1.0 / (120.0 * math.pi)}
    if dim not in factors:
        raise ValueError(f"dim must be 1, 2 or 3, got {dim}")
    return factors[dim] / h**dim


def quintic_w_origin(h: float, dim: int) -> float:
    """W(0, h) = 66 α_d as a Python float (w(0) = 3⁵ − 6·2⁵ + 15 = 66)."""
    return 66.0 * quintic_normalisation(dim, h)


def _pieces(q):
    """(3-q)_+, (2-q)_+, (1-q)_+ : the three truncated terms of the spline."""
    return (jnp.clip(3.0 - q, 0.0), jnp.clip(2.0 - q, 0.0), jnp.clip(1.0 - q, 0.0))


def quintic_w(r, h: float, dim: int):
    """W(r, h) of the quintic spline."""
    a, b, c = _pieces(r / h)
    return quintic_normalisation(dim, h) * (a**5 - 6.0 * b**5 + 15.0 * c**5)


def quintic_dwdr(r, h: float, dim: int):
    """dW/dr of the quintic spline (<= 0)."""
    a, b, c = _pieces(r / h)
    return quintic_normalisation(dim, h) / h * (-5.0 * a**4 + 30.0 * b**4 - 75.0 * c**4)


def quintic_f(r, h: float, dim: int):
    """F(r) = (1/r) dW/dr, finite as r → 0 (limit w''(0) α_d / h²).

    ∇_i W_ij = F(r_ij) x_ij. Implemented as a polynomial in q divided by q, with the q → 0
    limit taken analytically so that neither the value nor its gradient is NaN at r = 0.
    """
    q = r / h
    small = q < 1e-6
    q_safe = jnp.where(small, 1.0, q)
    a, b, c = _pieces(q_safe)
    f = (-5.0 * a**4 + 30.0 * b**4 - 75.0 * c**4) / q_safe
    # w''(0) = 20·27 − 120·8 + 300·1 = −120 ;  F(0) = α w''(0) / h²
    f = jnp.where(small, -120.0, f)
    return quintic_normalisation(dim, h) / h**2 * f


_WENDLAND_C4_NORMALISATION = {2: 9.0 / math.pi, 3: 495.0 / (32.0 * math.pi)}


def wendland_c4_normalisation(dim: int, h: float) -> float:
    """β_d of the Wendland C4 kernel of support 3h (2-D and 3-D: the C4 function of 1-D is another)."""
    if dim not in _WENDLAND_C4_NORMALISATION:
        raise ValueError(f"the Wendland C4 kernel is defined here for dim 2 or 3, got dim={dim}")
    return _WENDLAND_C4_NORMALISATION[dim] / (CUTOFF_RATIO * h) ** dim


def wendland_c4_w(r, h: float, dim: int):
    """W(r, h) of the Wendland C4 kernel."""
    s = jnp.clip(r / (CUTOFF_RATIO * h), 0.0, 1.0)
    return wendland_c4_normalisation(dim, h) * (1.0 - s) ** 6 * (1.0 + 6.0 * s + 35.0 / 3.0 * s**2)


def wendland_c4_f(r, h: float, dim: int):
    """F(r) = (1/r) dW/dr of the Wendland C4 kernel: a polynomial, finite at r = 0."""
    radius = CUTOFF_RATIO * h
    s = jnp.clip(r / radius, 0.0, 1.0)
    return -56.0 / 3.0 * wendland_c4_normalisation(dim, h) / radius**2 * (1.0 - s) ** 5 * (1.0 + 5.0 * s)


def kernel_functions(name: str):
    """``(w(r, h, dim), f(r, h, dim), w_origin(h, dim))`` of kernel ``name`` (one of `KERNELS`);
    ``w_origin`` returns W(0, h) as a Python float."""
    if name == "quintic":
        return quintic_w, quintic_f, quintic_w_origin
    if name == "wendland_c4":
        return wendland_c4_w, wendland_c4_f, lambda h, dim: wendland_c4_normalisation(dim, h)
    raise ValueError(f"kernel must be one of {KERNELS}, got {name!r}")
