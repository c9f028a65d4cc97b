"""A scene of one's own from geometry: a box of fluid on the square lattice, walls as a solid
`geometry.Shape`, and the fluid phases as regions (docs/own-scene.md).

    scene = scene_from_geometry(box=((0, 0), (2, 1)), dx=1/40, periodic=(True, False),
                                walls=Plane((0, 0), (0, 1)) | Plane((0, 1), (0, -1)),
                                phases=(Disc((1, 0), 0.4),), sigma={"sigma_12": 1.0, "sigma_1w": 0.5})

It is built in two steps, each usable alone: `particles_from_geometry` (the fluid lattice, the
wall particles and their weights, the `Domain`) and `scene_from_particles` (phases, σ by name,
densities, viscosities, gravity, then `base.assemble` with the scales and time step of every
built-in scene). The built-in wall scenes are made the same way; the hexagonal-lattice channel,
whose fluid is not the square lattice, enters at `scene_from_particles` with its own particles.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np

from .. import geometry
from ..model import Domain, Scene, sigma_indices
from . import defaults as D
from .base import as_floats, assemble, require_positive, require_range, scene_builder, sigma_matrix

__all__ = ["GeometryParticles", "particles_from_geometry", "scene_from_particles", "scene_from_geometry"]


class GeometryParticles(NamedTuple):
    """The particles of a box of fluid and its walls (`particles_from_geometry`)."""

    fluid: np.ndarray        # [N_f, d] fluid lattice points outside the solid
    wall: np.ndarray         # [N_w, d] wall particles (`geometry.wall_particles`)
    wall_weight: np.ndarray  # [N_w] V_w/Δx^d of each wall particle
    domain: Domain


def _box(box) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``box = (lo, hi)`` as two tuples of d finite floats with lo < hi (ValueError naming box)."""
    try:
        lo, hi = (tuple(float(v) for v in as_floats("box", corner).ravel()) for corner in box)
        ok = len(lo) == len(hi) >= 1 and np.ndim(box[0]) == np.ndim(box[1]) == 1
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"box must be (lo, hi), two corners of d numbers each, e.g. ((0, 0), (2, 1)); got {box!r}")
    if not all(math.isfinite(v) for v in lo + hi) or not all(a < b for a, b in zip(lo, hi)):
        raise ValueError(f"box must have finite corners with lo < hi on every axis, got lo={lo}, hi={hi}")
    return lo, hi


def _periodic(periodic, dim: int) -> tuple[bool, ...]:
    periodic = (False,) * dim if periodic is None else periodic
    if (isinstance(periodic, (bool, np.bool_, str)) or len(periodic) != dim
            or not all(isinstance(p, (bool, np.bool_)) for p in periodic)):
        raise ValueError(f"periodic must be {dim} bools, one per axis (default: none periodic), got {periodic!r}")
    return tuple(bool(p) for p in periodic)


def _check_periodic_axes(lo, hi, periodic, dx: float, h: float):
    """ValueError unless each periodic axis of the box is a whole number of spacings dx and longer
    than two kernel cutoffs plus dx (the minimum image of the neighbour search)."""
    for a, (l, u, p) in enumerate(zip(lo, hi, periodic)):
        n = (u - l) / dx
        if p and abs(n - round(n)) > 1e-6 * max(1.0, n):
            raise ValueError(f"box: the periodic axis {a} (length {u - l:.6g}) must be a whole number of particle "
                             f"spacings dx={dx} (got length/dx = {n:.6g})")
        if p and u - l <= 6.0 * h + dx:
            raise ValueError(f"box: the periodic axis {a} (length {u - l:.6g}) must exceed two kernel cutoffs plus dx "
                             f"(6 h + dx = {6.0 * h + dx:.4g})")


def _check_shape(name: str, shape, dim: int):
    if not isinstance(shape, geometry.Shape):
        raise TypeError(f"{name} must be a geometry.Shape (Plane, Disc, Box or their combinations), got {shape!r}")
    if shape.dim != dim:
        raise ValueError(f"{name} is a {shape.dim}-D shape but the box is {dim}-D")


