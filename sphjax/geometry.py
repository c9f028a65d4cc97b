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

Wall layers (`wall_particles`). The solid is filled to the depth D (the kernel support 3h) with
n = ceil(D/Δx) layers at the depths (k + ½)Δx below the surface, k < n, each of Δx² (Δx^d) per
particle, so that a fluid particle near the wall sees a wall of the fluid's own number density
1/Δx^d on the other side of the surface:

    plane along an axis   the square lattice ``lattice`` of the slab n Δx deep, over [lo, hi) on
                          the periodic axes and n Δx wider on each side of the open ones (the
                          fluid's own lattice continued through the surface, as the channel
                          walls always were);
    plane at an angle     rows parallel to it, Δx apart along it, weight 1;
    disc                  rings r_k = R ∓ (k + ½)Δx (inside a solid disc / outside it for a pipe)
                          of n_k = round(2π r_k/Δx) particles, alternate rings turned by half a
                          spacing; in 3-D shells of round(4π r_k²/Δx²) Fibonacci points;
    box                   the lattice aligned with its corner ``lo``, weight 1.

A ring's particles are not Δx apart along it (n_k is an integer, and the inner and outer layers
of a curved wall are shorter or longer than the surface), so each carries the weight
w = V_w/Δx^d, its share of the layer's area 2π r_k Δx (volume in 3-D): the density sum counts a
wall particle as w fluid particles and its volume is w Δx^d (`physics.density`). The weights of a
disc's rings add up to the area of the annulus they fill (the disc's area when it is filled to
its centre), so the wall's number density is right on average around a wall of any curvature.
Combined shapes collect their members' layers (inside layers for the members of a union or
intersection and a difference's solid, outside layers for its hole and under a complement) and
keep a candidate only where it lies in the solid within D + Δx/2 of the surface, where its own
member sets φ, and where a particle of the box can see it; then a candidate closer than Δx/2 to
an earlier one is dropped. A shape is not itself periodic: on a periodic axis only the layers
inside the box are kept, which suits a surface that is periodic along that axis (a plane).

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


def wall_particles(solid: Shape, *, dx: float, depth: float, lo, hi, periodic) -> tuple[np.ndarray, np.ndarray]:
    """Wall particles ``[M, d]`` and their weights ``[M]`` (V_w/Δx^d) filling ``solid`` to
    ``depth`` (the kernel support 3h) below its surface, for the fluid box ``[lo, hi)`` with the
    ``periodic`` axes (one bool per axis). The layers follow the surface (module docstring,
    "Wall layers"); every solid point within ``depth`` of the surface that a particle of the box
    can see is covered.

    ValueError for dx or depth not finite and > 0, lo/hi/periodic not of the solid's dimension
    or lo >= hi, and for a shape with no layer rule (a `Shape` subclass of one's own).
    """
    dx, depth = float(dx), float(depth)
    if not (math.isfinite(dx) and dx > 0):
        raise ValueError(f"wall_particles: dx must be finite and > 0, got {dx}")
    if not (math.isfinite(depth) and depth > 0):
        raise ValueError(f"wall_particles: depth must be finite and > 0, got {depth}")
    d = solid.dim
    lo, hi = np.asarray(_floats("wall_particles: lo", lo)), np.asarray(_floats("wall_particles: hi", hi))
    periodic = np.asarray(tuple(periodic), dtype=bool)
    if not (lo.shape == hi.shape == periodic.shape == (d,)) or not np.all(lo < hi):
        raise ValueError(f"wall_particles: lo, hi and periodic must have the solid's {d} axes and lo < hi, "
                         f"got lo={lo.tolist()}, hi={hi.tolist()}, periodic={periodic.tolist()}")
    box = _Reach(lo, hi, periodic, dx, depth, int(math.ceil(depth / dx - 1e-9)))
    positions, weights = [], []
    for x, w, leaf, sign in _layers(solid, False, box):
        keep = _kept(x, solid, leaf, sign, box)
        positions.append(x[keep])
        weights.append(w[keep])
    x, w = np.concatenate(positions), np.concatenate(weights)
    keep = _first_of_close(x, box)
    return x[keep], w[keep]


@dataclasses.dataclass(frozen=True)
class _Reach:
    """The fluid box of `wall_particles` and its layer numbers: n = ceil(depth/Δx) layers."""

    lo: np.ndarray
    hi: np.ndarray
    periodic: np.ndarray
    dx: float
    depth: float
    n: int

    @property
    def reach_lo(self) -> np.ndarray:
        """The box widened by ``depth`` on its open axes (what its particles can see)."""
        return np.where(self.periodic, self.lo, self.lo - self.depth)

    @property
    def reach_hi(self) -> np.ndarray:
        return np.where(self.periodic, self.hi, self.hi + self.depth)


