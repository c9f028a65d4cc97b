"""Walls as geometry: a solid described by its signed distance φ, with normals and mirror points.

Convention: φ(x) > 0 inside the solid, φ(x) < 0 in the fluid, |∇φ| = 1 near the surface φ = 0.
From it, for any point x near the wall,

    wall normal into the fluid   n(x) = −∇φ(x)/|∇φ(x)|
    nearest surface point        x_s = x + φ(x) n(x)
    mirror point in the surface  x* = x + 2 φ(x) n(x)

(for a wall particle at depth d = φ(x_w) > 0, x* lies at distance d on the fluid side). The
engine reads walls only through these functions: the penetration check (a fluid particle with
φ > 0 is inside a wall), the mirror-point wall averages and the drop-shape observables
(coordinates along and across the wall).

Shapes (`Shape`; frozen dataclasses of floats and tuples, so hashable and a `jit` static
argument; any dimension):

    Plane(point, normal)   the half-space behind the plane, φ = −(x − p)·n
    Disc(centre, radius)   a solid disc (a ball in 3-D), φ = R − |x − c|: a fibre
    Box(lo, hi)            a solid axis-aligned box, φ = −(exact distance to the box surface)
    a | b  Union           φ = max_k φ_k        a & b  Intersection   φ = min_k φ_k
    a - b  Difference      φ = min(φ_a, −φ_b)   ~a     Complement     φ = −φ_a

so ``~Disc(c, R)`` or ``Box(lo, hi) - Disc(c, R)`` is a pipe. φ of a union or intersection is a
distance only near the surface (away from the edges where members meet), which is where the
engine uses it. A shape of its own needs only `Shape.signed_distance` and `Shape.as_dict`: its
normal is then −∇φ by automatic differentiation. The combinations take the normal of the member
that sets φ (exact for members with exact normals; at a tie, the first such member).

`as_dict` / `from_dict` give the JSON form a result file stores; `from_dict` also reads the
former ``{"planes": [{"point": ..., "normal": ...}, ...]}`` as a `Union` of `Plane`s.
"""
from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np


def _norm(v):
    """|v| over the last axis, with a finite gradient (zero) at v = 0."""
    s = jnp.sum(v * v, axis=-1)
    positive = s > 0
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, s, 1.0)), 0.0)


def _unit(v):
    """v/|v| over the last axis; 0 where v = 0."""
    length = _norm(v)
    return v / jnp.where(length > 0, length, 1.0)[..., None]