def _domain(lo, hi, periodic, dx: float, h: float, wall: np.ndarray) -> Domain:
    """The `Domain`: [lo, hi) on the periodic axes; on the others the box, extended to the outermost
    wall particles' cells by the whole number of spacings k that covers them, and by a margin of
    3h beyond (so that jax-md's cell list does not crowd the walls together)."""
    margin = 3.0 * h
    d_lo, d_hi = [], []
    for a, (l, u, p) in enumerate(zip(lo, hi, periodic)):
        if p:
            d_lo.append(l)
            d_hi.append(u)
            continue
        below = max(0, math.ceil((l - wall[:, a].min()) / dx + 0.5 - 1e-9)) if len(wall) else 0
        above = max(0, math.ceil((wall[:, a].max() - u) / dx + 0.5 - 1e-9)) if len(wall) else 0
        d_lo.append(l - below * dx - margin)
        d_hi.append(u + above * dx + margin)
    return Domain(tuple(d_lo), tuple(d_hi), periodic)


def _near_walls(fluid: np.ndarray, wall: np.ndarray, domain: Domain, reach: float) -> np.ndarray:
    """bool ``[N_f]``: fluid points within ``reach`` of a wall particle (minimum image on the
    periodic axes), by a k-d tree as in `validation.check_positions`."""
    from scipy.spatial import cKDTree
    if not len(wall) or not len(fluid):
        return np.zeros(len(fluid), bool)
    lo, hi, periodic = np.asarray(domain.lo), np.asarray(domain.hi), np.asarray(domain.periodic)
    length = hi - lo
    box = np.where(periodic, length, 2.0 * length + 10.0 * reach)

    def local(x):  # in [0, box) on every axis, wrapped on the periodic ones
        return np.minimum(np.where(periodic, np.mod(x - lo, box), x - lo), np.nextafter(box, 0))

    dist, _ = cKDTree(local(wall), boxsize=box).query(local(fluid), k=1, distance_upper_bound=2.0 * reach)
    return dist <= reach


def particles_from_geometry(*, box, dx: float, periodic=None, walls=None, h_factor: float = D.H_FACTOR
                            ) -> GeometryParticles:
    """The fluid and wall particles of the fluid box ``box = (lo, hi)`` with the solid ``walls``.

    Fluid: the square lattice of spacing ``dx`` at cell centres of [lo, hi) (`geometry.lattice`),
    less the points inside the solid (φ >= 0) and those not farther than Δx/2 from a wall
    particle (minimum image on the periodic axes). Walls: `geometry.wall_particles` with the
    depth 3h (h = h_factor·dx, the kernel support), the positions and the weights V_w/Δx^d.
    Domain: see `_domain`. ``periodic``: one bool per axis (None: none periodic); a periodic axis
    must be a whole number of dx. ValueError / TypeError naming the parameter.
    """
    lo, hi = _box(box)
    dim = len(lo)
    periodic = _periodic(periodic, dim)
    require_positive(dx=dx, h_factor=h_factor)
    h = h_factor * dx
    _check_periodic_axes(lo, hi, periodic, dx, h)
    if walls is not None:
        _check_shape("walls", walls, dim)
    fluid = geometry.lattice(lo, hi, dx)
    if walls is None:
        wall, weight = np.zeros((0, dim)), np.zeros(0)
    else:
        wall, weight = (np.asarray(a, dtype=float) for a in
                        geometry.wall_particles(walls, dx=dx, depth=3.0 * h, lo=lo, hi=hi, periodic=periodic))
    domain = _domain(lo, hi, periodic, dx, h, wall)
    if walls is not None:
        outside = np.asarray(walls.signed_distance(np.asarray(fluid))) < 0
        fluid = fluid[outside & ~_near_walls(fluid, wall, domain, 0.5 * dx * (1 + 1e-9))]
    return GeometryParticles(fluid, wall, weight, domain)


def _n_phases(phases) -> int:
    """P = len(phases) + 1; TypeError unless ``phases`` is a tuple (or list) of regions."""
    if not isinstance(phases, (tuple, list)):
        raise TypeError(f"phases must be a tuple of regions (geometry.Shape or function points -> bool), "
                        f"got {phases!r}")
    for k, region in enumerate(phases):
        if not (isinstance(region, geometry.Shape) or callable(region)):
            raise TypeError(f"phases[{k}] must be a geometry.Shape or a function points[N, d] -> bool[N], "
                            f"got {region!r}")
    return len(phases) + 1


