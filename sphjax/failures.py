"""Failure detection for `sphjax.simulate`: what counts as a failed run, checked every step.

Inside each jitted chunk every step's new state is reduced to one flag per cause (`step_flags`,
a handful of O(N) reductions next to the O(N·K) pair passes, no host sync); the chunk freezes at
the first step with a raised flag and returns both the last good state and the first bad one.
On the host, `diagnose` turns the bad state into a message naming the worst particles.

The causes, in the order of priority used to name *the* cause when several fire in one step:

``nan``               a non-finite position, velocity, density or pressure (any particle).
``left_domain``       a particle outside the `Domain` ``[lo, hi)`` on a non-periodic axis.
``wall_penetration``  a fluid particle inside a wall deeper than ``wall_margin`` dx: φ(x) > wall_margin·dx,
                      φ the signed distance of the solid ``scene.walls`` (any `sphjax.geometry.Shape`,
                      > 0 in the solid): planes at any angle, discs, pipes, boxes and their
                      combinations. The shape is static (the compiled guard closes over it,
                      `step_flags`); the margin is data. Scenes without walls are not checked.
``density``           max over fluid particles of ``|ρ/ρ0 − 1|`` above ``max_density_error``
                      (default: the start's own error plus 10 × the scene's design density
                      variation δ, ``scene.scales.delta``, i.e. + 0.1 for δ = 0.01). A start on the
                      lattice has next to no error; a lattice cut by a wall off its axes (an
                      inclined plane, a fibre, a pipe) starts with up to ~20 % in the first fluid
                      layer, which the first steps relax.
``kinetic_energy``    total fluid kinetic energy above ``ke_factor`` (100) × max(E_ref, E_seen),
                      see below.
``neighbour_overflow``  (host side) the neighbour list kept overflowing after re-allocations.

The kinetic-energy rule. A capillary / gravity flow without forcing can only turn its initial
energy into motion, so the kinetic energy stays below the energy available at the start:

    E_ref = E_k(0) + ½ M (U² + (δ c)²)

with M the fluid mass and, from ``scene.scales`` (`model.Scales`), U the velocity scale the
scene was built with (``velocity_scale``: max((σ/(ρ_min L))^(1/2), (|g| H)^(1/2)), the capillary
and gravity velocities), c the sound speed (``sound_speed``) and δ the design density variation
(``delta``); (δc)² is the acoustic velocity of a δ-compression, so the floor is never zero. For
the periodic drop of radius R (L = R) in a box of side B, ½ M U² = ½ σ B²/R against a surface
energy of 2πRσ. E_seen is the largest total kinetic energy of all steps of the chunks before the current
one; including it keeps scenes with a genuinely energetic flow (an initial velocity field,
forcing the estimate misses) from being flagged, at the price that a blow-up slower than a
factor ``ke_factor`` per chunk is left to the density and NaN checks.
"""
from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp
import numpy as np

from .model import Scales, Scene, State

CAUSES = ("nan", "left_domain", "wall_penetration", "density", "kinetic_energy")
HOST_CAUSES = ("neighbour_overflow",)
N_WORST = 5


@dataclasses.dataclass(frozen=True)
class Limits:
    """Bounds of the failure checks (see the module docstring).

    max_density_error  bound on max|ρ/ρ0 − 1| of fluid particles; None: `density_bound`'s rule.
    ke_factor          kinetic-energy blow-up factor over max(E_ref, E_seen).
    wall_margin        tolerated depth (in dx) of a fluid particle inside a wall, φ(x) <= wall_margin·dx:
                       by default dx/2, the depth of the first wall layer (where walls of two members
                       meet, a corner, a fluid particle may graze the surface between their particles).
    """

    max_density_error: float | None = None
    ke_factor: float = 100.0
    wall_margin: float = 0.5

    def __post_init__(self):
        if self.max_density_error is not None and not (
                _is_number(self.max_density_error) and self.max_density_error > 0):
            raise ValueError(f"max_density_error must be a number > 0 (or None), got {self.max_density_error!r}")
        if not (_is_number(self.ke_factor) and self.ke_factor > 1):
            raise ValueError(f"ke_factor must be a number > 1, got {self.ke_factor!r}")
        if not (_is_number(self.wall_margin) and self.wall_margin >= 0):
            raise ValueError(f"wall_margin must be a number >= 0, got {self.wall_margin!r}")

    def density_bound(self, scene: Scene, start: State | None = None) -> float:
        """``max_density_error`` if given, else 10 δ + max over fluid of |ρ/ρ0 − 1| in ``start``
        (the prepared start state, `density_error`; None: 0)."""
        if self.max_density_error is not None:
            return float(self.max_density_error)
        return 10.0 * _scales(scene).delta + (0.0 if start is None else density_error(start, scene))


