"""The data of a simulation: `State`, `Particles`, `Params`, `Model`, `Domain`, `Scene`.

* `State`     — what changes every step (positions, velocities, ...). A pytree.
* `Particles` — per-particle constants (phase id, mass, wall mask). A pytree of arrays.
* `Params`    — the physical coefficients a user sweeps or differentiates (σ matrix,
  densities, viscosities, p0, χ, gravity, dt). A pytree: `jax.vmap` / `jax.grad` act on it.
* `Model`     — static, hashable choices (dimension, number of phases, kernel width, which
  terms exist, precision). A `jit` static argument: a term the model leaves out is absent
  from the compiled step, not multiplied by zero.
* `Domain`    — the box and which axes are periodic.

Phases are numbered 1..P for users (``sigma_12``) and 0..P-1 in arrays; the wall phase has
index P in the σ matrix, so ``sigma[0, P]`` is σ¹ʷ.
"""
from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .kernels import KERNELS

CONTACT_LINE_TREATMENTS = ("none", "image", "smooth_image")
WALL_STRESS_VARIANTS = ("0", "A", "B", "C", "S")
WALL_PRESSURE_RULES = ("traction", "adami")
WALL_AVERAGES = ("shepard", "mirror")
DTYPES = ("float32", "float64")


def _pytree(cls):
    """Register a frozen dataclass whose fields are all pytree children."""
    fields = [f.name for f in dataclasses.fields(cls)]
    return jax.tree_util.register_dataclass(cls, data_fields=fields, meta_fields=[])


@_pytree
@dataclasses.dataclass(frozen=True)
class State:
    """Dynamic state. Shapes: position/velocity/acceleration ``[N, d]``; density/pressure ``[N]``.

    ``density`` and ``pressure`` are those of the last force evaluation (wall particles carry
    their extrapolated pressure), kept for output and observables.
    """

    position: jax.Array
    velocity: jax.Array
    acceleration: jax.Array
    density: jax.Array
    pressure: jax.Array
    time: jax.Array

    def replace(self, **kw) -> "State":
        return dataclasses.replace(self, **kw)


@_pytree
@dataclasses.dataclass(frozen=True)
class Particles:
    """Per-particle constants: ``phase`` (int, 0..P-1 fluid, P for walls), ``mass``, ``is_wall``,
    ``wall_ids``, the indices of the wall particles (int32 ``[N_w]``, increasing; its length
    is fixed at trace time, so wall-only terms work on N_w rows instead of N), and
    ``wall_mirror`` ``[N_w, d]``, the vector 2 d_w n_w from each wall particle to its mirror
    point in the fluid (d_w its depth below the wall surface, n_w the normal into the fluid),
    which ``Model.wall_average = "mirror"`` needs; shape ``[N_w, 0]`` where the builder does not
    know the wall's surface. Build with `Particles.of`, which derives ``wall_ids`` from ``is_wall``."""

    phase: jax.Array
    mass: jax.Array
    is_wall: jax.Array
    wall_ids: jax.Array
    wall_mirror: jax.Array

    @classmethod
    def of(cls, phase, mass, is_wall, wall_mirror=None) -> "Particles":
        """``wall_mirror`` ``[N_w, d]`` in the order of the wall particles (None: not known)."""
        wall_ids = np.flatnonzero(np.asarray(is_wall)).astype(np.int32)
        mass = jnp.asarray(mass)
        if wall_mirror is None:
            wall_mirror = np.zeros((len(wall_ids), 0))
        return cls(phase=jnp.asarray(phase), mass=mass, is_wall=jnp.asarray(is_wall),
                   wall_ids=jnp.asarray(wall_ids), wall_mirror=jnp.asarray(wall_mirror, dtype=mass.dtype))

    def replace(self, **kw) -> "Particles":
        return dataclasses.replace(self, **kw)

    @property
    def n(self) -> int:
        return int(self.phase.shape[0])


def _phase_index(label: str, n_phases: int) -> int:
    if label == "w":
        return n_phases
    k = int(label) - 1
    if not 0 <= k < n_phases:
        raise ValueError(f"phase '{label}' does not exist: phases are 1..{n_phases} and 'w'")
    return k


def sigma_indices(name: str, n_phases: int) -> tuple[int, int]:
    """``"sigma_12"`` -> (0, 1); ``"sigma_1w"`` -> (0, P). Raises ValueError on bad names."""
    if not name.startswith("sigma_") or len(name) != 8:
        raise ValueError(f"'{name}' is not a surface-tension name (expected e.g. sigma_12, sigma_1w)")
    a, b = _phase_index(name[6], n_phases), _phase_index(name[7], n_phases)
    if a == b:
        raise ValueError(f"'{name}': a phase has no surface tension with itself")
    return a, b