def _phase_of(fluid: np.ndarray, phases, dx: float) -> np.ndarray:
    """int ``[N_f]``: the index k of the first region of ``phases`` that holds each point, else
    len(phases) (the last phase). ValueError naming ``phases[k]`` for a region with no particle."""
    phase = np.full(len(fluid), len(phases), dtype=np.int32)
    free = np.ones(len(fluid), bool)
    for k, region in enumerate(phases):
        if isinstance(region, geometry.Shape):
            if region.dim != fluid.shape[1]:
                raise ValueError(f"phases[{k}] is a {region.dim}-D shape but the box is {fluid.shape[1]}-D")
            inside = np.asarray(region.signed_distance(fluid)) > 0
        else:
            inside = np.asarray(region(fluid))
            if inside.shape != (len(fluid),) or inside.dtype != bool:
                raise ValueError(f"phases[{k}] must map points [N, d] to bool [N]; got {inside.dtype} of shape "
                                 f"{list(inside.shape)} for N = {len(fluid)}")
        mine = inside & free
        if not mine.any():
            raise ValueError(f"phases[{k}] (phase {k + 1}) holds no fluid particle at dx={dx}: make the region larger "
                             f"than a lattice cell, move it into the fluid, or use a smaller dx")
        phase[mine] = k
        free &= ~mine
    if phases and not free.any():
        raise ValueError(f"the last phase ({len(phases) + 1}, outside every region of phases) holds no fluid particle: "
                         f"the regions cover the whole fluid")
    return phase


def _per_phase(name: str, value, n_phases: int, default: float) -> list[float]:
    """One positive number per phase: None -> ``default`` for each, a number -> it for each."""
    values = [default] * n_phases if value is None else value
    if np.ndim(as_floats(name, values)) == 0:
        values = [values] * n_phases
    values = list(np.atleast_1d(as_floats(name, values)))
    if len(values) != n_phases:
        raise ValueError(f"{name} must have one value per phase ({n_phases}: the {n_phases - 1} regions of phases and "
                         f"the rest), got {len(values)}")
    require_positive(**{f"{name}[{k}]": v for k, v in enumerate(values)})
    return [float(v) for v in values]


def _sigma(sigma, n_phases: int, has_walls: bool) -> np.ndarray:
    """The σ matrix of the names in ``sigma`` (`model.sigma_indices`); None: D.SIGMA between
    every two fluid phases and 0 against the wall."""
    if sigma is None:
        sigma = {f"sigma_{i}{j}": D.SIGMA for i in range(1, n_phases + 1) for j in range(i + 1, n_phases + 1)}
    if not isinstance(sigma, Mapping):
        raise TypeError(f"sigma must be a dict of surface tensions by name, e.g. {{'sigma_12': 1.0, 'sigma_1w': 0.5}}, "
                        f"got {sigma!r}")
    for key, value in sigma.items():
        try:
            sigma_indices(str(key), n_phases)
        except ValueError as err:
            raise ValueError(f"sigma: {err} (phases 1..{n_phases} and 'w', e.g. sigma_12, sigma_1w)") from None
        if "w" in str(key)[6:] and not has_walls:
            raise ValueError(f"sigma: {key} is a wall tension but the scene has no walls")
        require_range(key, value, lo=0.0)
    return sigma_matrix(n_phases, has_walls, **{k: float(v) for k, v in sigma.items()})


def _equivalent_radius(volume: float, dim: int) -> float:
    """The radius of the d-ball of ``volume``: (V Γ(d/2 + 1)/π^(d/2))^(1/d) ((A/π)^½ in 2-D)."""
    return (volume * math.gamma(dim / 2 + 1) / math.pi ** (dim / 2)) ** (1.0 / dim)