def _layers(shape: Shape, outside: bool, box: _Reach):
    """``[(points, weights, leaf, sign), ...]``: the candidate layers of each plane, disc and box
    in ``shape``, inside the leaf (sign +1) or, for a hole or complement, outside it (sign −1;
    ``outside`` flips at each `Complement` and at a `Difference`'s hole)."""
    if isinstance(shape, (Union, Intersection)):
        return [layer for s in shape.shapes for layer in _layers(s, outside, box)]
    if isinstance(shape, Difference):
        return _layers(shape.solid, outside, box) + _layers(shape.hole, not outside, box)
    if isinstance(shape, Complement):
        return _layers(shape.shape, not outside, box)
    sign = -1.0 if outside else 1.0
    if isinstance(shape, Plane):
        x = _plane_layers(np.asarray(shape.point), sign * np.asarray(shape.normal), box)
        return [(x, np.ones(len(x)), shape, sign)]
    if isinstance(shape, Disc):
        return [(*_disc_layers(np.asarray(shape.centre), shape.radius, outside, box), shape, sign)]
    if isinstance(shape, Box):
        x = _box_layers(shape, sign, box)
        return [(x, np.ones(len(x)), shape, sign)]
    raise ValueError(f"wall_particles: no wall layers for a {type(shape).__name__}; the solid must be made of "
                     f"Plane, Disc and Box with Union, Intersection, Difference and Complement")


def _plane_layers(point: np.ndarray, normal: np.ndarray, box: _Reach) -> np.ndarray:
    """Rows of the half-space behind ``point`` with unit ``normal`` (into the fluid) at depths
    (k + ½)Δx, k < n. Normal ±e_a: ``lattice`` of the slab n Δx deep on axis a and [lo, hi) on
    the periodic axes ([lo − nΔx, hi + nΔx) on the open ones). Else Δx apart along the plane
    from ``point``, over the box's reach."""
    d, dx, n = len(point), box.dx, box.n
    axis = np.flatnonzero(normal != 0.0)
    if len(axis) == 1 and abs(normal[axis[0]]) == 1.0:
        a = int(axis[0])
        slab_lo = np.where(box.periodic, box.lo, box.lo - n * dx)
        slab_hi = np.where(box.periodic, box.hi, box.hi + n * dx)
        slab_lo[a], slab_hi[a] = (point[a] - n * dx, point[a]) if normal[a] > 0 else (point[a], point[a] + n * dx)
        return lattice(slab_lo, slab_hi, dx)
    tangents = _tangents(normal)
    corners = np.stack(np.meshgrid(*zip(box.reach_lo, box.reach_hi), indexing="ij"), axis=-1).reshape(-1, d)
    along = (corners - point) @ tangents.T / dx  # [2^d, d − 1]
    ranges = [np.arange(math.floor(a.min()) - 1, math.ceil(a.max()) + 2) for a in along.T]
    steps = np.stack(np.meshgrid(*ranges, indexing="ij"), axis=-1).reshape(-1, d - 1) @ tangents * dx
    rows = [point - (k + 0.5) * dx * normal + steps for k in range(n)]
    return np.concatenate(rows)


def _tangents(normal: np.ndarray) -> np.ndarray:
    """``[d − 1, d]`` orthonormal directions along the plane of unit ``normal`` (2-D: n rotated by +90°)."""
    if len(normal) == 2:
        return np.array([[-normal[1], normal[0]]])
    if len(normal) != 3:
        raise ValueError(f"wall_particles: planes at an angle need dim 2 or 3, got {len(normal)}")
    axis = np.eye(3)[np.argmin(np.abs(normal))]
    t1 = axis - (axis @ normal) * normal
    t1 = t1 / np.linalg.norm(t1)
    return np.stack([t1, np.cross(normal, t1)])


def _disc_layers(centre: np.ndarray, radius: float, outside: bool, box: _Reach):
    """Rings (shells in 3-D) of radius r_k = R ∓ (k + ½)Δx, k < n (inside: while r_k > 0), of
    n_k = max(1, round(S(r_k)/Δx^(d−1))) particles, S the circle's length or sphere's area,
    each weighing the area (volume) of its layer r_k ± Δx/2 over n_k Δx^d (the innermost ring
    of a disc filled to its centre takes the rest of the disc); alternate rings turned by half
    a spacing."""
    d, dx = len(centre), box.dx
    if d not in (2, 3):
        raise ValueError(f"wall_particles: disc walls need dim 2 or 3, got {d}")
    ball = (lambda r: math.pi * r**2) if d == 2 else (lambda r: 4.0 / 3.0 * math.pi * r**3)
    points, weights = [], []
    for k in range(box.n):
        r = radius + (k + 0.5) * dx if outside else radius - (k + 0.5) * dx
        if r <= 0:
            break
        innermost = not outside and k + 1 < box.n and r - dx <= 0  # it takes the rest, to the centre
        layer = ball(r + 0.5 * dx) - (0.0 if innermost else ball(max(r - 0.5 * dx, 0.0)))
        if d == 2:
            count = max(1, round(2.0 * math.pi * r / dx))
            angle = 2.0 * math.pi * (np.arange(count) + 0.5 * (k % 2)) / count
            unit = np.stack([np.cos(angle), np.sin(angle)], axis=-1)
        else:
            count = max(1, round(4.0 * math.pi * r**2 / dx**2))
            unit = _sphere(count, k)
        points.append(centre + r * unit)
        weights.append(np.full(count, layer / (count * dx**d)))
    return np.concatenate(points), np.concatenate(weights)


