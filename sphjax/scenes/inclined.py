"""The sessile drop on a flat wall inclined at α to the lattice (no gravity): the fluid lattice
stays axis-aligned, the wall is a `geometry.Plane` at α, so the equilibrium is the circular cap
of `theory.circular_cap` rotated with the wall, and any difference from the α = 0 drop is the
lattice's doing (the wall particles' rows, the jagged fluid edge along the wall).

Layout: a closed container that turns with the wall: the rectangle box_width × box_height of
the wall's frame (s along the wall, z above it), its floor the inclined wall, its sides and lid
planes at right angles to it (`geometry.Plane` ×4, a union), the drop standing on the floor's
middle, far from the other walls. The planes' points are offset by Δx/2 along their surfaces so
that the rows of all four lie on one lattice turned by α: the container's corners are tiled
like the channel's, with no gap between the rows of two walls (a container along the lattice
axes around an inclined floor would meet it at an acute corner, where the rows of the two
leave a gap that fluid leaks through). The fluid is the axis-aligned lattice cut by the four
walls. A periodic channel cannot hold the inclined wall: the plane would have to leave the box
where it enters the periodic image, which on an axis-aligned lattice happens only for rational
tan α and commensurate box sides. The other walls carry the same wall tensions as the floor;
they touch only the ambient, and a uniform wall tension under one phase exerts no tangential force.
"""
from __future__ import annotations

import functools
import math

import numpy as np

from .. import geometry, theory
from ..model import CONTACT_LINE_TREATMENTS
from . import defaults as D
from .base import check_choice, check_dtype, require_positive, require_range, scene_builder
from .channel import cells
from .custom import particles_from_geometry, scene_from_particles
from .wetting import START_SHAPES, check_wall_tensions

__all__ = ["inclined_drop", "CURVED_OBSERVABLES"]

# names in observables.SHAPE_OBSERVABLES that a drop on an inclined or curved wall records
CURVED_OBSERVABLES = ("contact_angle", "contact_angles", "drop_height", "wetted_length")


def drop_checks(builder: str, kw: dict) -> float:
    """The checks every drop builder of this module and `scenes.cylinder` shares (spacing, densities,
    viscosities, dtype, wall treatment, the three tensions); returns the Young angle in degrees."""
    require_positive(dx=kw["dx"], h_factor=kw["h_factor"], rho_drop=kw["rho_drop"], rho_ambient=kw["rho_ambient"],
                     eta_drop=kw["eta_drop"], eta_ambient=kw["eta_ambient"], delta=kw["delta"])
    check_dtype(kw["dtype"])
    check_choice("contact_line", kw["contact_line"], CONTACT_LINE_TREATMENTS)
    return check_wall_tensions(builder, kw["sigma_12"], kw["sigma_1w"], kw["sigma_2w"])


def drop_scene(name: str, kw: dict, parts, walls, drop, *, length: float, info: dict):
    """The two-phase scene of the builder keywords ``kw``: the region ``drop`` (points -> bool) of
    the fluid particles ``parts`` (`custom.particles_from_geometry`) is phase 1, the rest the
    ambient; the solid ``walls``; no gravity; records `CURVED_OBSERVABLES`."""
    return scene_from_particles(
        fluid=parts.fluid, wall=parts.wall, wall_weight=parts.wall_weight, domain=parts.domain, walls=walls,
        phases=(drop,), dx=kw["dx"], h_factor=kw["h_factor"],
        sigma={"sigma_12": kw["sigma_12"], "sigma_1w": kw["sigma_1w"], "sigma_2w": kw["sigma_2w"]},
        density=[kw["rho_drop"], kw["rho_ambient"]], viscosity=[kw["eta_drop"], kw["eta_ambient"]],
        length=length, delta=kw["delta"], chi_factor=kw["chi_factor"], chi=kw["chi"],
        sound_speed=kw["sound_speed"], dt=kw["dt"], dt_factor=kw["dt_factor"], dtype=kw["dtype"],
        kernel=kw["kernel"], contact_line=kw["contact_line"], no_slip=kw["no_slip"],
        allow_unstable_dt=kw["allow_unstable_dt"], name=name, kwargs=kw, info=info, observables=CURVED_OBSERVABLES)


def wall_frame(points, foot, tangent, normal):
    """(s, z) of ``points[N, 2]``: the coordinate along the wall from ``foot`` and the height above it."""
    rel = np.asarray(points) - np.asarray(foot)
    return rel @ np.asarray(tangent), rel @ np.asarray(normal)


