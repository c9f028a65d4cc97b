"""The measured window of `sensitivity` and `calibrate`: an equilibrated drop, then a window.

Equilibrate a scene without derivatives (`engine.rollout.run`), then run a window of
``n_window`` steps and average an observable θ (by default the contact angle) over the last
``average`` fraction of its per-chunk samples θ_1 … θ_n (one sample per chunk of the window):

    θ̄ = (1/m) Σ_{k=n−m+1}^{n} θ_k ,      m = n − ⌊n (1 − average)⌋  (at least one sample).

Its measurement noise (`noise`) is the standard error of that mean from the same samples,

    SE(θ̄) = s / √m ,    s² = Σ (θ_k − θ̄)² / (m − 1),

which assumes the m samples are independent draws about a steady mean: chunks longer than the
correlation time of the angle's fluctuations, and no drift left in the window. A drift or
correlated samples make the true uncertainty larger than SE (NaN for m < 2).

The window is compiled once per scene and cached, three ways: one member with its value, its
forward-mode and its reverse-mode Jacobian (`window_fns`), or a vmapped batch of members
(`batched_window_fn`, the rebuild decided for the batch). All are `engine.scan.chunked_scan`.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from ..drop_shape import contact_angle
from ..engine import allocate, make_rollout, rollout
from ..engine.neighbour_lists import broadcast, with_room
from ..engine.scan import chunked_scan, default_chunk
from ..engine.steps import batched_step
from ..integrate import initial_state, jitted_initial_state
from ..model import Params, Scene, State, sigma_indices

# Defaults of the window (time units of the scene; see sphjax.derivatives.slopes).
DEFAULTS = {"window": 6.0, "average": 0.25, "damping": 0.0, "delta": 0.2, "points": 5}


# ----------------------------------------------------------------------------- names and values


def param_names(wrt) -> tuple[str, ...]:
    """``wrt`` as a tuple of distinct names (one name or several)."""
    names = (wrt,) if isinstance(wrt, str) else tuple(wrt)
    if not names:
        raise ValueError("wrt: give at least one parameter name, e.g. wrt=('sigma_1w', 'sigma_2w')")
    for n in names:
        if not isinstance(n, str):
            raise TypeError(f"wrt: parameter names must be strings, got {n!r}")
    if len(set(names)) != len(names):
        raise ValueError(f"wrt: duplicate names in {names}")
    return names


def check_sigma_name(name: str, n_phases: int, who: str):
    """ValueError unless ``name`` is a named σ entry of a scene with ``n_phases`` phases."""
    try:
        sigma_indices(name, n_phases)
    except ValueError as err:
        raise ValueError(f"{who}: '{name}' is not a surface tension of this scene (phases 1..{n_phases} and w, "
                         f"e.g. sigma_12, sigma_1w): {err}") from None


def check_sigma_names(names, params: Params):
    for n in names:
        if not n.startswith("sigma_"):
            raise ValueError(f"wrt: '{n}' is not a surface tension; sensitivities are taken with respect to named "
                             f"σ entries such as sigma_1w, sigma_2w, sigma_12")
        check_sigma_name(n, params.n_phases, "wrt")


def with_values(params: Params, names, values) -> Params:
    return params.replace(**{n: values[i] for i, n in enumerate(names)})


def values_of(params: Params, names):
    """The named σ entries of ``params`` as one array."""
    return jnp.asarray([getattr(params, n) for n in names], dtype=params.sigma.dtype)


# ----------------------------------------------------------------------------- averages


def averaged_samples(samples, average: float):
    """The last ``average`` fraction of the per-chunk samples (leading axis), at least one."""
    n = samples.shape[0]
    return samples[min(n - 1, int(math.floor(n * (1.0 - average)))):]


def window_average(samples, average: float):
    """θ̄: the mean of `averaged_samples` (module docstring)."""
    return jnp.mean(averaged_samples(samples, average), axis=0)


def noise(samples, average: float):
    """SE(θ̄) = s/√m of the averaged samples (module docstring; its assumption), NaN for m < 2."""
    tail = np.asarray(averaged_samples(np.asarray(samples), average), float)
    m = tail.shape[0]
    if m < 2:
        return np.full(tail.shape[1:], np.nan) if tail.ndim > 1 else math.nan
    se = np.std(tail, axis=0, ddof=1) / math.sqrt(m)
    return se if tail.ndim > 1 else float(se)


# ----------------------------------------------------------------------------- the window


class Observable:
    """``fn(state, scene)`` with the scene closed over; hashable by identity (cache key)."""

    def __init__(self, fn: Callable, scene: Scene):
        self.fn, self.scene = fn, scene

    def __call__(self, state):
        return self.fn(state, self.scene)


def _scene_key(scene: Scene):
    """Identity of what compiled windows depend on besides Params (arguments): the particles, the
    wall geometry, the model, the info dict (the scene object observables close over).
    ``scene.replace(params=...)`` keeps the key, so calibration steps reuse the compiled code."""
    return (id(scene.particles), id(scene.walls), id(scene.info), scene.model)


_CACHE: dict = {}


def _cached(key, build):
    """Small cache of objects keyed by static data (keeps the scene alive with the key)."""
    if key not in _CACHE:
        if len(_CACHE) > 32:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = build()
    return _CACHE[key]


def observable_for(fn, scene) -> Observable:
    """The cached `Observable` of ``fn`` on ``scene`` (one per scene, so compiled code is shared)."""
    return _cached(("observable", id(fn), _scene_key(scene)), lambda: Observable(fn, scene))


@dataclasses.dataclass
class Plan:
    n_eq: int
    n_window: int
    chunk: int
    damping: float
    average: float


def _steps(span: float, dt: float, name: str) -> int:
    n = int(round(span / dt))
    if n < 1:
        raise ValueError(f"{name} = {span:.4g} is shorter than one time step dt = {dt:.4g}")
    return n


def make_plan(scene: Scene, t_start: float, t_end: float, window, average, damping, chunk, method) -> Plan:
    """Steps of the equilibration and of the window. ``method="raw"``: no equilibration, the
    whole span from ``t_start`` is the window."""
    dt = float(scene.params.dt)
    if method == "raw":
        n_w = _steps(t_end - t_start, dt, "t_end − t_start")
        return Plan(0, n_w, chunk or default_chunk(n_w), float(damping), float(average))
    window = DEFAULTS["window"] if window is None else float(window)
    if not window > 0:
        raise ValueError(f"window must be > 0, got {window}")
    if t_end - window < t_start - 1e-12:
        raise ValueError(f"t_end = {t_end:.4g} leaves no equilibration before the window of {window:.4g} "
                         f"(the run starts at t = {t_start:.4g}); use t_end >= {t_start + window:.4g}")
    n_w = _steps(window, dt, "window")
    n_eq = int(round((t_end - window - t_start) / dt))
    return Plan(n_eq, n_w, chunk or default_chunk(n_w), float(damping), float(average))


def window_fns(scene: Scene, names, plan: Plan, observable: Observable, method: str):
    """Jitted ``value(values, state0, nbrs, params)``, ``forward``, ``reverse`` (`jax.jacfwd` /
    `jax.jacrev`) of the window-averaged observable after ``plan.n_window`` steps; each returns
    ``(θ̄, final state, aux)`` (with the Jacobian first for forward and reverse).

    method "window": the entering state is held fixed (`stop_gradient`, an equilibrated state);
    "raw": it is the scene's initial state, whose accelerations are recomputed from the perturbed
    coefficients (the whole run is differentiated)."""
    key = (method, _scene_key(scene), names, plan.n_window, plan.chunk, plan.damping, plan.average,
           id(observable.fn))

    def build():
        roll = make_rollout(scene.model, plan.n_window, plan.chunk, plan.damping, observe=observable, checkpoint=True)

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
        nb = allocate(scene.model, scene.state.position)
        state = jitted_initial_state(scene.model)(scene.state, nb, scene.particles, params)
    if n_steps <= 0:
        return state
    state, _, _ = rollout.run(scene, n_steps, params, state, chunk=max(1, min(500, n_steps)))
    return state


def evaluate(fns, kind, values, state0, scene, params, extra_capacity=8):
    """Run one of the window functions with room for the neighbour list (`with_room`)."""
    def aux_of(out):
        return out[1][2] if kind != "value" else out[2]

    out, _, _ = with_room(lambda nb: fns[kind](values, state0, nb, params),
                          allocate(scene.model, state0.position, extra_capacity),
                          lambda extra: allocate(scene.model, state0.position, extra),
                          overflowed=lambda out, k: bool(aux_of(out)["overflow"]))
    return out


@functools.lru_cache(maxsize=16)
def batched_window_fn(model, n_steps: int, chunk: int, damping: float, observable: Observable):
    """Jitted ``f(states[B], nbrs[B], particles, params[B]) -> (states, nbrs, aux)``, the window
    for a batch of members, ``aux["observed"]`` the samples ``[n_chunks, B]``."""
    run = chunked_scan(batched_step(model, damping), n_steps, chunk=chunk,
                       observe=lambda state, particles, params: observable(state), batched=True)
    return jax.jit(run)


def batched_window(scene: Scene, states, params_b, plan: Plan, observable: Observable, extra_capacity: int = 8):
    """Run the window for a batch (``states``, ``params_b`` with a leading axis B) from the
    common positions of ``states[0]``, with room: ``(final states, samples [n_chunks, B])``."""
    size = params_b.sigma.shape[0]
    fn = batched_window_fn(scene.model, plan.n_window, plan.chunk, plan.damping, observable)
    start = jax.tree.map(lambda a: a[0], states)

    def lists(extra):
        return broadcast(allocate(scene.model, start.position, extra), size)

    (final, _, aux), _, _ = with_room(lambda nb: fn(states, nb, scene.particles, params_b), lists(extra_capacity),
                                      lists, overflowed=lambda out, k: bool(out[2]["overflow"]))
    return final, aux["observed"]


def measure(scene: Scene, t_end: float, *, window: float | None = None, average: float | None = None,
            damping: float | None = None, state: State | None = None, observable: Callable = contact_angle,
            chunk: int | None = None):
    """The window-averaged observable of the procedure `sensitivity` uses, without derivatives:
    ``(θ̄, final_state, SE(θ̄))`` (module docstring)."""
    average = DEFAULTS["average"] if average is None else float(average)
    damping = DEFAULTS["damping"] if damping is None else float(damping)
    start = scene.state if state is None else state
    plan = make_plan(scene, float(start.time), float(t_end), window, average, damping, chunk, "window")
    obs = observable_for(observable, scene)
    names = ("sigma_12",)
    fns = window_fns(scene, names, plan, obs, "window")
    state0 = equilibrate(scene, scene.params, state, plan.n_eq)
    value, final, aux = evaluate(fns, "value", values_of(scene.params, names), state0, scene, scene.params)
    return float(value), final, noise(aux["observed"], plan.average)