def density_error(state: State, scene: Scene) -> float:
    """max over fluid particles of |ρ/ρ0 − 1| (host side)."""
    fluid = ~np.asarray(scene.particles.is_wall)
    rho0 = np.asarray(scene.params.rho0)[np.clip(np.asarray(scene.particles.phase), 0, scene.model.n_phases - 1)]
    return float(np.max(np.abs(np.asarray(state.density) / rho0 - 1.0)[fluid], initial=0.0))


def _is_number(x) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) and math.isfinite(x)


# ----------------------------------------------------------------------------- scales and bounds


def _scales(scene: Scene) -> Scales:
    if not isinstance(scene.scales, Scales):
        raise ValueError(f"scene '{scene.name}': scene.scales must be a model.Scales (the failure bounds use its "
                         f"delta, velocity_scale and sound_speed), got {scene.scales!r}; build the scene with "
                         f"scenes.base.assemble or pass scales=Scales(...)")
    return scene.scales


def reference_energy(scene: Scene, state: State) -> float:
    """E_ref = E_k(state) + ½ M (U² + (δ c)²) of the module docstring (host floats), with U, δ
    and c from ``scene.scales``."""
    s = _scales(scene)
    fluid = ~np.asarray(scene.particles.is_wall)
    mass = np.asarray(scene.particles.mass, dtype=float)[fluid]
    v2 = np.sum(np.asarray(state.velocity, dtype=float)[fluid] ** 2, axis=-1)
    ek0 = 0.5 * float(np.sum(mass * v2))
    return ek0 + 0.5 * float(np.sum(mass)) * (s.velocity_scale ** 2 + (s.delta * s.sound_speed) ** 2)


def bounds(scene: Scene, limits: Limits, ke_bound: float, density_bound: float | None = None) -> dict:
    """The check bounds as arrays for the jitted chunk (dynamic: changing them never recompiles).

    ``lo``/``hi`` ``[d]``: domain bounds on non-periodic axes, ∓inf on periodic ones;
    ``wall_depth``: the tolerated depth ``wall_margin``·dx; ``max_density_error`` (``density_bound``,
    None: ``limits.density_bound(scene)``, without the start's error) and ``ke_bound``.
    The wall itself is not data: `step_flags` takes the static ``scene.walls``.
    """
    m = scene.model
    ftype = m.float_dtype
    lo = [l if not p else -np.inf for l, p in zip(m.domain.lo, m.domain.periodic)]
    hi = [h if not p else np.inf for h, p in zip(m.domain.hi, m.domain.periodic)]
    return {"lo": jnp.asarray(lo, ftype), "hi": jnp.asarray(hi, ftype),
            "wall_depth": jnp.asarray(limits.wall_margin * m.dx, ftype),
            "max_density_error": jnp.asarray(limits.density_bound(scene) if density_bound is None else density_bound,
                                             ftype),
            "ke_bound": jnp.asarray(ke_bound, ftype)}


# ----------------------------------------------------------------------------- the jitted checks


def wall_distance(x, walls):
    """φ(x) ``[N]`` of positions ``x[N, d]``: the signed distance of the solid ``walls`` (a
    `geometry.Shape`, > 0 inside it), −inf everywhere for ``walls=None``; jittable."""
    if walls is None:
        return jnp.full(x.shape[:-1], -jnp.inf, x.dtype)
    return walls.signed_distance(x)


def _density_deviation(state, particles, params, n_phases):
    rho0 = params.rho0[jnp.clip(particles.phase, 0, n_phases - 1)]
    return jnp.abs(state.density / rho0 - 1.0)


def step_flags(state: State, particles, params, model, b: dict, walls=None):
    """``(flags[len(CAUSES)] bool, total fluid kinetic energy)`` of one state; jittable.

    ``b``: `bounds` (traced data); ``walls``: the scene's solid (``scene.walls``, a static
    `geometry.Shape`, closed over by the caller), None: no wall-penetration check."""
    fluid = ~particles.is_wall
    finite = (jnp.all(jnp.isfinite(state.position)) & jnp.all(jnp.isfinite(state.velocity))
              & jnp.all(jnp.isfinite(state.density)) & jnp.all(jnp.isfinite(state.pressure)))
    x = state.position
    outside = jnp.any((x < b["lo"]) | (x >= b["hi"]))
    depth = wall_distance(x, walls)
    penetrated = jnp.any(fluid & (depth > b["wall_depth"]))
    dens = jnp.max(jnp.where(fluid, _density_deviation(state, particles, params, model.n_phases), 0.0))
    ke = jnp.sum(jnp.where(fluid, 0.5 * particles.mass * jnp.sum(state.velocity**2, axis=-1), 0.0))
    flags = jnp.stack([~finite, outside, penetrated, dens > b["max_density_error"], ke > b["ke_bound"]])
    return flags, ke


# ----------------------------------------------------------------------------- host-side diagnosis


