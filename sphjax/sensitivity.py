"""Derivatives of the equilibrium contact angle with respect to the wall tensions, and calibration.

    angle, grads = sphjax.sensitivity(scene, t_end=8.0, wrt=("sigma_1w", "sigma_2w"))
    grads["sigma_1w"]                     # dθ/dσ¹ʷ in degrees per unit σ
    fit = sphjax.calibrate(scene, target_angle=60.0, wrt="sigma_1w")
    fit.value, fit.history["angle"]

Why not differentiate the whole run. The angle after K steps from the initial rectangle is a
function of σ, but its derivative through K steps of particle dynamics is not the derivative of
the equilibrium angle (a smooth function of σ: Young's law), which is what users want. On a toy
model it grew exponentially with K (chaos, ../shared/reference/JAX-NOTES.md); on the sessile
drop it matches small-step finite differences for 12 000 steps but is the pinned response below
and turns erratic after t ≈ 7 (``experiments/results/gradient_raw.json``).

What the measurements show (``experiments/gradient_study.py``; small sessile drop, Δx = 1/15,
variant B, θ = 90°, Young: dθ/dσ¹ʷ = 57.3 °/σ):

* the exact derivative of the simulation (forward = reverse = central differences with a small
  step, to 1e-4) is 13–15 °/σ after one time unit and then drifts (to < 0 after 2.5 units of a
  window started at equilibrium): the contact line is *pinned* under infinitesimal changes of σ.
  Wall particles take the image phase of their nearest fluid particle — a discrete choice — so
  the contact line moves in whole particle spacings and the tangent cannot see it move;
* the angle after a finite change of σ is a staircase (steps of ~9° at Δx = 1/15, reached after
  2.5–5 time units); the slope of the staircase over ±0.2 in σ is 54–55 °/σ (−4 to −6 %).

Two ways of measuring it.

``method="equilibrium"`` (the default):

1. equilibrate: run from the scene's state to ``t_end − window`` with the scene's σ, no
   derivative (a plain jitted rollout);
2. measured window: from that state run ``window`` time units for a small batch of
   coefficients around σ (one vmapped batch, `rollout.batched_step`), each member's angle
   averaged over the last ``average`` fraction of the window;
3. the least-squares slope of those angles against σ (a smoothed central difference).

``method="window"``: step 2 for the scene's σ only, differentiated (the state entering the
window held fixed, `stop_gradient`; the window optionally damped) in forward mode
(``jax.jacfwd``: one tangent per parameter, no tape) or reverse mode (``jax.jacrev`` through
the checkpointed chunks of `sphjax.rollout`: memory ~ chunks + chunk length carries). It is
exactly the derivative of a well-defined procedure (forward = reverse = `finite_difference`
with a small step, to 1e-3). Whether that is the equilibrium sensitivity depends on the wall
treatment and on the state entering the window:

* with the paper's nearest-neighbour image phase (``contact_line="image"``) the wall colour
  is a discrete choice, the contact line moves in whole particle spacings, and the exact
  derivative is the response of a *pinned* contact line (13–15 °/σ for Young's 57.3);
* with the smooth image colour (the scenes' default) the contact line moves continuously and
  the derivative sees it: 59.1 °/σ for Young's 57.3 at σ¹ʷ = σ²ʷ = 0 (Δx = 1/15); but from a
  drop still relaxing into the window (σ¹ʷ = σ²ʷ = 1, angle rising from 83.6° at the window's
  start) it gave 103 °/σ, where the stencil gave 64 (notebooks/calibration.ipynb).

So the stencil, which measures the slope of the angle the window reaches over a finite range
of σ, stays the default: it is the more robust estimate of the equilibrium slope (+12 % on
that case), and the only one for the image phase.

Both are valid only when the state entering the window is equilibrated (kinetic energy decayed)
and the window is long enough for the drop to re-settle: check by comparing two window lengths
(and, for the stencil, two values of delta).

``method="raw"`` differentiates the whole run from the scene's state (for studies; chaotic for
long runs).
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from . import rollout
from .drop_shape import contact_angle
from .integrate import initial_state, jitted_initial_state
from .model import Params, Scene, State

__all__ = ["sensitivity", "calibrate", "finite_difference", "measure", "Calibration", "DEFAULTS"]

# Defaults of the window method (time units of the scene; see the module docstring).
DEFAULTS = {"window": 6.0, "average": 0.25, "damping": 0.0, "delta": 0.2, "points": 5}
MODES = ("forward", "reverse")
METHODS = ("equilibrium", "window", "raw")



# ----------------------------------------------------------------------------- helpers


def _names(wrt) -> tuple[str, ...]:
    names = (wrt,) if isinstance(wrt, str) else tuple(wrt)
    if not names:
        raise ValueError("wrt: give at least one parameter name, e.g. wrt=('sigma_1w', 'sigma_2w')")
    for n in names:
        if not isinstance(n, str):
            raise TypeError(f"wrt: parameter names must be strings, got {n!r}")
    if len(set(names)) != len(names):
        raise ValueError(f"wrt: duplicate names in {names}")
    return names


def _check_names(names, params: Params):
    for n in names:
        if not n.startswith("sigma_"):
            raise ValueError(f"wrt: '{n}' is not a surface tension; sensitivities are taken with respect to named "
                             f"σ entries such as sigma_1w, sigma_2w, sigma_12")
        from .batch import _check_sigma_name
        _check_sigma_name(n, params.n_phases, "wrt")


def _with(params: Params, names, values) -> Params:
    return params.replace(**{n: values[i] for i, n in enumerate(names)})


def _steps(span: float, dt: float, name: str) -> int:
    n = int(round(span / dt))
    if n < 1:
        raise ValueError(f"{name} = {span:.4g} is shorter than one time step dt = {dt:.4g}")
    return n


class _Observable:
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


def _window_average(samples, average: float):
    """Mean of the last ``average`` fraction of the per-chunk samples (at least one sample)."""
    n = samples.shape[0]
    first = min(n - 1, int(math.floor(n * (1.0 - average))))
    return jnp.mean(samples[first:], axis=0)


# ----------------------------------------------------------------------------- the measured window


@dataclasses.dataclass
class _Plan:
    n_eq: int
    n_window: int
    chunk: int
    damping: float
    average: float


def _plan(scene: Scene, t_start: float, t_end: float, window, average, damping, chunk, method) -> _Plan:
    dt = float(scene.params.dt)
    if method == "raw":
        n_w = _steps(t_end - t_start, dt, "t_end − t_start")
        return _Plan(0, n_w, chunk or rollout.default_chunk(n_w), float(damping), float(average))
    window = DEFAULTS["window"] if window is None else float(window)
    if not window > 0:
        raise ValueError(f"window must be > 0, got {window}")
    if t_end - window < t_start - 1e-12:
        raise ValueError(f"t_end = {t_end:.4g} leaves no equilibration before the window of {window:.4g} "
                         f"(the run starts at t = {t_start:.4g}); use t_end >= {t_start + window:.4g}")
    n_w = _steps(window, dt, "window")
    n_eq = int(round((t_end - window - t_start) / dt))
    return _Plan(n_eq, n_w, chunk or rollout.default_chunk(n_w), float(damping), float(average))


def _rollout_fns(scene: Scene, names, plan: _Plan, observable: _Observable, method: str):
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
            p = _with(params, names, values)
            if method == "raw":
                state0 = initial_state(state0, nbrs, scene.particles, p, scene.model)
            else:
                state0 = jax.lax.stop_gradient(state0)
            st, nb, aux = roll(state0, nbrs, scene.particles, p)
            value = _window_average(aux["observed"], plan.average)
            return value, (value, st, aux)

        return {"value": jax.jit(lambda v, s, n, p: f(v, s, n, p)[1]),
                "forward": jax.jit(jax.jacfwd(f, has_aux=True)), "reverse": jax.jit(jax.jacrev(f, has_aux=True)),
                "scene": scene, "observable": observable}

    return _cached(key, build)


def _equilibrate(scene: Scene, params: Params, state: State | None, n_steps: int):
    """Run ``n_steps`` without derivatives; returns the state (the scene's initial state, with
    accelerations computed, when n_steps = 0 and no state is given)."""
    if state is None:
        nb = rollout.allocate(scene.model, scene.state.position)
        state = jitted_initial_state(scene.model)(scene.state, nb, scene.particles, params)
    if n_steps <= 0:
        return state
    state, _, _ = rollout.run(scene, n_steps, params, state, chunk=max(1, min(500, n_steps)))
    return state


def _evaluate(fns, kind, values, state0, scene, params, extra_capacity=8):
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
def _batched_window_fn(model, n_steps: int, chunk: int, damping: float, observable: _Observable):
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


def _stencil(names, values, delta: float, points: int):
    """Members of the equilibrium stencil: ``(rows[B, n_names], which)``. Row 0 is the centre;
    then, for each name in turn, the nonzero offsets of ``linspace(−δ, δ, points)`` applied to
    that name alone. ``which[k] = (name index, offset)`` ((−1, 0) for the centre)."""
    offsets = np.linspace(-delta, delta, points)
    rows, which = [np.asarray(values, float)], [(-1, 0.0)]
    for i in range(len(names)):
        for o in offsets:
            if o == 0.0:
                continue
            v = np.asarray(values, float).copy()
            v[i] += o
            rows.append(v)
            which.append((i, float(o)))
    return np.stack(rows), which


def _equilibrium_sensitivity(scene, names, values, state0, plan: _Plan, obs: _Observable, delta: float,
                             points: int):
    """Angle at the centre and the least-squares slope of the window-averaged angle over the
    stencil of each name (central difference for points = 2 or 3), all members in one batch."""
    rows, which = _stencil(names, np.asarray(values), delta, points)
    B = rows.shape[0]
    dtype = scene.params.sigma.dtype
    params_b = jax.tree.map(lambda a: jnp.broadcast_to(a, (B,) + a.shape), scene.params)
    params_b = params_b.replace(**{n: jnp.asarray(rows[:, i], dtype) for i, n in enumerate(names)})
    states = jax.tree.map(lambda a: jnp.broadcast_to(a, (B,) + jnp.shape(a)), state0)
    fn = _batched_window_fn(scene.model, plan.n_window, plan.chunk, plan.damping, obs)
    extra = 8
    for attempt in range(rollout.MAX_REALLOCATIONS + 1):
        nb = rollout.allocate(scene.model, state0.position, extra)
        nbrs = jax.tree.map(lambda a: jnp.broadcast_to(a, (B,) + jnp.shape(a)), nb)
        final, nbrs_out, samples = fn(states, nbrs, scene.particles, params_b)
        if not bool(jnp.any(nbrs_out.did_buffer_overflow != 0)):
            break
        extra = max(8, nb.idx.shape[1] // 4) * (attempt + 2)
    else:
        raise RuntimeError("the neighbour list kept overflowing in the measured window")
    averaged = np.asarray(_window_average(samples, plan.average))  # [B]
    if not np.all(np.isfinite(averaged)):
        raise FloatingPointError(f"sensitivity: non-finite window angles {averaged}")
    grads = {}
    for i, n in enumerate(names):
        idx = [0] + [k for k, (j, _) in enumerate(which) if j == i]
        x = rows[idx, i] - rows[0, i]
        y = averaged[idx]
        grads[n] = float(np.sum((x - x.mean()) * (y - y.mean())) / np.sum((x - x.mean()) ** 2))
    info = {"members": rows.tolist(), "angles": averaged.tolist(), "samples": np.asarray(samples).T.tolist()}
    return float(averaged[0]), grads, jax.tree.map(lambda a: a[0], final), info


# ----------------------------------------------------------------------------- public API


def sensitivity(scene: Scene, t_end: float, wrt: str | Sequence[str] = ("sigma_1w", "sigma_2w"),
                mode: str = "forward", *, method: str = "equilibrium", window: float | None = None,
                average: float | None = None, damping: float | None = None, delta: float | None = None,
                points: int | None = None, state: State | None = None, observable: Callable = contact_angle,
                chunk: int | None = None, return_state: bool = False, return_info: bool = False):
    """The measured contact angle and its derivatives: ``(angle, {name: dθ/dname})``.

    Angles in degrees, derivatives in degrees per unit σ, both floats.

    t_end       the end of the measured window (absolute time). The run is equilibrated without
                derivatives up to ``t_end − window``; the window starts from that state.
    wrt         a named σ entry or several (``"sigma_1w"``, ``("sigma_1w", "sigma_2w")``, ...).
    method      "equilibrium" (default): the stencil below; "window" or "raw": autodiff.
                "window": autodiff through the measured window (``mode`` forward or reverse): the
                exact derivative of the window procedure; with the smooth image colour and an
                equilibrated state it approaches the equilibrium sensitivity (module docstring).
                "equilibrium": the window is run for a batch of coefficients, the centre and σ +
                ``points`` − 1 offsets in [−δ, δ] per name (default δ = 0.2, points = 5: offsets
                ±0.1, ±0.2; one vmapped batch), and the least-squares slope of the window-averaged
                angle against σ is returned (a central difference for points = 2 or 3). δ must
                exceed the σ-width of one step of the contact line where it moves by whole
                particle spacings (the "image" phase: the simulated equilibrium angle is then a
                staircase in σ, steps of ~9° at Δx = 1/15, whose smoothed slope is the
                equilibrium sensitivity, while its exact derivative is the pinned response).
                "raw": autodiff through the whole run (for studies; chaotic for long runs).
    mode        for "window" and "raw": "forward" (`jax.jacfwd`, one tangent per name, no tape) or
                "reverse" (`jax.jacrev` through checkpointed chunks). Both agree to round-off.
                Ignored by "equilibrium".
    window, average, damping   the measured window: its length (time, default 6: the perturbed
                drop needs 3–5 time units to re-pin at Δx = 1/15), the fraction of it over which
                the angle is averaged (default ¼), the velocity damping rate in it (default 0;
                a static equilibrium is unchanged by damping).
    delta, points  the stencil of "equilibrium" (see above).
    state       start from this state (e.g. a previous result's) instead of the scene's.
    observable  ``fn(state, scene) -> scalar`` (default: the contact angle).
    chunk       steps per (checkpointed) chunk of the window (default ≈ √steps); the angle is
                sampled once per chunk for the window average.
    return_state  also return the centre member's final state (warm start for the next call).
    return_info   also return a dict (members, their window angles and samples, for "equilibrium").

    Valid when the state entering the window is equilibrated (kinetic energy decayed) and the
    window is long enough for the drop to re-settle after the change of σ: check by comparing two
    window lengths and two values of delta.
    """
    names = _names(wrt)
    _check_names(names, scene.params)
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    average = DEFAULTS["average"] if average is None else float(average)
    if not 0 < average <= 1:
        raise ValueError(f"average must be in (0, 1], got {average}")
    damping = DEFAULTS["damping"] if damping is None else float(damping)
    if damping < 0:
        raise ValueError(f"damping must be >= 0, got {damping}")
    delta = DEFAULTS["delta"] if delta is None else float(delta)
    if not delta > 0:
        raise ValueError(f"delta must be > 0, got {delta}")
    points = DEFAULTS["points"] if points is None else points
    if not (isinstance(points, int) and points >= 2):
        raise ValueError(f"points must be an integer >= 2, got {points!r}")
    start = scene.state if state is None else state
    t0 = float(start.time)
    if not float(t_end) > t0:
        raise ValueError(f"t_end = {t_end} must exceed the start time {t0}")
    plan = _plan(scene, t0, float(t_end), window, average, damping, chunk, method)
    obs = _observable_for(observable, scene)
    params = scene.params
    values = jnp.asarray([params.__getattr__(n) for n in names], dtype=params.sigma.dtype)
    info = {"method": method, "t_window_start": None}
    state0 = start if method == "raw" else _equilibrate(scene, params, state, plan.n_eq)
    info["t_window_start"] = float(state0.time)
    if method == "equilibrium":
        value, grads, final, extra = _equilibrium_sensitivity(scene, names, values, state0, plan, obs, delta,
                                                              points)
        info.update(extra, delta=delta)
    else:
        fns = _rollout_fns(scene, names, plan, obs, method)
        jac, (value, final, aux) = _evaluate(fns, mode, values, state0, scene, params)
        jac = np.asarray(jac)
        if not np.all(np.isfinite(jac)) or not np.isfinite(float(value)):
            raise FloatingPointError(f"sensitivity: non-finite result (angle {float(value)}, derivatives {jac})")
        grads = {n: float(jac[i]) for i, n in enumerate(names)}
        value = float(value)
    out = (value, grads)
    if return_state:
        out = out + (final,)
    if return_info:
        out = out + (info,)
    return out


_OBS: dict = {}


def _observable_for(fn, scene):
    key = (id(fn), _scene_key(scene))
    if key not in _OBS:
        if len(_OBS) > 32:
            _OBS.pop(next(iter(_OBS)))
        _OBS[key] = _Observable(fn, scene)
    return _OBS[key]


def finite_difference(scene: Scene, t_end: float, wrt: str | Sequence[str] = ("sigma_1w", "sigma_2w"),
                      step: float = 1e-6, *, method: str = "window", window: float | None = None,
                      average: float | None = None, damping: float | None = None, state: State | None = None,
                      observable: Callable = contact_angle, chunk: int | None = None):
    """Central finite differences ``(value(σ + h) − value(σ − h)) / 2h`` of exactly the procedure
    `sensitivity(method="window" or "raw")` differentiates (same equilibrated state, same window,
    same average), one run per evaluation. Returns ``(angle, {name: derivative})``.

    The procedure is piecewise smooth in σ: discrete events (a wall particle's image phase
    flipping, a neighbour rebuild) happen on whole steps, so for a small ``step`` both runs see
    the same events and the difference matches autodiff; a larger step straddles events and
    measures the secant instead (that is what ``method="equilibrium"`` does on purpose)."""
    if method not in ("window", "raw"):
        raise ValueError(f"finite_difference: method must be 'window' or 'raw', got {method!r}")
    names = _names(wrt)
    _check_names(names, scene.params)
    average = DEFAULTS["average"] if average is None else float(average)
    damping = DEFAULTS["damping"] if damping is None else float(damping)
    start = scene.state if state is None else state
    plan = _plan(scene, float(start.time), float(t_end), window, average, damping, chunk, method)
    obs = _observable_for(observable, scene)
    params = scene.params
    values = jnp.asarray([params.__getattr__(n) for n in names], dtype=params.sigma.dtype)
    fns = _rollout_fns(scene, names, plan, obs, method)
    state0 = start if method == "raw" else _equilibrate(scene, params, state, plan.n_eq)
    centre = float(_evaluate(fns, "value", values, state0, scene, params)[0])
    grads = {}
    for i, n in enumerate(names):
        e = jnp.zeros_like(values).at[i].set(step)
        up = float(_evaluate(fns, "value", values + e, state0, scene, params)[0])
        down = float(_evaluate(fns, "value", values - e, state0, scene, params)[0])
        grads[n] = (up - down) / (2 * step)
    return centre, grads


# ----------------------------------------------------------------------------- calibration


@dataclasses.dataclass
class Calibration:
    """Result of `calibrate`: the final parameter ``value`` (dict name -> float), the measured
    ``angle`` there, and ``history`` (lists per optimiser step: values (dict of lists), angle,
    loss, grad (dθ/dσ per name), time (simulated time at the end of each step)), ``young``
    (Young's-law value of the calibrated parameter for the target angle, if it applies),
    ``state`` (the final equilibrated state) and ``converged``."""

    value: dict
    angle: float
    history: dict
    young: dict
    state: State
    converged: bool
    target: float


def _young_value(scene: Scene, name: str, target: float, params: Params):
    """σ that Young's law cos θ = (σ²ʷ − σ¹ʷ)/σ¹² gives for ``target`` with the others fixed."""
    c = math.cos(math.radians(target))
    s12, s1w, s2w = float(params.sigma_12), float(params.sigma_1w), float(params.sigma_2w)
    if name == "sigma_1w":
        return s2w - s12 * c
    if name == "sigma_2w":
        return s1w + s12 * c
    return None


def measure(scene: Scene, t_end: float, *, window: float | None = None, average: float | None = None,
            damping: float | None = None, state: State | None = None, observable: Callable = contact_angle,
            chunk: int | None = None):
    """The window-averaged angle of the procedure `sensitivity` uses, without derivatives:
    ``(angle, final_state)``."""
    average = DEFAULTS["average"] if average is None else float(average)
    damping = DEFAULTS["damping"] if damping is None else float(damping)
    start = scene.state if state is None else state
    plan = _plan(scene, float(start.time), float(t_end), window, average, damping, chunk, "window")
    obs = _observable_for(observable, scene)
    names = ("sigma_12",)
    values = jnp.asarray([scene.params.sigma_12], dtype=scene.params.sigma.dtype)
    fns = _rollout_fns(scene, names, plan, obs, "window")
    state0 = _equilibrate(scene, scene.params, state, plan.n_eq)
    value, final, _ = _evaluate(fns, "value", values, state0, scene, scene.params)
    return float(value), final


def calibrate(scene: Scene, target_angle: float, wrt: str = "sigma_1w", steps: int = 15, *,
              learning_rate: float = 1.0, optimizer=None, preconditioner: str | None = "gauss-newton",
              slope: str = "secant", method: str = "equilibrium", mode: str = "forward",
              t_equilibrate: float = 6.0, t_relax: float = 0.0, window: float | None = None,
              average: float | None = None, damping: float | None = None, delta: float | None = None,
              tol: float = 0.25, max_step: float = 0.25, observable: Callable = contact_angle,
              state: State | None = None, initial_slope: float | None = None,
              progress: bool = False) -> Calibration:
    """Fit one named σ (``wrt``) so that the simulated equilibrium angle hits ``target_angle``.

    Each optimiser step measures the equilibrium angle θ (window average, as in `sensitivity`)
    and takes an optax step on the loss L = (θ − θ*)²:

    * the first step equilibrates from the scene's state for ``t_equilibrate``; later steps
      warm-start from the previous step's final state, relax for ``t_relax`` (default 0: the
      window itself is long enough, only its last ``average`` fraction is measured) with the new
      σ and run their measured window (each step costs ``t_relax + window``, not a full run);
    * the slope dθ/dσ: at the first step from `sensitivity` (``method``, default the
      equilibrium stencil); then ``slope="secant"`` (default) updates it from the last two
      iterates (quasi-Newton: no derivative run per step), ``slope="sensitivity"`` recomputes
      it with `sensitivity` at every step;
    * ``preconditioner="gauss-newton"`` (default) gives optax the Gauss–Newton direction
      ∇L / (2 (dθ/dσ)²) = (θ − θ*)/(dθ/dσ): with the default ``optax.sgd(learning_rate=1)``
      this is Newton's step on θ(σ) = θ*. ``preconditioner=None`` gives optax the plain
      gradient ∇L = 2 (θ − θ*) dθ/dσ (then use e.g. ``optimizer=optax.adam(0.05)``);
    * each update is clipped to ``max_step`` (in σ), and σ is kept ≥ 0 and inside Young's
      range |σ²ʷ − σ¹ʷ| < σ¹²;
    * once two iterates bracket the target, the next one stays inside the bracket (the optax
      step if it lands well inside, else regula falsi, else bisection): the simulated angle is
      a staircase in σ (the contact line moves by whole particle spacings), so this keeps the
      iteration from cycling between two steps. If the target lies on a jump of the staircase
      the bracket closes on the jump and the angle stays as close as the discretisation allows;
    * stops when |θ − θ*| < ``tol`` degrees, or after ``steps`` optimiser steps.

    ``state``: start from this (equilibrated) state instead of equilibrating the scene's; with
    ``initial_slope`` (dθ/dσ in degrees per unit σ, e.g. from an earlier `sensitivity` call)
    the first step only measures the angle.

    The simulated equilibrium angle may differ from Young's law by a few degrees (resolution,
    wall treatment): the calibration targets the simulated angle; ``young`` holds the σ Young's
    law gives for the target, for comparison. Returns a `Calibration`.
    """
    import optax
    if not isinstance(wrt, str):
        raise TypeError("calibrate: wrt must be one name (e.g. 'sigma_1w')")
    names = _names(wrt)
    _check_names(names, scene.params)
    if not (isinstance(target_angle, (int, float)) and 0 < float(target_angle) < 180):
        raise ValueError(f"calibrate: target_angle must be in (0, 180) degrees, got {target_angle!r}")
    if preconditioner not in ("gauss-newton", None):
        raise ValueError(f"preconditioner must be 'gauss-newton' or None, got {preconditioner!r}")
    if slope not in ("secant", "sensitivity"):
        raise ValueError(f"slope must be 'secant' or 'sensitivity', got {slope!r}")
    validation_steps = int(steps)
    if validation_steps < 0:
        raise ValueError(f"steps must be >= 0, got {steps}")
    target = float(target_angle)
    window = DEFAULTS["window"] if window is None else float(window)
    opt = optimizer if optimizer is not None else optax.sgd(learning_rate)
    opt = optax.chain(opt, optax.clip(max_step))
    name = names[0]
    value = jnp.asarray([float(scene.params.__getattr__(name))])
    opt_state = opt.init(value)
    s12 = float(scene.params.sigma_12)
    other = {"sigma_1w": "sigma_2w", "sigma_2w": "sigma_1w"}.get(name)
    hist = {"values": {name: []}, "angle": [], "loss": [], "grad": {name: []}, "time": []}
    converged, g = False, (None if initial_slope is None else float(initial_slope))
    warm = state is not None
    below, above = None, None  # bracket: (σ, θ) with θ < θ* and with θ > θ*
    for k in range(validation_steps + 1):
        current = scene.replace(params=scene.params.replace(**{name: value[0]}))
        start = scene.state if state is None else state
        relax = t_relax if (warm or k > 0) else t_equilibrate
        t_end = float(start.time) + relax + window
        if g is None or (slope == "sensitivity" and k > 0):
            angle, grads, state = sensitivity(current, t_end, wrt=names, mode=mode, method=method, window=window,
                                              average=average, damping=damping, delta=delta, state=state,
                                              observable=observable, return_state=True)
            g = grads[name]
        else:
            angle, state = measure(current, t_end, window=window, average=average, damping=damping, state=state,
                                   observable=observable)
            dv = float(value[0]) - hist["values"][name][-1] if k > 0 else 0.0
            if abs(dv) > 1e-4:
                secant = (angle - hist["angle"][-1]) / dv
                if secant * g > 0:  # keep the sign of the measured sensitivity
                    g = secant
        loss = (angle - target) ** 2
        v_now = float(value[0])
        hist["values"][name].append(v_now)
        hist["angle"].append(angle)
        hist["loss"].append(loss)
        hist["grad"][name].append(g)
        hist["time"].append(float(state.time))
        if progress:
            print(f"  calibrate step {k}: {name} = {v_now:.5f}  θ = {angle:.3f}°  "
                  f"dθ/d{name} = {g:.2f} °/σ  loss = {loss:.4g}", flush=True)
        if abs(angle - target) < tol:
            converged = True
            break
        if k == validation_steps:
            break
        if angle < target:
            below = (v_now, angle)
        else:
            above = (v_now, angle)
        if preconditioner == "gauss-newton":
            if abs(g) < 1e-9:
                raise FloatingPointError(f"calibrate: dθ/d{name} = {g} at {name} = {v_now}: cannot take "
                                         f"a Gauss–Newton step")
            direction = jnp.asarray([(angle - target) / g])
        else:
            direction = jnp.asarray([2.0 * (angle - target) * g])
        updates, opt_state = opt.update(direction, opt_state, value)
        proposal = float(optax.apply_updates(value, updates)[0])
        if below is not None and above is not None:
            # Safeguard: θ(σ) is monotone but a staircase (the contact line moves in whole
            # particle spacings), so secant slopes can mislead. Once the target is bracketed,
            # keep the iterate strictly inside the bracket: the optax proposal if it lies well
            # inside, else the regula-falsi point, else the midpoint.
            lo_v, hi_v = sorted((below[0], above[0]))
            width = hi_v - lo_v
            inside = lambda v: lo_v + 0.1 * width < v < hi_v - 0.1 * width  # noqa: E731
            if not inside(proposal):
                falsi = below[0] + (target - below[1]) * (above[0] - below[0]) / (above[1] - below[1])
                proposal = falsi if inside(falsi) else 0.5 * (lo_v + hi_v)
        lo, hi = 0.0, math.inf
        if other is not None:
            o = float(scene.params.__getattr__(other))
            lo, hi = max(0.0, o - 0.999 * s12), o + 0.999 * s12
        value = jnp.clip(jnp.asarray([proposal]), lo, hi)
    young = {name: _young_value(scene, name, target, scene.params)}
    return Calibration(value={name: float(hist["values"][name][-1])}, angle=hist["angle"][-1], history=hist,
                       young=young, state=state, converged=converged, target=target)