def _rectangle(points, foot, tangent, normal, width: float, height: float):
    """The points of the ``width × height`` rectangle standing on the wall, centred on ``foot``."""
    s, z = wall_frame(points, foot, tangent, normal)
    return (np.abs(s) < width / 2) & (z > 0) & (z < height)


def _cap(points, foot, tangent, normal, cap: dict):
    """The points above the wall inside the circle of the cap ``cap`` (`theory.circular_cap`) on ``foot``."""
    s, z = wall_frame(points, foot, tangent, normal)
    return (z > 0) & (s**2 + (z - cap["centre_height"]) ** 2 < cap["R"] ** 2)


def _cap_outline(foot, tangent, normal, cap: dict, n: int = 65) -> np.ndarray:
    """``n`` points on the cap's arc, contact point to contact point through the apex ``[n, 2]``."""
    theta = math.acos(max(-1.0, min(1.0, -cap["centre_height"] / cap["R"])))
    phi = np.linspace(-theta, theta, n)
    s, z = cap["R"] * np.sin(phi), cap["centre_height"] + cap["R"] * np.cos(phi)
    return np.asarray(foot) + s[:, None] * np.asarray(tangent) + z[:, None] * np.asarray(normal)


def _check_clear(builder: str, what: str, points, walls, clearance: float):
    """ValueError unless every point of ``points[N, 2]`` lies at least ``clearance`` from the solid
    ``walls`` (the drop on the floor excepted: its distance from the floor is not checked)."""
    import jax.numpy as jnp
    others = geometry.Union(geometry.components(walls)[1:])
    gap = float(-np.max(np.asarray(others.signed_distance(jnp.asarray(points)))))
    if gap < clearance:
        raise ValueError(f"{builder}: the {what} comes within {gap:.4g} of the container's side walls or lid; it "
                         f"must keep two kernel cutoffs ({clearance:.4g}) away: enlarge box_width/box_height or "
                         f"shrink the drop")


def container(foot, tangent, normal, width: float, height: float, dx: float):
    """The solid around the ``width × height`` rectangle of the wall's frame standing on ``foot``:
    floor, lid and the two sides as planes (floor first), each plane's point Δx/2 from the
    rectangle's corner along its surface so that their rows lie on one lattice turned with the wall."""
    f, t, n = (np.asarray(v, dtype=float) for v in (foot, tangent, normal))
    half = 0.5 * dx
    planes = ((f + half * t, n), (f + height * n + half * t, -n),
              (f - 0.5 * width * t + half * n, t), (f + 0.5 * width * t + half * n, -t))
    return geometry.Union(tuple(geometry.Plane(tuple(p), tuple(v)) for p, v in planes))