@_pytree
@dataclasses.dataclass(frozen=True)
class Params:
    """Physical coefficients (all arrays, all differentiable).

    sigma   ``[P+1, P+1]`` symmetric surface-tension matrix, zero diagonal, index P = wall.
    rho0    ``[P]`` reference densities.        eta  ``[P]`` dynamic viscosities.
    p0      Tait reference pressure (common).   chi  background pressure χ (common).
    gravity ``[d]`` body force per unit mass.   dt   time step.

    Named accessors follow the paper: ``params.sigma_12``, ``params.sigma_1w``,
    ``params.sigma_2w``; ``params.replace(sigma_1w=0.5)`` keeps the matrix symmetric.
    """

    sigma: jax.Array
    rho0: jax.Array
    eta: jax.Array
    p0: jax.Array
    chi: jax.Array
    gravity: jax.Array
    dt: jax.Array

    @property
    def n_phases(self) -> int:
        return int(self.rho0.shape[-1])

    def __getattr__(self, name: str) -> Any:
        if name.startswith("sigma_"):
            i, j = sigma_indices(name, self.n_phases)
            return self.sigma[..., i, j]
        raise AttributeError(name)

    def replace(self, **kw) -> "Params":
        """Return a copy with fields or named σ entries (``sigma_1w=...``) replaced."""
        sigma = kw.pop("sigma", self.sigma)
        for name in [k for k in kw if k.startswith("sigma_")]:
            i, j = sigma_indices(name, self.n_phases)
            value = jnp.asarray(kw.pop(name), dtype=sigma.dtype)
            sigma = sigma.at[..., i, j].set(value).at[..., j, i].set(value)
        return dataclasses.replace(self, sigma=sigma, **kw)


@dataclasses.dataclass(frozen=True)
class Domain:
    """Axis-aligned box ``[lo, hi)``; ``periodic[a]`` wraps axis a. Walls are particles, not box faces."""

    lo: tuple[float, ...]
    hi: tuple[float, ...]
    periodic: tuple[bool, ...]

    @property
    def dim(self) -> int:
        return len(self.lo)

    @property
    def length(self) -> tuple[float, ...]:
        return tuple(h - l for l, h in zip(self.lo, self.hi))


@dataclasses.dataclass(frozen=True)
class Model:
    """Static choices; hashable, used as a `jit` static argument.

    dim            spatial dimension (2 or 3).
    n_phases       number of fluid phases P.
    dx, h          initial spacing and smoothing length (cutoff 3h).
    kernel         "quintic" (the spline, default) or "wendland_c4" (`kernels`), both of support 3h.
    domain         the `Domain`.
    walls          wall particles exist (wall BC, wall phase in the σ matrix).
    gravity        a body-force term exists.
    surface_tension  the CSS surface stress exists.
    contact_line   "none" (Hu & Adams 2006), "image" (Adami, Hu & Adams: each wall particle
                   takes the phase of its nearest fluid particle) or "smooth_image" (each wall
                   particle takes the kernel-weighted mean colour of its fluid neighbours,
                   `contact_line.smooth_image_colour`: continuous in the particle positions).
    wall_stress    "0", "A", "B", "C" or "S": which surface stress wall particles carry
                   (METHOD.md §7.2 for 0/A/B; "C" = B with the wall's fluid–wall tension
                   that of its image phase, `contact_line.stress_coefficients`; "S" = the
                   fluid's surface stress mirrored in the wall, `walls.mirrored_wall_stress`,
                   with the whole fluid–wall stress on the fluid side). "S" is the default:
                   its equilibrium angles match Young's law (within 2° at Δx = 1/20 in long
                   runs; C, the paper's continuation of the stress into the wall, is 8° short
                   at 120°). The evidence is in experiments/README.md.
    wall_average   "shepard" (default here; Adami's extrapolation) or "mirror": where the wall
                   particles' pressure, ghost velocity, mirrored stress and smooth image colour
                   are averaged from, the fluid around the wall particle itself or around its
                   mirror point (`walls.wall_neighbours`; needs ``particles.wall_mirror``, which
                   the channel builders supply and `scenes.base.wall_mirror_from_distance` gives
                   for any wall from its signed distance; `sessile_drop`'s default). With S, "mirror"
                   keeps the 90° contact line 1.1·10³× quieter than the original method at
                   Δx = 1/20 (Shepard: 6×) at the same cost; only 64× at 1/30 (t ∈ [30, 40])
                   and 30× at 1/40 (t ∈ [12, 16]), where bursts recur, as quiet as a free drop
                   with no wall: modes the start's symmetry forbids grow there from round-off
                   (experiments/README.md, "Where the bursts come from").
    wall_pressure  "traction" (default): Adami's extrapolated wall pressure corrected so that the
                   normal traction −p + Π_nn is continuous across the wall when there is a
                   surface stress (`walls.traction_wall_pressure`); "adami": eq. 27 as published
                   (the wall tensions then act ≈ 1.2× too strongly, experiments/README.md).
                   No effect without walls or without surface tension.
    no_slip        no-slip (True) or free-slip (False) walls.
    dtype          "float32" or "float64".
    skin           neighbour-list skin (dr_threshold) in units of dx.
    """

    dim: int
    n_phases: int
    dx: float
    h: float
    domain: Domain
    walls: bool = False
    gravity: bool = False
    surface_tension: bool = True
    contact_line: str = "none"
    wall_stress: str = "S"
    wall_pressure: str = "traction"
    wall_average: str = "shepard"
    no_slip: bool = True
    dtype: str = "float64"
    skin: float = 0.5
    gamma: float = 7.0
    kernel: str = "quintic"

    def __post_init__(self):
        if self.dim not in (1, 2, 3):
            raise ValueError(f"dim must be 1, 2 or 3, got {self.dim}")
        if self.dim != self.domain.dim:
            raise ValueError(f"dim={self.dim} but the domain has {self.domain.dim} axes")
        if self.contact_line not in CONTACT_LINE_TREATMENTS:
            raise ValueError(f"contact_line must be one of {CONTACT_LINE_TREATMENTS}, got {self.contact_line!r}")
        if self.wall_stress not in WALL_STRESS_VARIANTS:
            raise ValueError(f"wall_stress must be one of {WALL_STRESS_VARIANTS}, got {self.wall_stress!r}")
        if self.wall_pressure not in WALL_PRESSURE_RULES:
            raise ValueError(f"wall_pressure must be one of {WALL_PRESSURE_RULES}, got {self.wall_pressure!r}")
        if self.wall_average not in WALL_AVERAGES:
            raise ValueError(f"wall_average must be one of {WALL_AVERAGES}, got {self.wall_average!r}")
        if self.dtype not in DTYPES:
            raise ValueError(f"dtype must be one of {DTYPES}, got {self.dtype!r}")
        if self.kernel not in KERNELS:
            raise ValueError(f"kernel must be one of {KERNELS}, got {self.kernel!r}")
        if self.kernel == "wendland_c4" and self.dim == 1:
            raise ValueError("kernel='wendland_c4' needs dim 2 or 3 (its 1-D form is another function)")
        if not self.dx > 0 or not self.h > 0:
            raise ValueError(f"dx and h must be > 0, got dx={self.dx}, h={self.h}")
        if self.contact_line != "none" and not self.walls:
            raise ValueError(f"contact_line={self.contact_line!r} needs walls")

    @property
    def cutoff(self) -> float:
        return 3.0 * self.h

    @property
    def float_dtype(self):
        return jnp.float64 if self.dtype == "float64" else jnp.float32

    def replace(self, **kw) -> "Model":
        return dataclasses.replace(self, **kw)


