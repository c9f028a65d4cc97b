"""Calibration of one wall tension to a target contact angle (optax), on the measured window.

    fit = sphjax.calibrate(scene, target_angle=60.0, wrt="sigma_1w")
    fit.value, fit.history["angle"], fit.noise, fit.young

Each optimiser step measures the equilibrium angle θ̄ as `sphjax.sensitivity` does (a window
started from the previous step's state, averaged over its end), with its measurement noise
SE(θ̄) (`window.noise`), and takes a Gauss–Newton step with a slope dθ/dσ from secants of the
measured angles, from autodiff through the window, or from `sensitivity`; see `calibrate`.
Which slope is the default is `DEFAULT_SLOPE`.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Callable

import jax.numpy as jnp

from ..drop_shape import contact_angle
from ..model import Params, Scene, State
from .slopes import DEFAULT_METHOD, sensitivity
from .window import DEFAULTS, check_sigma_names, measure, param_names

__all__ = ["calibrate", "Calibration", "DEFAULT_SLOPE", "SLOPES"]

SLOPES = ("secant", "autodiff", "sensitivity")
DEFAULT_SLOPE = "secant"  # how `calibrate` takes dθ/dσ unless told (see `calibrate`)


@dataclasses.dataclass
class Calibration:
    """Result of `calibrate`: the final parameter ``value`` (dict name -> float), the measured
    ``angle`` there, and ``history`` (lists per optimiser step: values (dict of lists), angle,
    loss, grad (dθ/dσ per name), noise (SE of each angle), time (simulated time at the end of
    each step)), ``noise`` (SE(θ̄) of the final angle, degrees), ``young``
    (Young's-law value of the calibrated parameter for the target angle, if it applies),
    ``state`` (the final equilibrated state) and ``converged``."""

    value: dict
    angle: float
    history: dict
    young: dict
    state: State
    converged: bool
    target: float
    noise: float = math.nan


def _young_value(scene: Scene, name: str, target: float, params: Params):
    """σ that Young's law cos θ = (σ²ʷ − σ¹ʷ)/σ¹² gives for ``target`` with the others fixed."""
    c = math.cos(math.radians(target))
    s12, s1w, s2w = float(params.sigma_12), float(params.sigma_1w), float(params.sigma_2w)
    if name == "sigma_1w":
        return s2w - s12 * c
    if name == "sigma_2w":
        return s1w + s12 * c
    return None


def calibrate(scene: Scene, target_angle: float, wrt: str = "sigma_1w", steps: int = 15, *,
              learning_rate: float = 1.0, optimizer=None, preconditioner: str | None = "gauss-newton",
              slope: str = DEFAULT_SLOPE, method: str | None = None, mode: str = "forward",
              t_equilibrate: float = 6.0, t_relax: float = 0.0, window: float | None = None,
              average: float | None = None, damping: float | None = None, delta: float | None = None,
              tol: float = 0.25, noise_level: float = 2.0, max_step: float = 0.25,
              observable: Callable = contact_angle,
              state: State | None = None, initial_slope: float | None = None,
              progress: bool = False) -> Calibration:
    """Fit one named σ (``wrt``) so that the simulated equilibrium angle hits ``target_angle``.

    Each optimiser step measures the equilibrium angle θ (window average, as in `sensitivity`)
    and takes an optax step on the loss L = (θ − θ*)²:

    * the first step equilibrates from the scene's state for ``t_equilibrate``; later steps
      warm-start from the previous step's final state, relax for ``t_relax`` (default 0: the
      window itself is long enough, only its last ``average`` fraction is measured) with the new
      σ and run their measured window (each step costs ``t_relax + window``, not a full run);
    * the slope dθ/dσ (``slope``, default `DEFAULT_SLOPE`):
      "secant": at the first step from `sensitivity` (``method``, default
      `slopes.DEFAULT_METHOD`), then from the last two iterates (quasi-Newton: no
      derivative run per step; the secant of two noisy angles is as noisy as their difference);
      "autodiff": at every step forward mode through the window (`sensitivity` with
      ``method="window", mode="forward"``: the angle and its exact derivative from one run, no
      secant of noisy angles); "sensitivity": `sensitivity` with ``method`` at every step;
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
    * stops when |θ − θ*| < max(``tol``, ``noise_level`` · SE(θ̄)) degrees, i.e. once the error is
      inside the angle's measurement noise (SE(θ̄): the standard error of the window average
      from its per-chunk samples, `window.noise`, which assumes independent samples; 2 ≈ a 95 %
      interval), or after ``steps`` optimiser steps; ``noise_level=0`` stops on ``tol`` only.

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
    names = param_names(wrt)
    check_sigma_names(names, scene.params)
    if not (isinstance(target_angle, (int, float)) and 0 < float(target_angle) < 180):
        raise ValueError(f"calibrate: target_angle must be in (0, 180) degrees, got {target_angle!r}")
    if preconditioner not in ("gauss-newton", None):
        raise ValueError(f"preconditioner must be 'gauss-newton' or None, got {preconditioner!r}")
    if slope not in SLOPES:
        raise ValueError(f"slope must be one of {SLOPES}, got {slope!r}")
    if not (isinstance(noise_level, (int, float)) and noise_level >= 0):
        raise ValueError(f"noise_level must be a number >= 0 (a multiple of the angle's standard error), "
                         f"got {noise_level!r}")
    validation_steps = int(steps)
    if validation_steps < 0:
        raise ValueError(f"steps must be >= 0, got {steps}")
    target = float(target_angle)
    method = DEFAULT_METHOD if method is None else method
    window = DEFAULTS["window"] if window is None else float(window)
    opt = optimizer if optimizer is not None else optax.sgd(learning_rate)
    opt = optax.chain(opt, optax.clip(max_step))
    name = names[0]
    value = jnp.asarray([float(scene.params.__getattr__(name))])
    opt_state = opt.init(value)
    s12 = float(scene.params.sigma_12)
    other = {"sigma_1w": "sigma_2w", "sigma_2w": "sigma_1w"}.get(name)
    hist = {"values": {name: []}, "angle": [], "loss": [], "grad": {name: []}, "noise": [], "time": []}
    converged, g = False, (None if initial_slope is None else float(initial_slope))
    warm = state is not None
    below, above = None, None  # bracket: (σ, θ) with θ < θ* and with θ > θ*
    for k in range(validation_steps + 1):
        current = scene.replace(params=scene.params.replace(**{name: value[0]}))
        start = scene.state if state is None else state
        relax = t_relax if (warm or k > 0) else t_equilibrate
        t_end = float(start.time) + relax + window
        window_args = dict(window=window, average=average, damping=damping, state=state, observable=observable)
        if slope == "autodiff":
            angle, grads, state, info = sensitivity(current, t_end, wrt=names, mode="forward", method="window",
                                                    return_state=True, return_info=True, **window_args)
            g, se = grads[name], info["noise"]
        elif g is None or (slope == "sensitivity" and k > 0):
            angle, grads, state, info = sensitivity(current, t_end, wrt=names, mode=mode, method=method, delta=delta,
                                                    return_state=True, return_info=True, **window_args)
            g, se = grads[name], info["noise"]
        else:
            angle, state, se = measure(current, t_end, **window_args)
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
        hist["noise"].append(se)
        hist["time"].append(float(state.time))
        if progress:
            print(f"  calibrate step {k}: {name} = {v_now:.5f}  θ = {angle:.3f}°  "
                  f"± {se:.3f}°  dθ/d{name} = {g:.2f} °/σ  loss = {loss:.4g}", flush=True)
        if abs(angle - target) < tol or (noise_level and abs(angle - target) < noise_level * se):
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
                       young=young, state=state, converged=converged, target=target, noise=hist["noise"][-1])
