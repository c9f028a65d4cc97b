"""Choosing the sound speed, the reference pressure and the background pressure from a scene's
scales (docs/method.md §3). All are host-side float computations done once, when a scene is built.

Sound speed of phase k, with the admissible relative density variation δ (default 0.01):

    c_k² = max( U²/δ, ν_k U/(L δ), |g| H/δ, σ/(ρ_k L δ), 0.23 σ/(ρ_k h δ) )

The first four are Morris, Fox & Zhu (1997); the last keeps the density variation inside the
interface layer below δ: the traceless CSS stress lowers the pressure there by ≈ (1 − 1/d) σ|∇C|
and |∇C| Δx = 0.46 on the first particle row of a flat interface (h = Δx), a dip of 0.23 σ/Δx.
One reference pressure for all phases, p0 = max_k ρ_k c_k²/γ, so that phases at rest density
share a pressure; each phase then has sound speed (γ p0/ρ_k)^(1/2) ≥ c_k.

Background pressure: χ = χ_factor · 0.23 σ/Δx · (h/Δx)⁻¹ + σ/L + ρ_max |g| H, with χ_factor = 4
by default — four times the flat-interface dip, the capillary pressure and the hydrostatic head.
Twice the dip keeps p > 0 in a free drop, but the dip at a contact line is about twice the flat
one, and with less margin the particles at the interface rearrange in bursts
(experiments/README.md, "Background pressure").
"""
from __future__ import annotations

import math

from .model import TAIT_GAMMA

INTERFACE_DIP = 0.23  # (1 − 1/d) |∇C| Δx on the first row of a flat 2-D interface, h = Δx


def sound_speeds(rho0, eta, sigma: float, h: float, length: float, u_max: float = 0.0,
                 gravity: float = 0.0, height: float = 0.0, delta: float = 0.01) -> list[float]:
    """Minimum sound speed c_k of each phase from the criteria above."""
    speeds = []
    for rho, mu in zip(rho0, eta):
        nu = mu / rho
        c2 = max(u_max**2 / delta, nu * u_max / (length * delta), gravity * height / delta,
                 sigma / (rho * length * delta), INTERFACE_DIP * sigma / (rho * h * delta))
        speeds.append(math.sqrt(c2))
    return speeds


def reference_pressure(rho0, speeds) -> float:
    """p0 = max_k ρ_k c_k²/γ, γ = `model.TAIT_GAMMA`."""
    return max(rho * c**2 / TAIT_GAMMA for rho, c in zip(rho0, speeds))


def sound_speed(p0: float, rho_min: float) -> float:
    """The largest sound speed of the phases, c = (γ p0/ρ_min)^(1/2)."""
    return math.sqrt(TAIT_GAMMA * p0 / rho_min)


def background_pressure(sigma: float, dx: float, length: float, rho_max: float = 1.0,
                        gravity: float = 0.0, height: float = 0.0, h_factor: float = 1.0,
                        chi_factor: float = 4.0) -> float:
    """χ = χ_factor · 0.23 σ/(h_factor Δx) + σ/L + ρ_max |g| H."""
    return chi_factor * INTERFACE_DIP * sigma / (h_factor * dx) + sigma / length + rho_max * gravity * height
