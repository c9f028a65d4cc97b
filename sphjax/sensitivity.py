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

from typing import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from . import rollout
from .drop_shape import contact_angle
from .measured_window import (DEFAULTS, Observable, Plan, batched_window_fn, check_sigma_names, equilibrate, evaluate,
                              make_plan, observable_for, param_names, window_average, window_fns)
from .model import Scene, State

__all__ = ["sensitivity", "finite_difference", "DEFAULTS"]

MODES = ("forward", "reverse")
METHODS = ("equilibrium", "window", "raw")


# ----------------------------------------------------------------------------- the equilibrium stencil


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


def _equilibrium_sensitivity(scene, names, values, state0, plan: Plan, obs: Observable, delta: float,
                             points: int):
    """Angle at the centre and the least-squares slope of the window-averaged angle over the
    stencil of each name (central difference for points = 2 or 3), all members in one batch."""
    rows, which = _stencil(names, np.asarray(values), delta, points)
    B = rows.shape[0]
    dtype = scene.params.sigma.dtype
    params_b = jax.tree.map(lambda a: jnp.broadcast_to(a, (B,) + a.shape), scene.params)
    params_b = params_b.replace(**{n: jnp.asarray(rows[:, i], dtype) for i, n in enumerate(names)})
    states = jax.tree.map(lambda a: jnp.broadcast_to(a, (B,) + jnp.shape(a)), state0)
    fn = batched_window_fn(scene.model, plan.n_window, plan.chunk, plan.damping, obs)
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
    averaged = np.asarray(window_average(samples, plan.average))  # [B]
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
    names = param_names(wrt)
    check_sigma_names(names, scene.params)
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
    plan = make_plan(scene, t0, float(t_end), window, average, damping, chunk, method)
    obs = observable_for(observable, scene)
    params = scene.params
    values = jnp.asarray([params.__getattr__(n) for n in names], dtype=params.sigma.dtype)
    info = {"method": method, "t_window_start": None}
    state0 = start if method == "raw" else equilibrate(scene, params, state, plan.n_eq)
    info["t_window_start"] = float(state0.time)
    if method == "equilibrium":
        value, grads, final, extra = _equilibrium_sensitivity(scene, names, values, state0, plan, obs, delta,
                                                              points)
        info.update(extra, delta=delta)
    else:
        fns = window_fns(scene, names, plan, obs, method)
        jac, (value, final, aux) = evaluate(fns, mode, values, state0, scene, params)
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
    names = param_names(wrt)
    check_sigma_names(names, scene.params)
    average = DEFAULTS["average"] if average is None else float(average)
    damping = DEFAULTS["damping"] if damping is None else float(damping)
    start = scene.state if state is None else state
    plan = make_plan(scene, float(start.time), float(t_end), window, average, damping, chunk, method)
    obs = observable_for(observable, scene)
    params = scene.params
    values = jnp.asarray([params.__getattr__(n) for n in names], dtype=params.sigma.dtype)
    fns = window_fns(scene, names, plan, obs, method)
    state0 = start if method == "raw" else equilibrate(scene, params, state, plan.n_eq)
    centre = float(evaluate(fns, "value", values, state0, scene, params)[0])
    grads = {}
    for i, n in enumerate(names):
        e = jnp.zeros_like(values).at[i].set(step)
        up = float(evaluate(fns, "value", values + e, state0, scene, params)[0])
        down = float(evaluate(fns, "value", values - e, state0, scene, params)[0])
        grads[n] = (up - down) / (2 * step)
    return centre, grads