def _floats(name: str, v) -> tuple[float, ...]:
    """``v`` as a tuple of finite floats, else ValueError naming ``name``."""
    try:
        values = tuple(float(e) for e in v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a sequence of numbers, got {v!r}") from None
    if not values or not all(math.isfinite(e) for e in values):
        raise ValueError(f"{name} must be one or more finite numbers, got {v!r}")
    return values


class Shape:
    """A solid given by its signed distance φ (> 0 inside). Subclasses define `dim`,
    `signed_distance` and `as_dict`; `normal`, `mirror`, `project` and the operators
    ``|`` ``&`` ``-`` ``~`` follow from them."""

    @property
    def dim(self) -> int:
        raise NotImplementedError

    def signed_distance(self, x):
        """φ(x) ``[...]`` for positions ``x[..., d]`` (> 0 inside the solid), in x's dtype."""
        raise NotImplementedError

    def normal(self, x):
        """n(x) = −∇φ/|∇φ| ``[..., d]``, the unit normal into the fluid (by automatic
        differentiation of `signed_distance`; 0 where ∇φ = 0)."""
        x = jnp.asarray(x)
        flat = x.reshape(-1, x.shape[-1])
        gradient = jax.vmap(jax.grad(self.signed_distance))(flat)
        return _unit(-gradient).reshape(x.shape)

    def mirror(self, x):
        """x* = x + 2 φ(x) n(x) ``[..., d]``, the mirror image of ``x`` in the surface."""
        x = jnp.asarray(x)
        return x + 2.0 * self.signed_distance(x)[..., None] * self.normal(x)

    def project(self, x):
        """x_s = x + φ(x) n(x) ``[..., d]``, the nearest surface point (exact for a plane and a
        disc; for a combination, that of the member setting φ)."""
        x = jnp.asarray(x)
        return x + self.signed_distance(x)[..., None] * self.normal(x)

    def as_dict(self) -> dict:
        """A JSON-ready description with ``"type"`` (`from_dict` reads it back)."""
        raise NotImplementedError

    def __or__(self, other: "Shape") -> "Union":
        return Union(components(self) + components(other))

    def __and__(self, other: "Shape") -> "Intersection":
        left = self.shapes if isinstance(self, Intersection) else (self,)
        right = other.shapes if isinstance(other, Intersection) else (other,)
        return Intersection(left + right)

    def __sub__(self, other: "Shape") -> "Difference":
        return Difference(self, other)

    def __invert__(self) -> "Complement":
        return Complement(self)


class Direction(tuple):
    """A unit vector as a tuple of floats (`Plane.normal`) that is also, like every shape's
    `Shape.normal`, a function: ``direction(x)`` is the vector broadcast to ``x[..., d]`` in x's dtype."""

    def __call__(self, x):
        x = jnp.asarray(x)
        return jnp.broadcast_to(jnp.asarray(tuple(self), x.dtype), x.shape)


@dataclasses.dataclass(frozen=True)
class Plane(Shape):
    """The solid half-space ``{x : (x − point)·normal < 0}``; ``normal`` is the unit normal from
    the wall into the fluid (it is normalised here, unless its length is 1 to within rounding,
    so that a stored plane reads back bit for bit). φ(x) = −(x − point)·normal.

    ``plane.normal`` is that normal as a tuple of floats (a `Direction`): ``plane.normal(x)``
    is the exact n(x) of `Shape.normal`."""

    point: tuple[float, ...]
    normal: Direction

    def __post_init__(self):
        point = tuple(float(v) for v in self.point)
        normal = np.asarray(self.normal, dtype=float)
        if normal.shape != (len(point),):
            raise ValueError(f"Plane: normal must have {len(point)} components like point, got {list(normal.shape)}")
        length = float(np.linalg.norm(normal))
        if not (math.isfinite(length) and length > 0) or not all(math.isfinite(v) for v in point):
            raise ValueError(f"Plane: point must be finite and normal finite and nonzero, got {point}, {self.normal}")
        object.__setattr__(self, "point", point)
        if abs(length - 1.0) > 2.0 * np.finfo(float).eps:
            normal = normal / length
        object.__setattr__(self, "normal", Direction(float(v) for v in normal))

    @property
    def dim(self) -> int:
        return len(self.point)

    def signed_distance(self, x):
        """φ(x) = −(x − p)·n ``[...]`` for positions ``x[..., d]`` (> 0 inside the solid)."""
        x = jnp.asarray(x)
        return -jnp.sum((x - jnp.asarray(self.point, x.dtype)) * jnp.asarray(tuple(self.normal), x.dtype), axis=-1)

    def as_dict(self) -> dict:
        return {"type": "Plane", "point": list(self.point), "normal": list(self.normal)}


@dataclasses.dataclass(frozen=True)
class Disc(Shape):
    """The solid disc (a ball in 3-D) of ``radius`` R about ``centre`` c: φ = R − |x − c|, normal
    n = (x − c)/|x − c| (0 at the centre). Outside it is fluid: a fibre; ``~Disc`` is a pipe."""

    centre: tuple[float, ...]
    radius: float

    def __post_init__(self):
        object.__setattr__(self, "centre", _floats("Disc: centre", self.centre))
        radius = float(self.radius)
        if not (math.isfinite(radius) and radius > 0):
            raise ValueError(f"Disc: radius must be finite and > 0, got {self.radius!r}")
        object.__setattr__(self, "radius", radius)

    @property
    def dim(self) -> int:
        return len(self.centre)

    def signed_distance(self, x):
        x = jnp.asarray(x)
        return self.radius - _norm(x - jnp.asarray(self.centre, x.dtype))

    def normal(self, x):
        x = jnp.asarray(x)
        return _unit(x - jnp.asarray(self.centre, x.dtype))

    def as_dict(self) -> dict:
        return {"type": "Disc", "centre": list(self.centre), "radius": self.radius}


@dataclasses.dataclass(frozen=True)
class Box(Shape):
    """The solid axis-aligned box ``[lo, hi]``: φ = −(signed distance to its surface), exact
    inside and outside (with q = |x − c| − b, c the centre and b the half sides,
    φ = −|max(q, 0)| − min(max_a q_a, 0)); the normal by automatic differentiation."""

    lo: tuple[float, ...]
    hi: tuple[float, ...]

    def __post_init__(self):
        lo, hi = _floats("Box: lo", self.lo), _floats("Box: hi", self.hi)
        if len(lo) != len(hi) or not all(a < b for a, b in zip(lo, hi)):
            raise ValueError(f"Box: lo and hi must have the same length and lo < hi on every axis, got {lo}, {hi}")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)

    @property
    def dim(self) -> int:
        return len(self.lo)

    def signed_distance(self, x):
        x = jnp.asarray(x)
        lo, hi = jnp.asarray(self.lo, x.dtype), jnp.asarray(self.hi, x.dtype)
        q = jnp.abs(x - 0.5 * (lo + hi)) - 0.5 * (hi - lo)
        return -_norm(jnp.maximum(q, 0.0)) - jnp.minimum(jnp.max(q, axis=-1), 0.0)

    def as_dict(self) -> dict:
        return {"type": "Box", "lo": list(self.lo), "hi": list(self.hi)}