@dataclasses.dataclass(frozen=True)
class Scales:
    """The scales a scene was built with, which the engine reads (typed, stored with a run).

    sound_speed     c, the largest sound speed of the phases, (γ p0/ρ_min)^(1/2).
    delta           the admissible relative density variation δ the sound speed was chosen for.
    velocity_scale  U, the flow speed the sound speed was chosen for (capillary or gravity
                    velocity); the failure checks bound the kinetic energy with it.
    length          L, the length scale of the sound-speed and background-pressure rules.
    dt_limits       the time-step criteria ``{name: Δt}`` (`integrate.time_step_limits`).
    dt_stable       the smallest of them; a run refuses ``params.dt`` above it unless
                    ``allow_unstable_dt``.
    allow_unstable_dt  the builder accepted a dt above ``dt_stable``.
    """

    sound_speed: float
    delta: float
    velocity_scale: float
    length: float
    dt_limits: dict
    dt_stable: float
    allow_unstable_dt: bool = False

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "Scales":
        return cls(**d)


@dataclasses.dataclass(frozen=True)
class Scene:
    """Everything a run needs: initial `State`, `Particles`, `Params`, `Model`, the wall geometry,
    the scales, the names of the shape observables a run records, and ``info``.

    walls        `geometry.Walls` (None without walls): the solid's signed distance, normals and
                 mirror points; the penetration check and the drop-shape observables read it.
    scales       `Scales`: sound speed, δ, velocity and length scales, time-step limits.
    observables  names in `sphjax.observables.SHAPE_OBSERVABLES` that `simulate` records besides
                 the built-in ones (e.g. ``("contact_angle", "drop_height", "base_width")``).
    info         what describes the scene to a person: the builder's name and keyword arguments,
                 the reference values (Young angle, circular cap, ...). The engine never reads it.
    """

    state: State
    particles: Particles
    params: Params
    model: Model
    info: dict
    walls: Any = None
    scales: Scales | None = None
    observables: tuple = ()

    @property
    def name(self) -> str:
        return self.info.get("name", "scene")

    def replace(self, **kw) -> "Scene":
        return dataclasses.replace(self, **kw)

    def fluid_mask(self) -> np.ndarray:
        return ~np.asarray(self.particles.is_wall)
