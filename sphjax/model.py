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

CONTACT_LINE_TREATMENTS = ("original", "image", "smooth_image")
DTYPES = ("float32", "float64")
TAIT_GAMMA = 7.0  # γ of the Tait equation of state p = p0 [(ρ/ρ0)^γ − 1] + χ (docs/method.md §3)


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
    which the mirror-point averages of ``contact_line="smooth_image"`` need; shape ``[N_w, 0]`` where the builder does not
    know the wall's surface; and ``wall_weight`` ``[N_w]``, V_w/Δx^d of each wall particle, the
    number of fluid particles it stands for in the density sum (1 on a lattice; a curved wall's
    rings, `geometry.wall_particles`, weigh their share of the layer's area).
    Build with `Particles.of`, which derives ``wall_ids`` from ``is_wall``."""

    phase: jax.Array
    mass: jax.Array
    is_wall: jax.Array
    wall_ids: jax.Array
    wall_mirror: jax.Array
    wall_weight: jax.Array

    @classmethod
    def of(cls, phase, mass, is_wall, wall_mirror=None, wall_weight=None) -> "Particles":
        """``wall_mirror`` ``[N_w, d]`` and ``wall_weight`` ``[N_w]`` in the order of the wall
        particles (None: not known, and ones: every wall particle stands for one fluid particle),
        both in the dtype of ``mass``."""
        wall_ids = np.flatnonzero(np.asarray(is_wall)).astype(np.int32)
        mass = jnp.asarray(mass)
        if wall_mirror is None:
            wall_mirror = np.zeros((len(wall_ids), 0))
        if wall_weight is None:
            wall_weight = np.ones(len(wall_ids))
        wall_weight = jnp.asarray(wall_weight, dtype=mass.dtype)
        if wall_weight.shape != (len(wall_ids),):
            raise ValueError(f"wall_weight must have one entry per wall particle, shape [{len(wall_ids)}], "
                             f"got {list(wall_weight.shape)}")
        return cls(phase=jnp.asarray(phase), mass=mass, is_wall=jnp.asarray(is_wall),
                   wall_ids=jnp.asarray(wall_ids), wall_mirror=jnp.asarray(wall_mirror, dtype=mass.dtype),
                   wall_weight=wall_weight)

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
    """Static choices; hashable, used as a `jit` static argument. A scene's Model holds only the
    switches that change its compiled step: without walls ``contact_line`` and ``no_slip`` are None.

    dim            spatial dimension (1, 2 or 3).
    n_phases       number of fluid phases P.
    dx, h          initial spacing and smoothing length (cutoff 3h), in length units.
    domain         the `Domain`.
    walls          wall particles exist (wall boundary condition, wall phase in the σ matrix).
    gravity        a body-force term exists.
    surface_tension  the CSS surface stress exists.
    contact_line   the wall treatment, one of `CONTACT_LINE_TREATMENTS` (None without walls).
                   Each name fixes the whole treatment (docs/method.md §6–7):

                   "original"      Hu & Adams (2006): the wall is a phase of fixed colour; wall
                                   particles carry the fluid–wall stresses Σ_l σ^{wl} S(∇C^l) of
                                   the fluid they see, and no fluid–fluid colour. Wall fields are
                                   Shepard averages around each wall particle. For comparing with
                                   the method the paper improves on.
                   "image"         the paper's image phase (Adami, Hu & Adams): each wall particle
                                   takes the phase of its nearest fluid particle, which continues
                                   the fluid–fluid interface and its stress into the wall; its
                                   fluid–wall tension is that of its image phase (so a common
                                   shift of both wall tensions does not act on the contact line).
                                   Shepard averages. For reproducing the paper.
                   "smooth_image"  recommended: the wall particles' colour is the mean colour
                                   around their mirror points (continuous in the particle
                                   positions: least pinning, usable derivatives); they carry the
                                   fluid's whole surface stress mirrored in the wall surface
                                   (`walls.mirrored_wall_stress`), the fluid side the whole
                                   fluid–wall stress; all wall fields (pressure, ghost velocity,
                                   stress, colour) are averaged around the mirror points
                                   (`walls.wall_neighbours`; needs ``particles.wall_mirror``).

                   With surface tension every treatment corrects the wall pressure so that the
                   normal traction −p + Π_nn is continuous (`walls.traction_wall_pressure`).
                   experiments/README.md compares them.
    no_slip        no-slip (True) or free-slip (False) walls (None without walls).
    dtype          "float32" or "float64" (float64 needs ``jax_enable_x64``).
    skin           neighbour-list skin (dr_threshold) in units of dx.
    kernel         "quintic" (the spline, default) or "wendland_c4" (`kernels`), both of support
                   3h; every kernel-weighted sum uses it, the mirror-point averages included.

    ``gamma`` is the Tait exponent `TAIT_GAMMA`, a constant, not a choice.
    """

    dim: int
    n_phases: int
    dx: float
    h: float
    domain: Domain
    walls: bool = False
    gravity: bool = False
    surface_tension: bool = True
    contact_line: str | None = None
    no_slip: bool | None = None
    dtype: str = "float64"
    skin: float = 0.5
    kernel: str = "quintic"

    def __post_init__(self):
        if self.dim not in (1, 2, 3):
            raise ValueError(f"dim must be 1, 2 or 3, got {self.dim}")
        if self.dim != self.domain.dim:
            raise ValueError(f"dim={self.dim} but the domain has {self.domain.dim} axes")
        if self.walls:
            if self.contact_line not in CONTACT_LINE_TREATMENTS:
                raise ValueError(f"contact_line must be one of {CONTACT_LINE_TREATMENTS} for a scene with walls, "
                                 f"got {self.contact_line!r}")
            if not isinstance(self.no_slip, (bool, np.bool_)):
                raise ValueError(f"no_slip must be True or False for a scene with walls, got {self.no_slip!r}")
        elif self.contact_line is not None or self.no_slip is not None:
            raise ValueError(f"contact_line and no_slip are wall options: None without walls, got "
                             f"contact_line={self.contact_line!r}, no_slip={self.no_slip!r}")
        if self.dtype not in DTYPES:
            raise ValueError(f"dtype must be one of {DTYPES}, got {self.dtype!r}")
        if self.kernel not in KERNELS:
            raise ValueError(f"kernel must be one of {KERNELS}, got {self.kernel!r}")
        if self.kernel == "wendland_c4" and self.dim == 1:
            raise ValueError("kernel='wendland_c4' needs dim 2 or 3 (its 1-D form is another function)")
        if not self.dx > 0 or not self.h > 0:
            raise ValueError(f"dx and h must be > 0, got dx={self.dx}, h={self.h}")

    @property
    def cutoff(self) -> float:
        return 3.0 * self.h

    @property
    def float_dtype(self):
        return jnp.float64 if self.dtype == "float64" else jnp.float32

    @property
    def gamma(self) -> float:
        """The Tait exponent γ (`TAIT_GAMMA`)."""
        return TAIT_GAMMA

    @property
    def mirror_average(self) -> bool:
        """The wall fields are averaged around the mirror points (contact_line "smooth_image")."""
        return self.contact_line == "smooth_image"

    def replace(self, **kw) -> "Model":
        return dataclasses.replace(self, **kw)

    def to_dict(self) -> dict:
        """The fields as plain values (the domain as a dict of lists), for a file."""
        d = dataclasses.asdict(self)
        d["domain"] = {k: list(v) for k, v in d["domain"].items()}
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "Model":
        """Inverse of `to_dict`. A dict written before the wall treatments were named (with
        ``wall_stress``, ``wall_pressure``, ``wall_average``, ``gamma`` and contact_line "none")
        is read if its configuration is one of today's treatments, else ValueError naming it."""
        d = dict(d)
        domain = d.pop("domain")
        if not isinstance(domain, Domain):
            domain = Domain(**{k: tuple(v) for k, v in domain.items()})
        legacy = {k: d.pop(k) for k in ("wall_stress", "wall_pressure", "wall_average", "gamma") if k in d}
        if legacy or d.get("contact_line") == "none":
            d.update(_treatment_of_legacy(d, legacy))
        return cls(domain=domain, **d)


# the configurations of the former switches that today's treatments are (wall stress "B" and "C"
# are "A" without an image phase; the paper's image method at σ¹ʷ = σ²ʷ = 0 is B or C alike)
_LEGACY_TREATMENTS = {("none", "A", "shepard"): "original", ("none", "B", "shepard"): "original",
                      ("none", "C", "shepard"): "original", ("image", "C", "shepard"): "image",
                      ("smooth_image", "S", "mirror"): "smooth_image"}


def _treatment_of_legacy(d: dict, legacy: dict) -> dict:
    """contact_line and no_slip of a Model dict with the former switches (`Model.from_dict`)."""
    if legacy.get("gamma", TAIT_GAMMA) != TAIT_GAMMA:
        raise ValueError(f"model: gamma={legacy['gamma']} is not the Tait exponent {TAIT_GAMMA} sphjax uses")
    if not d.get("walls"):
        return {"contact_line": None, "no_slip": None}
    key = (d.get("contact_line"), legacy.get("wall_stress", "S"), legacy.get("wall_average", "shepard"))
    rule = legacy.get("wall_pressure", "traction")
    treatment = _LEGACY_TREATMENTS.get(key) if rule == "traction" or not d.get("surface_tension") else None
    if treatment is None and not d.get("surface_tension"):  # no stress: only the wall average counts
        treatment = "smooth_image" if key[2] == "mirror" else "original"
    if treatment is None:
        raise ValueError(f"model: contact_line={key[0]!r} with wall_stress={key[1]!r}, wall_average={key[2]!r}, "
                         f"wall_pressure={rule!r} is no longer a wall treatment; today's are "
                         f"{CONTACT_LINE_TREATMENTS} (sphjax.model.Model)")
    return {"contact_line": treatment}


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