def _check_members(name: str, shapes) -> tuple:
    shapes = tuple(shapes)
    if not shapes or not all(isinstance(s, Shape) for s in shapes):
        raise ValueError(f"{name}: give at least one geometry.Shape, got {shapes!r}")
    if len({s.dim for s in shapes}) != 1:
        raise ValueError(f"{name}: all shapes must have the same dimension, got {[s.dim for s in shapes]}")
    return shapes


def _pick(values, index):
    """values[..., index[...], :] of ``values[..., k, d]``."""
    return jnp.take_along_axis(values, index[..., None, None], axis=-2)[..., 0, :]


@dataclasses.dataclass(frozen=True)
class Union(Shape):
    """The union of the solids ``shapes``: φ = max_k φ_k, the normal of the member with the
    largest φ_k (the nearest solid; the first at a tie)."""

    shapes: tuple[Shape, ...]

    def __post_init__(self):
        object.__setattr__(self, "shapes", _check_members("Union", self.shapes))

    @property
    def dim(self) -> int:
        return self.shapes[0].dim

    def _distances(self, x):
        return jnp.stack([s.signed_distance(x) for s in self.shapes], axis=-1)  # [..., k]

    def signed_distance(self, x):
        return jnp.max(self._distances(jnp.asarray(x)), axis=-1)

    def normal(self, x):
        x = jnp.asarray(x)
        normals = jnp.stack([s.normal(x) for s in self.shapes], axis=-2)  # [..., k, d]
        return _pick(normals, jnp.argmax(self._distances(x), axis=-1))

    def as_dict(self) -> dict:
        return {"type": "Union", "shapes": [s.as_dict() for s in self.shapes]}


@dataclasses.dataclass(frozen=True)
class Intersection(Shape):
    """The intersection of the solids ``shapes``: φ = min_k φ_k, the normal of the member with
    the smallest φ_k (the first at a tie)."""

    shapes: tuple[Shape, ...]

    def __post_init__(self):
        object.__setattr__(self, "shapes", _check_members("Intersection", self.shapes))

    @property
    def dim(self) -> int:
        return self.shapes[0].dim

    def _distances(self, x):
        return jnp.stack([s.signed_distance(x) for s in self.shapes], axis=-1)

    def signed_distance(self, x):
        return jnp.min(self._distances(jnp.asarray(x)), axis=-1)

    def normal(self, x):
        x = jnp.asarray(x)
        normals = jnp.stack([s.normal(x) for s in self.shapes], axis=-2)
        return _pick(normals, jnp.argmin(self._distances(x), axis=-1))

    def as_dict(self) -> dict:
        return {"type": "Intersection", "shapes": [s.as_dict() for s in self.shapes]}


