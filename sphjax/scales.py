"""Choosing the sound speed, the reference pressure and the background pressure from a scene's
scales (METHOD.md §3). All are host-side float computations done once, when a scene is built.

Sound speed of phase k, with the admissible relative density variation δ (default 0.01):

    c_k² = max( U²/δ, ν_k U/(L δ), |g| H/δ, σ/(ρ_k L δ), 0.23 σ/(ρ_k h δ) )

The first four are Morris, Fox & Zhu (1997); the last keeps the density variation inside the
interface layer below δ: the traceless CSS stress lowers the pressure there by ≈ (1 − 1/d) σ|∇C|
and |∇C| Δx = 0.46 on the first particle row of a flat interface (h = Δx), a dip of 0.23 σ/Δx.
One reference pressure for all phases, p0 = max_k ρ_k c_k²/γ, so that phases at rest density
share a pressure; each phase then has sound speed (γ p0/ρ_k)^(1/2) ≥ c_k.

Background pressure: χ = χ_factor · 0.23 σ/Δx · (h/Δx)⁻¹ + σ/L + ρ_max |g| H, with χ_factor = 4
by default — four times the flat-interface dip, the capillary pressure and the hydrostatic head.
Twice the dip keeps p > 0 in a free drop, but the dip at a contact line is ~2.1× the flat one
(experiments/README_stability.md), and at χ_factor = 2 the particles at the interface rearrange
in bursts: a free drop at Δx = 1/20 and t ∈ [5, 10] keeps a kinetic energy of 2.5e-5, against
3e-7 at χ_factor = 4 (5e-7 at 8, 6e-7 at 16), and a sessile drop with the image condition 1e-6–1e-5
against 4e-8 (experiments/README.md, "Background pressure").
"""
from __future__ import annotations

import math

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


def reference_pressure(rho0, speeds, gamma: float = 7.0) -> float:
    """p0 = max_k ρ_k c_k²/γ."""
    return max(rho * c**2 / gamma for rho, c in zip(rho0, speeds))


def background_pressure(sigma: float, dx: float, length: float, rho_max: float = 1.0,
                        gravity: float = 0.0, height: float = 0.0, h_factor: float = 1.0,
                        chi_factor: float = 4.0) -> float:
    """χ = χ_factor · 0.23 σ/(h_factor Δx) + σ/L + ρ_max |g| H."""
    return chi_factor * INTERFACE_DIP * sigma / (h_factor * dx) + sigma / length + rho_max * gravity * height
