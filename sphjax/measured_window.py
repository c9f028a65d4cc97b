"""The measured window shared by `sensitivity` and `calibration`.

Equilibrate a scene without derivatives (a plain jitted rollout), then run a window of
``n_window`` steps and average an observable (by default the contact angle) over the last
``average`` fraction of its per-chunk samples. The window is built three ways, each compiled
once per scene and cached: one member with its value, its forward-mode and its reverse-mode
Jacobian (`window_fns`), or a vmapped batch of members (`batched_window_fn`). See
`sphjax.sensitivity` for why the equilibrium sensitivity is measured this way.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import Callable

import jax
import jax.numpy as jnp

from . import rollout
from .drop_shape import contact_angle
from .integrate import initial_state, jitted_initial_state
from .model import Params, Scene, State

# Defaults of the window (time units of the scene; see sphjax.sensitivity).
DEFAULTS = {"window": 6.0, "average": 0.25, "damping": 0.0, "delta": 0.2, "points": 5}


# ----------------------------------------------------------------------------- helpers


def param_names(wrt) -> tuple[str, ...]:
    names = (wrt,) if isinstance(wrt, str) else tuple(wrt)
    if not names:
        raise ValueError("wrt: give at least one parameter name, e.g. wrt=('sigma_1w', 'sigma_2w')")
    for n in names:
        if not isinstance(n, str):
            raise TypeError(f"wrt: parameter names must be strings, got {n!r}")
    if len(set(names)) != len(names):
        raise ValueError(f"wrt: duplicate names in {names}")
    return names


def check_sigma_names(names, params: Params):
    for n in names:
        if not n.startswith("sigma_"):
            raise ValueError(f"wrt: '{n}' is not a surface tension; sensitivities are taken with respect to named "
                             f"σ entries such as sigma_1w, sigma_2w, sigma_12")
        from .batch import _check_sigma_name
        _check_sigma_name(n, params.n_phases, "wrt")


def with_values(params: Params, names, values) -> Params:
    return params.replace(**{n: values[i] for i, n in enumerate(names)})


def _steps(span: float, dt: float, name: str) -> int:
    n = int(round(span / dt))
    if n < 1:
        raise ValueError(f"{name} = {span:.4g} is shorter than one time step dt = {dt:.4g}")
    return n


class Observable:
    """``fn(state, scene)`` with the scene closed over; hashable by identity (cache key)."""

    def __init__(self, fn: Callable, scene: Scene):
        self.fn, self.scene = fn, scene

    def __call__(self, state):
        return self.fn(state, self.scene)


_CACHE: dict = {}


def _scene_key(scene: Scene):
    """Identity of what the compiled window depends on besides Params (which are arguments):
    the particles, the info dict (observables read it) and the model. ``scene.replace(params=...)``
    keeps the key, so calibration steps reuse the compiled code."""
    return (id(scene.particles), id(scene.info), scene.model)


def _cached(key, build):
    """Small cache of jitted functions keyed by static data (keeps the scene alive with the key)."""
    if key not in _CACHE:
        if len(_CACHE) > 16:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = build()
    return _CACHE[key]


def window_average(samples, average: float):
    """Mean of the last ``average`` fraction of the per-chunk samples (at least one sample)."""
    n = samples.shape[0]
    first = min(n - 1, int(math.floor(n * (1.0 - average))))
    return jnp.mean(samples[first:], axis=0)


# ----------------------------------------------------------------------------- the window


@dataclasses.dataclass
class Plan:
    n_eq: int
    n_window: int
    chunk: int
    damping: float
    average: float


def make_plan(scene: Scene, t_start: float, t_end: float, window, average, damping, chunk, method) -> Plan:
    dt = float(scene.params.dt)
    if method == "raw":
        n_w = _steps(t_end - t_start, dt, "t_end − t_start")
        return Plan(0, n_w, chunk or rollout.default_chunk(n_w), float(damping), float(average))
    window = DEFAULTS["window"] if window is None else float(window)
    if not window > 0:
        raise ValueError(f"window must be > 0, got {window}")
    if t_end - window < t_start - 1e-12:
        raise ValueError(f"t_end = {t_end:.4g} leaves no equilibration before the window of {window:.4g} "
                         f"(the run starts at t = {t_start:.4g}); use t_end >= {t_start + window:.4g}")
    n_w = _steps(window, dt, "window")
    n_eq = int(round((t_end - window - t_start) / dt))
    return Plan(n_eq, n_w, chunk or rollout.default_chunk(n_w), float(damping), float(average))


def window_fns(scene: Scene, names, plan: Plan, observable: Observable, method: str):
    """Jitted ``value(values, state0, nbrs, params)``, ``forward``, ``reverse`` (`jax.jacfwd` /
    `jax.jacrev`) of the window-averaged observable after ``plan.n_window`` steps.

    method "window": the entering state is held fixed (`stop_gradient`, an equilibrated state);
    "raw": it is the scene's initial state, whose accelerations are recomputed from the perturbed
    coefficients (the whole run is differentiated)."""
    key = (method, _scene_key(scene), names, plan.n_window, plan.chunk, plan.damping, plan.average,
           id(observable.fn))

    def build():
        roll = rollout.make_rollout(scene.model, plan.n_window, plan.chunk, plan.damping, observe=observable,
                                    checkpoint=True)

        def f(values, state0, nbrs, params):
            p = with_values(params, names, values)
            if method == "raw":
                state0 = initial_state(state0, nbrs, scene.particles, p, scene.model)
            else:
                state0 = jax.lax.stop_gradient(state0)
            st, nb, aux = roll(state0, nbrs, scene.particles, p)
            value = window_average(aux["observed"], plan.average)
            return value, (value, st, aux)

        return {"value": jax.jit(lambda v, s, n, p: f(v, s, n, p)[1]),
                "forward": jax.jit(jax.jacfwd(f, has_aux=True)), "reverse": jax.jit(jax.jacrev(f, has_aux=True)),
                "scene": scene, "observable": observable}

    return _cached(key, build)


def equilibrate(scene: Scene, params: Params, state: State | None, n_steps: int):
    """Run ``n_steps`` without derivatives; returns the state (the scene's initial state, with
    accelerations computed, when n_steps = 0 and no state is given)."""
    if state is None:
        nb = rollout.allocate(scene.model, scene.state.position)
        state = jitted_initial_state(scene.model)(scene.state, nb, scene.particles, params)
    if n_steps <= 0:
        return state
    state, _, _ = rollout.run(scene, n_steps, params, state, chunk=max(1, min(500, n_steps)))
    return state


def evaluate(fns, kind, values, state0, scene, params, extra_capacity=8):
    """Run one of the window functions, re-allocating the list on overflow."""
    nbrs = rollout.allocate(scene.model, state0.position, extra_capacity)
    for attempt in range(rollout.MAX_REALLOCATIONS + 1):
        out = fns[kind](values, state0, nbrs, params)
        aux = out[1][2] if kind != "value" else out[2]
        if not bool(aux["overflow"]):
            return out
        nbrs = rollout.allocate(scene.model, state0.position, max(8, nbrs.idx.shape[1] // 4) * (attempt + 2))
    raise RuntimeError("the neighbour list kept overflowing in the measured window")


@functools.lru_cache(maxsize=16)
def batched_window_fn(model, n_steps: int, chunk: int, damping: float, observable: Observable):
    """Jitted ``f(states[B], nbrs[B], particles, params[B]) -> (states, nbrs, samples[n_chunks, B])``:
    the window for a batch of members (`rollout.batched_step`: rebuilds decided for the batch)."""
    bstep = rollout.batched_step(model, damping)
    chunk, n_full, rest = rollout.plan_chunks(n_steps, chunk)

    def f(states, nbrs, particles, params):
        def steps(length):
            def body(c, _):
                st, nb = c
                st, nb, _, _ = bstep(st, nb, particles, params)
                return (st, nb), None
            return lambda c: jax.lax.scan(body, c, None, length=length)[0]

        def outer(c, _):
            c = steps(chunk)(c)
            return c, jax.vmap(observable)(c[0])

        c = (states, nbrs)
        samples = []
        if n_full:
            c, obs = jax.lax.scan(outer, c, None, length=n_full)
            samples.append(obs)
        if rest:
            c = steps(rest)(c)
            samples.append(jax.vmap(observable)(c[0])[None])
        return c[0], c[1], jnp.concatenate(samples)

    return jax.jit(f)


_OBS: dict = {}


def observable_for(fn, scene):
    key = (id(fn), _scene_key(scene))
    if key not in _OBS:
        if len(_OBS) > 32:
            _OBS.pop(next(iter(_OBS)))
        _OBS[key] = Observable(fn, scene)
    return _OBS[key]


def measure(scene: Scene, t_end: float, *, window: float | None = None, average: float | None = None,
            damping: float | None = None, state: State | None = None, observable: Callable = contact_angle,
            chunk: int | None = None):
    """The window-averaged angle of the procedure `sensitivity` uses, without derivatives:
    ``(angle, final_state)``."""
    average = DEFAULTS["average"] if average is None else float(average)
    damping = DEFAULTS["damping"] if damping is None else float(damping)
    start = scene.state if state is None else state
    plan = make_plan(scene, float(start.time), float(t_end), window, average, damping, chunk, "window")
    obs = observable_for(observable, scene)
    names = ("sigma_12",)
    values = jnp.asarray([scene.params.sigma_12], dtype=scene.params.sigma.dtype)
    fns = window_fns(scene, names, plan, obs, "window")
    state0 = equilibrate(scene, scene.params, state, plan.n_eq)
    value, final, _ = evaluate(fns, "value", values, state0, scene, scene.params)
    return float(value), final