def scene_from_particles(*, fluid, domain: Domain, dx: float, wall=None, wall_weight=None, walls=None, phases=(),
                         sigma=None, density=None, viscosity=None, gravity=None, h_factor=D.H_FACTOR, length=None,
                         height=0.0, contact_line=D.CONTACT_LINE, no_slip=D.NO_SLIP, kernel=D.KERNEL, dtype=D.DTYPE,
                         dt=None, dt_factor=D.DT_FACTOR, chi=None, chi_factor=D.CHI_FACTOR, sound_speed=None,
                         delta=D.DELTA, allow_unstable_dt=False, observables=(), name="scene", info=None,
                         kwargs=None) -> Scene:
    """The `Scene` of given particles: ``fluid`` ``[N_f, d]`` (Δx^d each) and ``wall`` ``[N_w, d]``
    (Δx^d·wall_weight each, weights None: ones) in the `Domain` ``domain``, with the solid
    ``walls`` (a `geometry.Shape`, whose 2 φ n gives the wall particles' mirror vectors). The
    lower-level half of `scene_from_geometry`, for fluid that is not the square lattice (the
    hexagonal channel of `scenes.channel`). Particle order: fluid, then walls.

    The other arguments are those of `scene_from_geometry`; ``kwargs`` is stored as
    ``info["kwargs"]`` (None: empty).
    """
    fluid = np.asarray(as_floats("fluid", fluid))
    dim = domain.dim
    if fluid.ndim != 2 or fluid.shape[1] != dim:
        raise ValueError(f"fluid must have shape [N_f, {dim}], got {list(fluid.shape)}")
    wall = np.zeros((0, dim)) if wall is None else np.asarray(as_floats("wall", wall))
    if wall.ndim != 2 or wall.shape[1] != dim:
        raise ValueError(f"wall must have shape [N_w, {dim}], got {list(wall.shape)}")
    if len(wall) and walls is None:
        raise ValueError("wall particles need walls, the geometry.Shape of their solid (for their mirror vectors)")
    if not len(fluid):
        raise ValueError(f"the scene has no fluid particle: the walls fill the box at dx={dx}")
    n_phases = _n_phases(phases)
    density = _per_phase("density", density, n_phases, D.DENSITY)
    viscosity = _per_phase("viscosity", viscosity, n_phases, D.VISCOSITY)
    sigma = _sigma(sigma, n_phases, len(wall) > 0)
    g = np.zeros(dim) if gravity is None else gravity
    require_positive(dx=dx)
    phase = _phase_of(fluid, phases, dx)
    if length is None:
        length = _equivalent_radius(float(np.sum(phase == 0)) * dx**dim, dim)
    position = np.concatenate([fluid, wall])
    is_wall = np.arange(len(position)) >= len(fluid)
    return assemble(
        name=name, kwargs=kwargs, position=position, phase=np.concatenate([phase, np.full(len(wall), n_phases)]),
        is_wall=is_wall, domain=domain, dx=dx, h_factor=h_factor, rho0=density, eta=viscosity, sigma=sigma,
        gravity=g, length=length, height=height, delta=delta, chi_factor=chi_factor, chi=chi,
        sound_speed=sound_speed, dt=dt, dt_factor=dt_factor, dtype=dtype, kernel=kernel, contact_line=contact_line,
        no_slip=no_slip, walls=walls if len(wall) else None, wall_weight=wall_weight,
        allow_unstable_dt=allow_unstable_dt, info=info, observables=observables)


