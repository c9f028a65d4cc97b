"""Shared scene machinery: lattices, validation, and assembling a `Scene` with its scales."""
from __future__ import annotations

import difflib
import math

import jax.numpy as jnp
import numpy as np

from .. import scales
from ..integrate import time_step_limits
from ..model import Domain, Model, Params, Particles, Scene, State


def lattice(lo, hi, dx: float) -> np.ndarray:
    """Square/cubic lattice of spacing ``dx`` filling [lo, hi), points at cell centres."""
    axes = [lo_a + dx * (np.arange(int(round((hi_a - lo_a) / dx))) + 0.5) for lo_a, hi_a in zip(lo, hi)]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grid], axis=-1)


def require_positive(**values):
    """Raise ValueError naming the first parameter that is not > 0."""
    for name, v in values.items():
        if v is None:
            continue
        arr = np.asarray(v, dtype=float)
        if not np.all(np.isfinite(arr)) or not np.all(arr > 0):
            raise ValueError(f"{name} must be > 0 (and finite), got {v}")


def require_range(name: str, value, lo=None, hi=None):
    if (lo is not None and not value >= lo) or (hi is not None and not value <= hi):
        raise ValueError(f"{name} must lie in [{lo if lo is not None else '-inf'}, "
                         f"{hi if hi is not None else 'inf'}], got {value}")


def check_kwargs(builder: str, given: dict, allowed):
    """Unknown keyword -> ValueError that suggests the closest allowed name."""
    for key in given:
        if key not in allowed:
            close = difflib.get_close_matches(key, list(allowed), n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise ValueError(f"{builder}: unknown parameter '{key}'{hint} Allowed: {', '.join(sorted(allowed))}")


def assemble(*, name: str, kwargs: dict, position, phase, is_wall, domain: Domain, dx: float,
             h_factor: float, rho0, eta, sigma: np.ndarray, gravity, length: float,
             height: float = 0.0, u_max: float | None = None, delta: float = 0.01,
             chi_factor: float = 2.0, chi: float | None = None, sound_speed: float | None = None,
             dt: float | None = None, dt_factor: float = 1.0, dtype: str = "float64",
             contact_line: str = "none", wall_stress: str = "B", no_slip: bool = True,
             info: dict | None = None) -> Scene:
    """Build a `Scene` from particles and physical data, choosing c, p0, χ and Δt by the
    documented rules (`sphjax.scales`, `sphjax.integrate.time_step_limits`) unless given."""
    require_positive(dx=dx, h_factor=h_factor, rho0=rho0, eta=eta, dt=dt, dt_factor=dt_factor,
                     sound_speed=sound_speed)
    if np.any(np.asarray(sigma) < 0):
        raise ValueError(f"surface tensions must be >= 0, got sigma matrix {np.asarray(sigma).tolist()}")
    dim, P = domain.dim, len(rho0)
    h = h_factor * dx
    g = np.asarray(gravity, dtype=float)
    g_mag = float(np.linalg.norm(g))
    sigma_max = float(np.max(sigma)) if np.size(sigma) else 0.0
    sigma_ff = float(np.max(sigma[:P, :P])) if P > 1 else 0.0
    u_max = math.sqrt(sigma_ff / (min(rho0) * length)) if u_max is None else u_max
    speeds = scales.sound_speeds(rho0, eta, sigma_max, h, length, u_max, g_mag, height, delta)
    if sound_speed is not None:
        speeds = [sound_speed] * P
    p0 = scales.reference_pressure(rho0, speeds)
    if chi is None:
        chi = scales.background_pressure(sigma_max, dx, length, max(rho0), g_mag, height, h_factor, chi_factor)
    c_max = math.sqrt(7.0 * p0 / min(rho0))
    limits = time_step_limits(h, c_max, u_max, min(e / r for e, r in zip(eta, rho0)), g_mag, sigma_max, min(rho0))
    dt_stable = min(limits.values())
    dt = dt_factor * dt_stable if dt is None else dt

    ftype = jnp.float64 if dtype == "float64" else jnp.float32
    phase = np.asarray(phase, dtype=np.int32)
    is_wall = np.asarray(is_wall, dtype=bool)
    rho_of = np.where(is_wall, rho0[0], np.asarray(rho0)[np.clip(phase, 0, P - 1)])
    mass = rho_of * dx**dim
    model = Model(dim=dim, n_phases=P, dx=dx, h=h, domain=domain, walls=bool(is_wall.any()),
                  gravity=g_mag > 0, surface_tension=sigma_max > 0, contact_line=contact_line,
                  wall_stress=wall_stress, no_slip=no_slip, dtype=dtype)
    n = len(phase)
    state = State(position=jnp.asarray(position, ftype), velocity=jnp.zeros((n, dim), ftype),
                  acceleration=jnp.zeros((n, dim), ftype), density=jnp.asarray(rho_of, ftype),
                  pressure=jnp.full((n,), chi, ftype), time=jnp.zeros((), ftype))
    particles = Particles(phase=jnp.asarray(phase), mass=jnp.asarray(mass, ftype), is_wall=jnp.asarray(is_wall))
    params = Params(sigma=jnp.asarray(sigma, ftype), rho0=jnp.asarray(rho0, ftype), eta=jnp.asarray(eta, ftype),
                    p0=jnp.asarray(p0, ftype), chi=jnp.asarray(chi, ftype), gravity=jnp.asarray(g, ftype),
                    dt=jnp.asarray(dt, ftype))
    meta = {"name": name, "kwargs": dict(kwargs), "sound_speed": c_max, "dt_limits": limits,
            "dt_stable": dt_stable, "n_fluid": int((~is_wall).sum()), "n_wall": int(is_wall.sum())}
    meta.update(info or {})
    return Scene(state=state, particles=particles, params=params, model=model, info=meta)


def sigma_matrix(n_phases: int, walls: bool, **named) -> np.ndarray:
    """Symmetric σ matrix ``[P+1, P+1]`` from names like sigma_12=1, sigma_1w=0.5."""
    from ..model import sigma_indices
    s = np.zeros((n_phases + 1, n_phases + 1))
    for key, value in named.items():
        i, j = sigma_indices(key, n_phases)
        s[i, j] = s[j, i] = value
    return s
