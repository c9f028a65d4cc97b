"""A hydrostatic column: one fluid at rest in a closed, full channel under gravity
(docs/method.md §6), the check of the wall pressure's body-force term."""
from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
from scipy import optimize

from ..model import CONTACT_LINE_TREATMENTS
from . import defaults as D
from .base import check_choice, check_dtype, require_positive, scene_builder
from .channel import walled_channel
from .custom import scene_from_particles

__all__ = ["hydrostatic_column"]


def _hydrostatic_profile(n_rows: int, dx: float, rho0: float, p0: float, g: float, gamma: float):
    """Row heights and densities of a completely filled, closed column in hydrostatic balance.

    With the Tait EOS p = p0[(ρ/ρ0)^γ − 1] + χ and dp/dy = −ρ g:
        ρ(y)^(γ−1) = ρ_b^(γ−1) − b y,   b = (γ−1) ρ0^γ g/(γ p0),
        M(y) = ∫_0^y ρ dy' = [ρ_b^γ − (ρ_b^(γ−1) − b y)^κ]/(κ b),   κ = γ/(γ−1).
    ρ_b (bottom density) is fixed by conservation of mass, M(H) = ρ0 H with H = n_rows dx (the box
    holds as many particles as the uniform lattice). Row k sits at the mass midpoint of its slab,
    M(y_k) = ρ0 (k + ½) dx. Returns (y[n_rows], rho[n_rows], rho_b, rho_top).
    """
    H = n_rows * dx
    m_k = rho0 * (np.arange(n_rows) + 0.5) * dx
    if g == 0:
        return (m_k / rho0, np.full(n_rows, rho0), rho0, rho0)
    e = gamma - 1.0
    b = e * rho0**gamma * g / (gamma * p0)
    k = gamma / e

    def mass(y, rho_b):
        a = rho_b**e
        return (rho_b**gamma - (a - b * y) ** k) / (k * b)

    lo = max(rho0, (b * H) ** (1 / e))  # ρ_b >= ρ0 (density falls with height) and ρ(H) >= 0
    rho_b = optimize.brentq(lambda r: mass(H, r) - rho0 * H, lo, 2.0 * lo + (b * H) ** (1 / e),
                            xtol=1e-15, rtol=1e-15)
    a = rho_b**e
    y = (a - (rho_b**gamma - k * b * m_k) ** (1 / k)) / b
    rho = (a - b * y) ** (1 / e)
    return y, rho, rho_b, (a - b * H) ** (1 / e)


