"""Time integration: velocity Verlet (kick–drift–kick) with density summation, docs/method.md §9,
and the time-step criteria of docs/method.md §8."""
from __future__ import annotations

import functools
import math

import jax

from .model import Model, Params, Particles, State
from .neighbours import NeighbourSearch, shift_fn
from .physics.forces import acceleration


def initial_state(state: State, nbrs, particles: Particles, params: Params, model: Model) -> State:
    """Fill in a⁰, ρ⁰, p⁰ from the initial positions and velocities."""
    acc, rho, p = acceleration(state.position, state.velocity, nbrs, particles, params, model,
                               state.pressure)
    return state.replace(acceleration=acc, density=rho, pressure=p)


@functools.lru_cache(maxsize=32)
def jitted_initial_state(model: Model):
    """`initial_state` jitted for ``model``: ``f(state, nbrs, particles, params) -> State``, for
    host code (run eagerly, its few hundred operations would be dispatched one by one)."""
    return jax.jit(lambda state, nbrs, particles, params: initial_state(state, nbrs, particles, params, model))


def verlet_step(search: NeighbourSearch):
    """Return ``step(state, nbrs, particles, params) -> (state, nbrs)`` for ``search.model``.

        v^{n+1/2} = v^n + Δt/2 a^n ;  x^{n+1} = x^n + Δt v^{n+1/2} ;  neighbours at x^{n+1} ;
        a^{n+1} = a(x^{n+1}, v^{n+1/2}) ;  v^{n+1} = v^{n+1/2} + Δt/2 a^{n+1}
    Wall particles have zero velocity and acceleration, so they never move.
    """
    model = search.model
    shift = shift_fn(model.domain)

    def step(state: State, nbrs, particles: Particles, params: Params):
        dt = params.dt
        v_half = state.velocity + 0.5 * dt * state.acceleration
        x = shift(state.position, dt * v_half)
        nbrs = search.update(x, nbrs)
        acc, rho, p = acceleration(x, v_half, nbrs, particles, params, model, state.pressure)
        v = v_half + 0.5 * dt * acc
        return State(x, v, acc, rho, p, state.time + dt), nbrs

    return step


def time_step_limits(h: float, sound_speed: float, max_speed: float, nu_max: float,
                     gravity: float, sigma_max: float, rho_min: float) -> dict:
    """The four criteria of docs/method.md §8 (a criterion that does not apply is ∞):

        acoustic   0.25 h/(c + |v|max)         viscous    0.125 h²/ν_max
        body force 0.25 (h/|g|)^(1/2)          capillary  0.25 (ρ_min h³/(2π σ_max))^(1/2)
    """
    inf = math.inf
    return {
        "acoustic": 0.25 * h / (sound_speed + max_speed),
        "viscous": 0.125 * h**2 / nu_max if nu_max > 0 else inf,
        "body_force": 0.25 * math.sqrt(h / gravity) if gravity > 0 else inf,
        "capillary": 0.25 * math.sqrt(rho_min * h**3 / (2 * math.pi * sigma_max)) if sigma_max > 0 else inf,
    }