@scene_builder
def inclined_drop(*, incline=0.0, width=1.0, height=0.5, start="rectangle", box_width=3.0, box_height=1.5,
                  sigma_12=D.SIGMA, sigma_1w=0.0, sigma_2w=0.0, dx=1 / 30, h_factor=D.H_FACTOR, rho_drop=D.DENSITY,
                  rho_ambient=D.DENSITY, eta_drop=D.VISCOSITY, eta_ambient=D.VISCOSITY, contact_line=D.CONTACT_LINE,
                  no_slip=D.NO_SLIP, kernel=D.KERNEL, dtype=D.DTYPE, dt=None, dt_factor=D.DT_FACTOR, chi=None,
                  chi_factor=D.CHI_FACTOR, sound_speed=None, delta=D.DELTA, allow_unstable_dt=False):
    """A drop of phase 1 on a flat wall inclined at ``incline`` α to the lattice, relaxing to the
    circular cap of the Young angle (no gravity; the module docstring gives the layout).

    incline      α in degrees, 0–90: the wall's normal into the fluid is n = (−sin α, cos α), its
                 tangent t = (cos α, sin α); α = 0 is the floor of `sessile_drop`, α = 90° a wall
                 on the drop's right. The plane passes through the foot (0, 0), where the drop stands.
    width, height, start   the start, as in `sessile_drop`: "rectangle" (width × height standing
                 on the wall, rotated with it), "tall" (width/2 × 2 height), "flat" (2 width ×
                 height/2), or "cap" (the Young angle's cap of area width·height); the fluid
                 lattice points inside it are the drop (its area is within a lattice perimeter of
                 the shape's: the lattice is not rotated).
    box_width, box_height   the container along and across the wall (whole numbers of dx); the
                 start and the equilibrium cap must keep two kernel cutoffs (6h) from its sides and lid.
    sigma_12, sigma_1w, sigma_2w   surface tensions, Young: cos θ = (σ²ʷ − σ¹ʷ)/σ¹² (θ in the drop);
                 the outer walls carry the same σ¹ʷ, σ²ʷ.
    The other parameters are those of `sessile_drop` (square lattice only: the fluid is the
    lattice of `custom.scene_from_geometry`; the wall particles follow the plane,
    `geometry.wall_particles`).

    At α ≠ 0 the lattice, cut by the wall, leaves fluid particles closer to it than Δx/2, whose
    summation density at t = 0 is off by up to ~20 %; the first steps relax it (`simulate`'s
    density check allows for the start's own error, `failures.Limits.density_bound`).

    ``info``: "area", "n_drop", "young_angle" (degrees), "theory" (`theory.circular_cap` of the
    lattice area: the equilibrium in the wall's frame), "incline", "foot", "tangent", "normal",
    "t_end", "start", "start_size". Runs record contact_angle, contact_angles (against the plane's
    normal), drop_height and wetted_length.
    """
    kw = dict(locals())
    young = drop_checks("inclined_drop", kw)
    require_range("incline", incline, lo=0.0, hi=90.0)
    require_positive(width=width, height=height, box_width=box_width, box_height=box_height)
    if start not in START_SHAPES:
        raise ValueError(f"inclined_drop: start must be one of {START_SHAPES}, got {start!r}")
    nx, ny = cells("box_width", box_width, dx), cells("box_height", box_height, dx)
    if nx % 2:
        raise ValueError(f"inclined_drop: box_width={box_width} must be an even number of dx={dx} (the drop stands "
                         f"in its middle), got {nx}")
    alpha = math.radians(float(incline))
    tangent, normal = (math.cos(alpha), math.sin(alpha)), (-math.sin(alpha), math.cos(alpha))
    foot = (0.0, 0.0)
    walls = container(foot, tangent, normal, nx * dx, ny * dx, dx)
    corners = np.array([[s * t_ + z * n_ for t_, n_ in zip(tangent, normal)]
                        for s in (-nx * dx / 2, nx * dx / 2) for z in (0.0, ny * dx)])
    lo = tuple(math.floor(v / dx - 1e-9) * dx for v in corners.min(axis=0))  # the lattice box around the container
    hi = tuple(math.ceil(v / dx + 1e-9) * dx for v in corners.max(axis=0))
    clearance = 6.0 * h_factor * dx
    if start == "cap":
        cap0 = theory.circular_cap(width * height, young)
        w, hgt = cap0["max_width"], cap0["height"]
        outline = _cap_outline(foot, tangent, normal, cap0)
        drop = functools.partial(_cap, foot=foot, tangent=tangent, normal=normal, cap=cap0)
    else:
        w, hgt = {"rectangle": (width, height), "tall": (width / 2, 2 * height), "flat": (2 * width, height / 2)}[start]
        s, z = np.array([-w / 2, w / 2, w / 2, -w / 2]), np.array([0.0, 0.0, hgt, hgt])
        outline = np.asarray(foot) + s[:, None] * np.asarray(tangent) + z[:, None] * np.asarray(normal)
        drop = functools.partial(_rectangle, foot=foot, tangent=tangent, normal=normal, width=w, height=hgt)
    if w < dx or hgt < dx:
        raise ValueError(f"inclined_drop: the {start} start ({w:.4g} × {hgt:.4g}) must be at least dx={dx} in each "
                         f"direction")
    _check_clear("inclined_drop", f"{start} start", outline, walls, clearance)

    parts = particles_from_geometry(box=(lo, hi), dx=dx, walls=walls, h_factor=h_factor)
    n_drop = int(drop(parts.fluid).sum())
    area = n_drop * dx**2
    cap = theory.circular_cap(area, young)
    _check_clear("inclined_drop", f"equilibrium cap (θ = {young:.4g}°)", _cap_outline(foot, tangent, normal, cap),
                 walls, clearance)
    info = {"area": area, "n_drop": n_drop, "young_angle": young, "theory": cap, "incline": float(incline),
            "foot": foot, "tangent": tangent, "normal": normal, "t_end": 7.0, "start": start, "start_size": (w, hgt)}
    return drop_scene("inclined_drop", kw, parts, walls, drop, length=cap["R"], info=info)
