"""Derivatives of the equilibrium contact angle with respect to the wall tensions.

    angle, grads = sphjax.sensitivity(scene, t_end=8.0, wrt=("sigma_1w", "sigma_2w"))
    grads["sigma_1w"]                     # dθ/dσ¹ʷ in degrees per unit σ

What is wanted is the derivative of the *equilibrium* angle (a smooth function of σ: Young's
law, docs/method.md §7.1), not the derivative of the angle after K steps of particle dynamics
from the initial rectangle, which is chaotic for long runs. Both methods below therefore work
on a measured window (`sphjax.derivatives.window`):

1. equilibrate: run from the scene's state to ``t_end − window`` with the scene's σ, no
   derivative;
2. measured window: from that state run ``window`` time units, the angle averaged over the
   last ``average`` fraction of the window (θ̄; its standard error SE(θ̄) is in ``info``).

``method="equilibrium"`` (the finite stencil): step 2 for a small batch of coefficients around
σ (one vmapped batch, the centre and ``points`` − 1 offsets in [−δ, δ] per name), and the
least-squares slope of θ̄ against σ (a smoothed central difference). It measures the slope of
the angle the window reaches over a finite range of σ; δ must exceed the σ-width of one step
of the contact line where the line moves by whole particle spacings (the paper's
nearest-neighbour image phase, ``contact_line="image"``: the simulated equilibrium angle is a
staircase in σ whose exact derivative is the pinned response).

``method="window"``: step 2 for the scene's σ only, differentiated (the state entering the
window held fixed, `stop_gradient`; the window optionally damped) in forward mode
(``jax.jacfwd``: one tangent per parameter, no tape) or reverse mode (``jax.jacrev`` through
checkpointed chunks: memory ~ chunks + chunk length carries). It is exactly the derivative of a
well-defined procedure (forward = reverse = `finite_difference` with a small step). With a
smooth wall colour (``contact_line="smooth_image"``) the contact line moves continuously and the
derivative sees it; with the image phase it is the response of a pinned contact line.

Both are valid only when the state entering the window is equilibrated (kinetic energy decayed)
and the window is long enough for the drop to re-settle: check by comparing two window lengths
(and, for the stencil, two values of delta). Which method is the default is `DEFAULT_METHOD`;
the comparison behind it: experiments/README.md, "Derivatives".

``method="raw"`` differentiates the whole run from the scene's state (for studies; chaotic for
long runs).
"""
from __future__ import annotations

from typing import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from ..drop_shape import contact_angle
from ..engine.neighbour_lists import broadcast
from ..model import Scene, State
from .window import (DEFAULTS, Observable, Plan, batched_window, check_sigma_names, equilibrate, evaluate, make_plan,
                     noise, observable_for, param_names, values_of, window_average, window_fns)

__all__ = ["sensitivity", "finite_difference", "DEFAULT_METHOD", "METHODS", "MODES"]

MODES = ("forward", "reverse")
METHODS = ("equilibrium", "window", "raw")
DEFAULT_METHOD = "equilibrium"  # the method `sensitivity` uses unless told (module docstring)


# ----------------------------------------------------------------------------- the equilibrium stencil


def stencil(names, values, delta: float, points: int):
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
    rows, which = stencil(names, np.asarray(values), delta, points)
    B = rows.shape[0]
    dtype = scene.params.sigma.dtype
    params_b = broadcast(scene.params, B)
    params_b = params_b.replace(**{n: jnp.asarray(rows[:, i], dtype) for i, n in enumerate(names)})
    final, samples = batched_window(scene, broadcast(state0, B), params_b, plan, obs)
    averaged = np.asarray(window_average(samples, plan.average))  # [B]
    if not np.all(np.isfinite(averaged)):
        raise FloatingPointError(f"sensitivity: non-finite window angles {averaged}")
    grads = {}
    for i, n in enumerate(names):
        idx = [0] + [k for k, (j, _) in enumerate(which) if j == i]
        x = rows[idx, i] - rows[0, i]
        y = averaged[idx]
        grads[n] = float(np.sum((x - x.mean()) * (y - y.mean())) / np.sum((x - x.mean()) ** 2))
    info = {"members": rows.tolist(), "angles": averaged.tolist(), "samples": np.asarray(samples).T.tolist(),
            "noise": float(noise(np.asarray(samples)[:, 0], plan.average))}
    return float(averaged[0]), grads, jax.tree.map(lambda a: a[0], final), info


# ----------------------------------------------------------------------------- public API


def sensitivity(scene: Scene, t_end: float, wrt: str | Sequence[str] = ("sigma_1w", "sigma_2w"),
                mode: str = "forward", *, method: str = DEFAULT_METHOD, window: float | None = None,
                average: float | None = None, damping: float | None = None, delta: float | None = None,
                points: int | None = None, state: State | None = None, observable: Callable = contact_angle,
                chunk: int | None = None, return_state: bool = False, return_info: bool = False):
    """The measured contact angle and its derivatives: ``(angle, {name: dθ/dname})``.

    Angles in degrees, derivatives in degrees per unit σ, both floats.

    t_end       the end of the measured window (absolute time). The run is equilibrated without
                derivatives up to ``t_end − window``; the window starts from that state.
    wrt         a named σ entry or several (``"sigma_1w"``, ``("sigma_1w", "sigma_2w")``, ...).
    method      "equilibrium": the finite stencil, "window": autodiff through the measured
                window, "raw": autodiff through the whole run (module docstring); the default
                is `DEFAULT_METHOD`. Choose "window" for the exact derivative of the window
                procedure (smooth wall colour, equilibrated state); "equilibrium" where the
                contact line moves in whole particle spacings (the image phase).
    mode        for "window" and "raw": "forward" (`jax.jacfwd`, one tangent per name, no tape;
                cheaper for a few names) or "reverse" (`jax.jacrev` through checkpointed chunks;
                cheaper for many). Both agree to round-off. Ignored by "equilibrium".
    window, average, damping   the measured window: its length (time, default 6; it must be
                long enough for the perturbed drop to re-settle), the fraction of it over which
                the angle is averaged (default ¼), the velocity damping rate in it (default 0;
                a static equilibrium is unchanged by damping).
    delta, points  the stencil of "equilibrium": ``points`` values of each σ in [σ − δ, σ + δ]
                (default δ = 0.2, points = 5: offsets ±0.1, ±0.2), all members one vmapped
                batch; the slope is the least-squares fit of θ̄ against σ (a central
                difference for points = 2 or 3).
    state       start from this state (e.g. a previous result's) instead of the scene's.
    observable  ``fn(state, scene) -> scalar`` (default: the contact angle).
    chunk       steps per (checkpointed) chunk of the window (default ≈ √steps); the angle is
                sampled once per chunk for the window average.
    return_state  also return the centre member's final state (warm start for the next call).
    return_info   also return a dict: method, t_window_start, the per-chunk samples of the
                window, ``noise`` (SE(θ̄) of the centre angle, `window.noise`), and for
                "equilibrium" the members and their window angles.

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
    values = values_of(params, names)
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
        info.update(samples=np.asarray(aux["observed"]).tolist(), noise=noise(aux["observed"], plan.average))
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
    values = values_of(params, names)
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