def _top(values: np.ndarray, candidates: np.ndarray, n: int = N_WORST) -> np.ndarray:
    """Indices of the ``n`` largest ``values`` among ``candidates`` (bool mask), largest first."""
    idx = np.flatnonzero(candidates)
    if idx.size == 0:
        return idx
    order = np.argsort(-values[idx], kind="stable")[:n]
    return idx[order]


def _fmt(v) -> str:
    v = np.asarray(v)
    if v.ndim == 0:
        return f"{float(v):.4g}"
    return "(" + ", ".join(f"{float(a):.4g}" for a in v) + ")"


def diagnose(state: State, scene: Scene, b: dict, flags) -> list[dict]:
    """One entry per raised flag, in priority order: ``{"cause", "text", "worst": [(index, value)]}``.

    ``text`` says what was measured against which bound; ``worst`` lists up to five particles
    (index into the scene's particle arrays, and the offending value).
    """
    flags = np.asarray(flags)
    fluid = ~np.asarray(scene.particles.is_wall)
    x = np.asarray(state.position, dtype=float)
    v = np.asarray(state.velocity, dtype=float)
    rho = np.asarray(state.density, dtype=float)
    p = np.asarray(state.pressure, dtype=float)
    out = []
    for cause, raised in zip(CAUSES, flags):
        if not raised:
            continue
        if cause == "nan":
            bad = ~(np.isfinite(x).all(1) & np.isfinite(v).all(1) & np.isfinite(rho) & np.isfinite(p))
            fields = [n for n, a in (("position", x), ("velocity", v), ("density", rho), ("pressure", p))
                      if not np.isfinite(a).all()]
            idx = np.flatnonzero(bad)[:N_WORST]
            worst = [(int(i), "non-finite") for i in idx]
            text = f"non-finite {', '.join(fields)} in {int(bad.sum())} particle(s)"
        elif cause == "left_domain":
            lo, hi = np.asarray(b["lo"], float), np.asarray(b["hi"], float)
            excess = np.max(np.maximum(lo - x, x - hi), axis=1)
            out_mask = np.any((x < lo) | (x >= hi), axis=1)
            idx = _top(excess, out_mask)
            worst = [(int(i), _fmt(x[i])) for i in idx]
            box = ", ".join(f"[{l:.4g}, {h:.4g})" for l, h, per in
                            zip(scene.model.domain.lo, scene.model.domain.hi, scene.model.domain.periodic) if not per)
            text = f"{int(out_mask.sum())} particle(s) outside the domain {box} on its non-periodic axes (positions)"
        elif cause == "wall_penetration":
            depth = np.asarray(wall_distance(jnp.asarray(x), scene.walls), dtype=float)
            allowed = float(b["wall_depth"])
            mask = fluid & (depth > allowed)
            idx = _top(depth, mask)
            dx = scene.model.dx
            worst = [(int(i), f"depth {depth[i]:.4g} = {depth[i] / dx:.3g} dx at {_fmt(x[i])}") for i in idx]
            text = (f"{int(mask.sum())} fluid particle(s) inside a wall, up to {float(np.max(depth[mask])):.4g} "
                    f"= {float(np.max(depth[mask])) / dx:.3g} dx beyond its surface (allowed depth "
                    f"wall_margin·dx = {allowed:.4g})")
        elif cause == "density":
            phase = np.clip(np.asarray(scene.particles.phase), 0, scene.model.n_phases - 1)
            dev = np.abs(rho / np.asarray(scene.params.rho0, float)[phase] - 1.0)
            dev = np.where(fluid, dev, 0.0)
            idx = _top(dev, fluid & np.isfinite(dev))
            worst = [(int(i), f"ρ/ρ0 − 1 = {rho[i] / float(np.asarray(scene.params.rho0)[phase[i]]) - 1:+.4g}")
                     for i in idx]
            text = (f"density deviation max|ρ/ρ0 − 1| = {float(np.nanmax(dev)):.4g} above "
                    f"max_density_error = {float(b['max_density_error']):.4g}")
        else:  # kinetic_energy
            m = np.asarray(scene.particles.mass, float)
            ke = 0.5 * float(np.sum(np.where(fluid, m * np.sum(v**2, 1), 0.0)))
            speed = np.sqrt(np.sum(v**2, 1))
            idx = _top(speed, fluid & np.isfinite(speed))
            worst = [(int(i), f"|v| = {speed[i]:.4g}") for i in idx]
            text = f"kinetic energy {ke:.4g} above the blow-up bound {float(b['ke_bound']):.4g}"
        out.append({"cause": cause, "text": text, "worst": worst})
    return out


def describe(found: list[dict]) -> str:
    """One line per cause: ``cause: text; worst particles #i (value), ...``."""
    lines = []
    for item in found:
        worst = ", ".join(f"#{i} ({val})" for i, val in item["worst"])
        lines.append(f"{item['cause']}: {item['text']}" + (f"; worst particles {worst}" if worst else ""))
    return "\n  ".join(lines)