@scene_builder
def hydrostatic_column(*, depth=1.0, box_width=0.5, g=1.0, rho=D.DENSITY, eta=D.VISCOSITY, dx=1 / 20,
                       h_factor=D.H_FACTOR, start="hydrostatic", contact_line=D.CONTACT_LINE, no_slip=D.NO_SLIP,
                       kernel=D.KERNEL, dtype=D.DTYPE, dt=None, dt_factor=D.DT_FACTOR, chi=None,
                       chi_factor=D.CHI_FACTOR, sound_speed=None, delta=D.DELTA, allow_unstable_dt=False):
    """One fluid at rest in a closed, completely filled channel under gravity.

    depth        H: the fluid fills 0 <= y < H; walls (ceil(3 h_factor) rows) below y = 0 and above H.
    box_width    periodic width (a whole number of dx, > 6 h).
    g            gravity (0, −g), >= 0.
    rho, eta     density and dynamic viscosity of the single phase.
    start        "hydrostatic": fluid rows at the heights of the hydrostatic balance of the Tait
                 EOS (`_hydrostatic_profile`), wall particles on the lattice with the pressure of
                 the fluid beside them, so the column starts at rest close to equilibrium; or
                 "uniform": the plain lattice, which gravity then compresses and which rings with
                 the acoustic period 2H/c, damped only by viscosity.
    contact_line   the wall treatment (`sphjax.Model`); without a surface stress only its wall
                 average matters: around the mirror points ("smooth_image") or the wall particles.
    The other parameters are those of `sessile_drop`; the hydrostatic rules of the sound speed
    and χ use the height H.

    There is no free surface: the box is closed and full, so the pressure level is set by mass
    conservation. The mean density stays ρ0, so p ≈ χ at mid-depth and p ≈ χ ∓ ρ g H/2 at the
    top and bottom; check the slope dp/dy = −ρ g and the linearity of the profile.
    ``info``: "depth", "g", "wall_rows", "start", "t_end", "theory" with "pressure_slope" (−ρ g),
    "p_top", "p_bottom", "rho_top", "rho_bottom" (the exact Tait–hydrostatic values of the start).
    """
    kw = dict(locals())
    require_positive(depth=kw["depth"], box_width=kw["box_width"], rho=kw["rho"], eta=kw["eta"], dx=kw["dx"],
                     h_factor=kw["h_factor"], delta=kw["delta"])
    g = kw["g"]
    if not (math.isfinite(g) and g >= 0):
        raise ValueError(f"hydrostatic_column: g must be a finite number >= 0, got {g}")
    check_dtype(kw["dtype"])
    check_choice("contact_line", contact_line, CONTACT_LINE_TREATMENTS)
    if kw["start"] not in ("hydrostatic", "uniform"):
        raise ValueError(f"hydrostatic_column: start must be 'hydrostatic' or 'uniform', got {kw['start']!r}")
    dx, depth = kw["dx"], kw["depth"]
    channel = walled_channel(kw["box_width"], depth, dx, kw["h_factor"])
    n_rows = round(channel.lid_y / dx)
    n_f = len(channel.fluid)
    scene = scene_from_particles(
        fluid=channel.fluid, wall=channel.walls, wall_weight=channel.wall_weight, domain=channel.domain,
        walls=channel.surfaces, dx=dx, h_factor=kw["h_factor"], sigma={}, density=[kw["rho"]], viscosity=[kw["eta"]],
        gravity=(0.0, -g), length=depth, height=depth, delta=kw["delta"], chi_factor=kw["chi_factor"],
        chi=kw["chi"], sound_speed=kw["sound_speed"], dt=kw["dt"], dt_factor=kw["dt_factor"], dtype=kw["dtype"],
        kernel=kernel, contact_line=contact_line, no_slip=no_slip, allow_unstable_dt=allow_unstable_dt,
        name="hydrostatic_column", kwargs=kw)
    rho0, p0, chi = kw["rho"], float(scene.params.p0), float(scene.params.chi)
    gamma = scene.model.gamma
    y_rows, rho_rows, rho_b, rho_t = _hydrostatic_profile(n_rows, dx, rho0, p0, g, gamma)

    def tait(r):
        return p0 * ((r / rho0) ** gamma - 1.0) + chi

    info = {"depth": depth, "g": g, "wall_rows": channel.rows,
            "start": kw["start"], "t_end": 1.0,
            "theory": {"pressure_slope": -rho0 * g, "p_top": tait(rho_t), "p_bottom": tait(rho_b),
                       "rho_top": rho_t, "rho_bottom": rho_b}}
    scene.info.update(info)
    if kw["start"] == "uniform":
        return scene
    row = np.floor(channel.fluid[:, 1] / dx).astype(int)
    pos = np.concatenate([channel.fluid, channel.walls])
    pos[:n_f, 1] = y_rows[row]
    # Walls stay on the lattice; the density sum counts them as compressed like the fluid they
    # touch (`physics.density.wall_compression`, from their pressure), so start them at the
    # pressure of the fluid beside them.
    rho = np.concatenate([rho_rows[row], np.where(channel.walls[:, 1] < 0, rho_b, rho_t)])
    state = scene.state
    ftype = state.position.dtype
    state = state.replace(position=jnp.asarray(pos, ftype), density=jnp.asarray(rho, ftype),
                          pressure=jnp.asarray(tait(rho), ftype))
    return scene.replace(state=state)