def _description(value):
    """A JSON-ready description of a keyword value (a Shape: its `as_dict`; a function: its name)."""
    if isinstance(value, geometry.Shape):
        return value.as_dict()
    if isinstance(value, (tuple, list)):
        return [_description(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _description(v) for k, v in value.items()}
    if callable(value):
        return f"function {getattr(value, '__qualname__', repr(value))}"
    return value


@scene_builder
def scene_from_geometry(*, box, dx, periodic=None, walls=None, phases=(), sigma=None, density=None, viscosity=None,
                        gravity=None, h_factor=D.H_FACTOR, length=None, height=0.0, contact_line=D.CONTACT_LINE,
                        no_slip=D.NO_SLIP, kernel=D.KERNEL, dtype=D.DTYPE, dt=None, dt_factor=D.DT_FACTOR, chi=None,
                        chi_factor=D.CHI_FACTOR, sound_speed=None, delta=D.DELTA, allow_unstable_dt=False,
                        observables=(), name="scene", info=None) -> Scene:
    """A scene of one's own: fluid in a box, walls of any shape, phases as regions.

    box          (lo, hi): the fluid's box, filled with the square lattice of spacing ``dx``
                 (points at cell centres, `geometry.lattice`); Δx^d per fluid particle.
    periodic     one bool per axis (None: no axis periodic); a periodic axis must be a whole
                 number of dx. On the others the `Domain` reaches 3h beyond the outermost walls.
    walls        the solid, a `geometry.Shape` (φ > 0 inside), or None: its wall particles
                 (`geometry.wall_particles`, 3h deep, mass ρ¹ Δx^d × their weight) and their
                 mirror vectors 2 φ n. Fluid lattice points in the solid (φ >= 0) or not farther
                 than Δx/2 from a wall particle are left out. A wall not aligned with the lattice
                 (curved, inclined) leaves the fluid next to it off the lattice's number density
                 at the start, which the first steps relax (the run's density check allows for
                 the start's own error; docs/own-scene.md, "Walls as shapes").
    phases       regions of the fluid phases 1..P−1, each a `geometry.Shape` (inside: φ > 0) or
                 a function ``points[N, d] -> bool[N]``; the first region holding a point wins,
                 the rest of the fluid is phase P (P = len(phases) + 1). No phase may be empty.
    sigma        surface tensions by name (`model.sigma_indices`): {"sigma_12": 1.0,
                 "sigma_1w": 0.5, "sigma_2w": 0.5}; pairs not named are 0. None: D.SIGMA
                 between every two fluid phases, 0 against the wall (a 90° wall).
    density, viscosity   ρ and η, one per phase (a single number: every phase); None: D.DENSITY,
                 D.VISCOSITY.
    gravity      the body force per unit mass, d numbers (None: none).
    length       the length scale of the sound-speed, χ and Δt rules (`sphjax.scales`); None:
                 the equivalent radius of phase 1, (A/π)^½ in 2-D (its lattice area A).
    height       the hydrostatic height of the sound-speed and χ rules (0: none).
    name, info, observables   the scene's name, entries added to ``scene.info``, and the names in
                 `observables.SHAPE_OBSERVABLES` that a run records.
    The other keywords are those of the built-in scenes (`sessile_drop`): h_factor (h/Δx, walls
    3h deep), contact_line, no_slip, kernel, dtype, dt, dt_factor, chi, chi_factor, sound_speed,
    delta, allow_unstable_dt; validation, scales, defaults and the Δt rule are `base.assemble`'s.

    ``info["kwargs"]`` describes the call (shapes by `as_dict`, functions by name); the file of a
    run rebuilds the scene from its arrays (`io.scene_from_file`), not from this description.
    ValueError / TypeError naming the parameter and what it allows.
    """
    kwargs = {k: _description(v) for k, v in locals().items() if k not in ("name", "info")}
    n_phases = _n_phases(phases)  # the phases' physics first, before any particle is placed
    _per_phase("density", density, n_phases, D.DENSITY)
    _per_phase("viscosity", viscosity, n_phases, D.VISCOSITY)
    _sigma(sigma, n_phases, walls is not None)
    parts = particles_from_geometry(box=box, dx=dx, periodic=periodic, walls=walls, h_factor=h_factor)
    if walls is not None and len(parts.fluid) and not len(parts.wall):
        raise ValueError(f"walls: no solid within reach of the fluid in box={box} (3h = {3 * h_factor * dx:.4g})")
    return scene_from_particles(
        fluid=parts.fluid, domain=parts.domain, dx=dx, wall=parts.wall, wall_weight=parts.wall_weight, walls=walls,
        phases=phases, sigma=sigma, density=density, viscosity=viscosity, gravity=gravity, h_factor=h_factor,
        length=length, height=height, contact_line=contact_line, no_slip=no_slip, kernel=kernel, dtype=dtype, dt=dt,
        dt_factor=dt_factor, chi=chi, chi_factor=chi_factor, sound_speed=sound_speed, delta=delta,
        allow_unstable_dt=allow_unstable_dt, observables=observables, name=name, info=info, kwargs=kwargs)
