"""A 2-D drop on a circular wall, no gravity: on a fibre (the solid `geometry.Disc`, convex) or
inside a pipe (the solid outside a circle, ``~Disc``, concave). The equilibrium is the lens of
`theory.drop_on_circle`: an arc meeting the wall circle at the Young angle.

Layout. Fibre: a periodic box (no outer walls) around the disc, so the scene is a row of fibres
each carrying one drop; the box keeps the drop and the fibre at least two kernel cutoffs from
their periodic images (by default four). Pipe: the fluid box is the pipe's bounding square, no
axis periodic, and the fluid is the disc inside the wall. The wall's centre is a lattice corner,
so the lattice is symmetric about the vertical through it, where the drop's middle lies (above
the centre: the drop stands on top of the fibre, or hangs from the top of the pipe).
"""
from __future__ import annotations

import functools
import math

import numpy as np

from .. import geometry, theory
from . import defaults as D
from .base import require_positive, scene_builder
from .channel import cells
from .custom import particles_from_geometry
from .inclined import drop_checks, drop_scene

__all__ = ["drop_on_cylinder", "CYLINDER_STARTS"]

CYLINDER_STARTS = ("cap90", "cap")


def lens_region(points, centre, drop: dict):
    """bool ``[N]``: the points of ``points[N, 2]`` in the lens ``drop`` (`theory.drop_on_circle`) about
    the wall centre ``centre``, drop's middle above it: on the fluid side of the wall circle and on the
    drop's side of the arc. With the contact point (c, y_p) relative to the centre, the arc's half-angle
    γ and s = +1 (fibre) / −1 (pipe), the arc's circle is

        F(x, y) = sin γ (x² − c² + (y − y_p)²) + 2 s c cos γ (y − y_p) = 0,   F < 0 on the drop's side,

    a form that stays exact as the arc flattens (γ → 0, R → ∞)."""
    rel = np.asarray(points) - np.asarray(centre)
    radius = np.hypot(*drop["contact_point"])
    r = np.linalg.norm(rel, axis=-1)
    c, y_p = drop["contact_point"]
    gamma = math.radians(drop["arc_half_angle"])
    s = -1.0 if drop["concave"] else 1.0
    dy = rel[:, 1] - y_p
    side = math.sin(gamma) * (rel[:, 0] ** 2 - c * c + dy * dy) + 2.0 * s * c * math.cos(gamma) * dy < 0
    return side & ((r < radius) if drop["concave"] else (r > radius))


def arc_outline(centre, drop: dict, n: int = 65) -> np.ndarray:
    """``n`` points ``[n, 2]`` on the lens's arc (`theory.drop_on_circle`), contact point to contact point."""
    gamma = math.radians(drop["arc_half_angle"])
    s = -1.0 if drop["concave"] else 1.0
    psi = np.linspace(-abs(gamma), abs(gamma), n)
    bulge = s * math.copysign(1.0, gamma)  # the arc bulges along +y (fibre) or −y (pipe) when γ > 0
    if drop["R"] == math.inf:
        x, y = np.linspace(-1.0, 1.0, n) * drop["contact_point"][0], np.full(n, drop["contact_point"][1])
    else:
        x = drop["R"] * np.sin(psi)
        y = drop["centre"][1] + bulge * drop["R"] * np.cos(psi)
    return np.asarray(centre) + np.stack([x, y], axis=-1)


def _fibre_box(builder: str, shapes, wall_radius: float, dx: float, cutoff: float, box_width, box_height):
    """(lo, hi, centre) of the periodic box around the fibre and the drops ``shapes`` (outlines about
    the origin): given sides (whole numbers of dx) must leave two cutoffs between the shapes and their
    images, None sides leave four; the fibre's centre is a lattice corner, the shapes centred."""
    pts = np.concatenate([*shapes, wall_radius * np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]])])
    lo_ext, hi_ext = pts.min(axis=0), pts.max(axis=0)
    sides = []
    for axis, (name, side) in enumerate((("box_width", box_width), ("box_height", box_height))):
        span = float(hi_ext[axis] - lo_ext[axis])
        if side is None:
            sides.append(math.ceil((span + 4.0 * cutoff) / dx - 1e-9) * dx)
            continue
        n = cells(name, side, dx)
        if n * dx - span < 2.0 * cutoff:
            raise ValueError(f"{builder}: {name}={side} leaves {n * dx - span:.4g} between the fibre with its drop "
                             f"({span:.4g} across) and its periodic image; need at least two kernel cutoffs "
                             f"({2 * cutoff:.4g}): {name} >= {span + 2 * cutoff:.4g}, or None")
        sides.append(n * dx)
    centre = tuple(round((0.5 * side - 0.5 * (lo + hi)) / dx) * dx for side, lo, hi in zip(sides, lo_ext, hi_ext))
    return (0.0, 0.0), tuple(sides), centre