def _sphere(count: int, turn: int) -> np.ndarray:
    """``count`` nearly even unit vectors (the Fibonacci sphere), turned about z by ``turn``
    golden angles so that successive shells are staggered."""
    golden = math.pi * (3.0 - math.sqrt(5.0))
    z = 1.0 - 2.0 * (np.arange(count) + 0.5) / count
    angle = golden * (np.arange(count) + turn)
    rho = np.sqrt(1.0 - z**2)
    return np.stack([rho * np.cos(angle), rho * np.sin(angle), z], axis=-1)


def _box_layers(shape: Box, sign: float, box: _Reach) -> np.ndarray:
    """The lattice aligned with the box's corner ``lo`` (cell centres lo + (i + ½)Δx), within
    ``depth`` + Δx/2 inside the box (sign +1) or outside it (sign −1), over the reach."""
    dx, n = box.dx, box.n
    b_lo, b_hi = np.asarray(shape.lo), np.asarray(shape.hi)
    if sign > 0:
        region_lo, region_hi = np.maximum(b_lo, box.reach_lo), np.minimum(b_hi, box.reach_hi)
    else:
        region_lo, region_hi = np.maximum(b_lo - n * dx, box.reach_lo), np.minimum(b_hi + n * dx, box.reach_hi)
    if np.any(region_lo >= region_hi):
        return np.zeros((0, len(b_lo)))
    first = np.floor((region_lo - b_lo) / dx) - 1
    last = np.ceil((region_hi - b_lo) / dx) + 1
    axes = [lo_a + dx * (np.arange(f, l) + 0.5) for lo_a, f, l in zip(b_lo, first, last)]
    x = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=-1)
    phi = sign * np.asarray(shape.signed_distance(jnp.asarray(x)))
    return x[(phi > 0) & (phi < box.depth + 0.5 * dx)]


def _kept(x: np.ndarray, solid: Shape, leaf: Shape, sign: float, box: _Reach) -> np.ndarray:
    """The candidates ``x`` of ``leaf`` that lie in the solid (0 < φ < depth + Δx/2), where the
    leaf sets φ (φ = sign·φ_leaf to 10⁻³Δx), inside [lo, hi) on the periodic axes and within
    ``depth`` of the box on the open ones."""
    if len(x) == 0:
        return np.zeros(0, dtype=bool)
    phi = np.asarray(solid.signed_distance(jnp.asarray(x)), dtype=float)
    own = sign * np.asarray(leaf.signed_distance(jnp.asarray(x)), dtype=float)
    gap = np.where(box.periodic, 0.0, np.maximum(np.maximum(box.lo - x, x - box.hi), 0.0))
    on_box = np.all(~box.periodic | ((x >= box.lo) & (x < box.hi)), axis=-1)
    return ((phi > 0) & (phi < box.depth + 0.5 * box.dx) & (np.abs(phi - own) <= 1e-3 * box.dx) & on_box
            & (np.linalg.norm(gap, axis=-1) <= box.depth))


def _first_of_close(x: np.ndarray, box: _Reach) -> np.ndarray:
    """Mask keeping each point unless an earlier kept one lies within Δx/2 of it (minimum image
    on the periodic axes)."""
    from scipy.spatial import cKDTree
    keep = np.ones(len(x), dtype=bool)
    if len(x) < 2:
        return keep
    base = np.where(box.periodic, box.lo, x.min(axis=0) - box.dx)
    size = np.where(box.periodic, box.hi - box.lo, 2.0 * (x.max(axis=0) - base) + 10.0 * box.dx)
    local = np.minimum(x - base, np.nextafter(size, 0))
    pairs = cKDTree(local, boxsize=size).query_pairs(0.5 * box.dx * (1 + 1e-9), output_type="ndarray")
    for i, j in pairs[np.lexsort((pairs[:, 0], pairs[:, 1]))]:
        if keep[i]:
            keep[j] = False
    return keep