@dataclasses.dataclass(frozen=True)
class Difference(Shape):
    """The solid ``solid`` with ``hole`` cut out: φ = min(φ_solid, −φ_hole); the normal is the
    solid's where φ_solid sets φ (also at a tie), else minus the hole's."""

    solid: Shape
    hole: Shape

    def __post_init__(self):
        _check_members("Difference", (self.solid, self.hole))

    @property
    def dim(self) -> int:
        return self.solid.dim

    def signed_distance(self, x):
        x = jnp.asarray(x)
        return jnp.minimum(self.solid.signed_distance(x), -self.hole.signed_distance(x))

    def normal(self, x):
        x = jnp.asarray(x)
        own = self.solid.signed_distance(x) <= -self.hole.signed_distance(x)
        return jnp.where(own[..., None], self.solid.normal(x), -self.hole.normal(x))

    def as_dict(self) -> dict:
        return {"type": "Difference", "solid": self.solid.as_dict(), "hole": self.hole.as_dict()}


@dataclasses.dataclass(frozen=True)
class Complement(Shape):
    """Everything outside ``shape``: φ = −φ_shape, n = −n_shape (``~Disc`` is a pipe)."""

    shape: Shape

    def __post_init__(self):
        _check_members("Complement", (self.shape,))

    @property
    def dim(self) -> int:
        return self.shape.dim

    def signed_distance(self, x):
        return -self.shape.signed_distance(jnp.asarray(x))

    def normal(self, x):
        return -self.shape.normal(jnp.asarray(x))

    def as_dict(self) -> dict:
        return {"type": "Complement", "shape": self.shape.as_dict()}


def components(shape: Shape) -> tuple[Shape, ...]:
    """The top-level members of a `Union` (the separate walls: a channel's floor and lid), else
    ``(shape,)``."""
    return shape.shapes if isinstance(shape, Union) else (shape,)


_READERS = {
    "Plane": lambda d: Plane(tuple(d["point"]), tuple(d["normal"])),
    "Disc": lambda d: Disc(tuple(d["centre"]), d["radius"]),
    "Box": lambda d: Box(tuple(d["lo"]), tuple(d["hi"])),
    "Union": lambda d: Union(tuple(from_dict(s) for s in d["shapes"])),
    "Intersection": lambda d: Intersection(tuple(from_dict(s) for s in d["shapes"])),
    "Difference": lambda d: Difference(from_dict(d["solid"]), from_dict(d["hole"])),
    "Complement": lambda d: Complement(from_dict(d["shape"])),
}


def from_dict(d: dict) -> Shape:
    """The `Shape` of `Shape.as_dict`; the former ``{"planes": [{"point", "normal"}, ...]}``
    (result files of earlier releases) is read as the `Union` of its planes. ValueError for an
    unknown ``"type"``."""
    if "type" not in d and "planes" in d:
        return Union(tuple(Plane(tuple(p["point"]), tuple(p["normal"])) for p in d["planes"]))
    kind = d.get("type")
    if kind not in _READERS:
        raise ValueError(f"geometry: unknown shape type {kind!r}; known: {sorted(_READERS)} "
                         f"(or the former {{'planes': [...]}})")
    return _READERS[kind](d)


def lattice(lo, hi, dx: float) -> np.ndarray:
    """Square/cubic lattice of spacing ``dx`` filling [lo, hi), points at cell centres."""
    axes = [lo_a + dx * (np.arange(int(round((hi_a - lo_a) / dx))) + 0.5) for lo_a, hi_a in zip(lo, hi)]
    grid = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grid], axis=-1)