@scene_builder
def drop_on_cylinder(*, wall_radius=0.5, concave=False, area=0.5, start="cap90", box_width=None, box_height=None,
                     sigma_12=D.SIGMA, sigma_1w=0.0, sigma_2w=0.0, dx=1 / 30, h_factor=D.H_FACTOR,
                     rho_drop=D.DENSITY, rho_ambient=D.DENSITY, eta_drop=D.VISCOSITY, eta_ambient=D.VISCOSITY,
                     contact_line=D.CONTACT_LINE, no_slip=D.NO_SLIP, kernel=D.KERNEL, dtype=D.DTYPE, dt=None,
                     dt_factor=D.DT_FACTOR, chi=None, chi_factor=D.CHI_FACTOR, sound_speed=None, delta=D.DELTA,
                     allow_unstable_dt=False):
    """A drop of phase 1 of area ``area`` on a fibre or inside a pipe of radius ``wall_radius``,
    relaxing to the lens of `theory.drop_on_circle` (the module docstring gives the layout).

    wall_radius  R_c, at least two kernel cutoffs (6h) so that the wall's particle rings close.
    concave      False: a fibre (the solid disc, the drop outside); True: a pipe (the solid outside
                 the circle, the drop and the ambient inside; area < π R_c² with room for both).
    area         the drop's area A; its lattice area (n_drop Δx²) is within a lattice perimeter.
    start        "cap90": the lens of area A meeting the wall at 90° (on a flat wall the spreading
                 drop's semicircle), a start away from equilibrium unless θ = 90°; "cap": the lens of
                 the Young angle, the equilibrium (a start at rest).
    box_width, box_height   the fibre's periodic box (whole numbers of dx), at least two kernel
                 cutoffs more than the fibre with its drop across; None: four cutoffs more. A pipe
                 has no box to choose (its fluid is the disc): both must be None.
    sigma_12, sigma_1w, sigma_2w   surface tensions, Young: cos θ = (σ²ʷ − σ¹ʷ)/σ¹² (θ in the drop).
    The other parameters are those of `sessile_drop` (square lattice only; the wall particles are
    rings following the circle, `geometry.wall_particles`).

    The lattice, cut by the circle, leaves fluid particles closer to it than Δx/2, whose summation
    density at t = 0 is off by up to ~20 %; the first steps relax it (`simulate`'s density check
    allows for the start's own error, `failures.Limits.density_bound`).

    ``info``: "area", "n_drop", "young_angle" (degrees), "theory" (`theory.drop_on_circle` of the
    lattice area), "start_theory" (the start's lens), "wall_centre", "wall_radius", "concave",
    "t_end", "start". Runs record contact_angle, contact_angles (against the circle's local
    normal), drop_height and wetted_length.
    """
    kw = dict(locals())
    builder = "drop_on_cylinder"
    young = drop_checks(builder, kw)
    require_positive(wall_radius=wall_radius, area=area)
    if not isinstance(concave, (bool, np.bool_)):
        raise TypeError(f"{builder}: concave must be True (a pipe) or False (a fibre), got {concave!r}")
    if start not in CYLINDER_STARTS:
        raise ValueError(f"{builder}: start must be one of {CYLINDER_STARTS}, got {start!r}")
    cutoff = 3.0 * h_factor * dx
    if wall_radius < 2.0 * cutoff:
        raise ValueError(f"{builder}: wall_radius={wall_radius} must be at least two kernel cutoffs (6h = "
                         f"{2 * cutoff:.4g})")
    if concave:
        if box_width is not None or box_height is not None:
            raise ValueError(f"{builder}: box_width and box_height must be None in a pipe (concave=True): the fluid "
                             f"is the disc inside the wall, got {box_width!r}, {box_height!r}")
        if not area < math.pi * wall_radius**2 - 4.0 * dx**2:
            raise ValueError(f"{builder}: area={area} must leave room for the ambient in the pipe: "
                             f"area < pi wall_radius^2 = {math.pi * wall_radius**2:.6g} (less a few particles)")
    if area < 4.0 * dx**2:
        raise ValueError(f"{builder}: area={area} must hold a few particles at dx={dx} (area >= 4 dx^2)")
    start_drop = theory.drop_on_circle(area, 90.0 if start == "cap90" else young, wall_radius, bool(concave))
    equilibrium = theory.drop_on_circle(area, young, wall_radius, bool(concave))

    if concave:
        n = math.ceil(wall_radius / dx - 1e-9)
        lo, hi, centre = (0.0, 0.0), (2 * n * dx, 2 * n * dx), (n * dx, n * dx)
        walls, periodic = ~geometry.Disc(centre, wall_radius), (False, False)
    else:
        outlines = [arc_outline((0.0, 0.0), start_drop), arc_outline((0.0, 0.0), equilibrium)]
        lo, hi, centre = _fibre_box(builder, outlines, wall_radius, dx, cutoff, box_width, box_height)
        walls, periodic = geometry.Disc(centre, wall_radius), (True, True)
    parts = particles_from_geometry(box=(lo, hi), dx=dx, periodic=periodic, walls=walls, h_factor=h_factor)
    drop = functools.partial(lens_region, centre=centre, drop=start_drop)
    n_drop = int(drop(parts.fluid).sum())
    lattice_area = n_drop * dx**2
    ref = theory.drop_on_circle(lattice_area, young, wall_radius, bool(concave))
    info = {"area": lattice_area, "n_drop": n_drop, "young_angle": young, "theory": ref, "start_theory": start_drop,
            "wall_centre": centre, "wall_radius": float(wall_radius), "concave": bool(concave), "t_end": 7.0,
            "start": start}
    return drop_scene(builder, kw, parts, walls, drop, length=min(ref["R"], float(wall_radius)),
                      info=info)
