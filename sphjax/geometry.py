"""Walls as geometry: a solid described by its signed distance φ, with normals and mirror points.

Convention: φ(x) > 0 inside the solid, φ(x) < 0 in the fluid, |∇φ| = 1 near the surface φ = 0.
From it, for any point x near the wall,

    wall normal into the fluid   n(x) = −∇φ(x)
    mirror point in the surface  x* = x − 2 φ(x) ∇φ(x) = x + 2 φ(x) n(x)

(for a wall particle at depth d = φ(x_w) > 0, x* lies at distance d on the fluid side). The
engine reads walls only through these three functions: the penetration check (a fluid particle
with φ > 0 is inside a wall), the mirror-point wall averages and the drop-shape observables
(coordinates along and across the wall). A shape of its own needs only its signed distance.

`Plane` is the building block of this release; `Walls` is the union of planes (φ = max_k φ_k,
the solid is the union of the half-spaces), which describes the channel of the drop scenes (a
floor and a lid) and any flat wall at any angle. All fields are tuples of floats, so a `Walls`
is hashable and a `jit` static argument.
"""
from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp
import numpy as np


@dataclasses.dataclass(frozen=True)
class Plane:
    """The solid half-space ``{x : (x − point)·normal < 0}``; ``normal`` is the unit normal from
    the wall into the fluid (it is normalised here, unless its length is 1 to within rounding,
    so that a stored plane reads back bit for bit). φ(x) = −(x − point)·normal."""

    point: tuple[float, ...]
    normal: tuple[float, ...]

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
        object.__setattr__(self, "normal", tuple(float(v) for v in normal))

    @property
    def dim(self) -> int:
        return len(self.point)

    def signed_distance(self, x):
        """φ(x) ``[...]`` for positions ``x[..., d]`` (> 0 inside the solid)."""
        return -jnp.sum((x - jnp.asarray(self.point, x.dtype)) * jnp.asarray(self.normal, x.dtype), axis=-1)


@dataclasses.dataclass(frozen=True)
class Walls:
    """The union of the solids of ``planes``: φ = max_k φ_k (see the module docstring)."""

    planes: tuple[Plane, ...]

    def __post_init__(self):
        planes = tuple(self.planes)
        if not planes or not all(isinstance(p, Plane) for p in planes):
            raise ValueError("Walls: give at least one geometry.Plane")
        if len({p.dim for p in planes}) != 1:
            raise ValueError("Walls: all planes must have the same dimension")
        object.__setattr__(self, "planes", planes)

    @property
    def dim(self) -> int:
        return self.planes[0].dim

    def _distances(self, x):
        return jnp.stack([p.signed_distance(x) for p in self.planes], axis=-1)  # [..., k]

    def nearest(self, x):
        """Index of the plane whose solid is nearest (largest φ_k) for each position ``[...]``."""
        return jnp.argmax(self._distances(x), axis=-1)

    def signed_distance(self, x):
        """φ(x) = max_k φ_k(x) ``[...]``."""
        return jnp.max(self._distances(x), axis=-1)

    def normal(self, x):
        """n(x) = −∇φ(x), the unit normal into the fluid of the nearest plane, ``[..., d]``."""
        normals = jnp.asarray([p.normal for p in self.planes], x.dtype)
        return normals[self.nearest(x)]

    def mirror(self, x):
        """x* = x + 2 φ(x) n(x), the mirror image of ``x`` in the nearest wall surface."""
        return x + 2.0 * self.signed_distance(x)[..., None] * self.normal(x)

    def as_dict(self) -> dict:
        """A JSON-ready description (`from_dict` reads it back)."""
        return {"planes": [{"point": list(p.point), "normal": list(p.normal)} for p in self.planes]}

    @classmethod
    def from_dict(cls, d: dict) -> "Walls":
        return cls(tuple(Plane(tuple(p["point"]), tuple(p["normal"])) for p in d["planes"]))
