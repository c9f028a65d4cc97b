"""The walled channel all wall scenes stand in (docs/method.md §6).

A fluid region ``0 <= x < box_width`` (periodic in x), ``0 <= y < box_height`` on the lattice of
spacing ``dx`` (points at cell centres), a bottom wall whose surface is ``y = 0`` (wall rows at
``y = -dx/2, -3dx/2, ...``) and a top wall whose surface is ``y = box_height`` (rows at
``box_height + dx/2, ...``). Each wall has ``ceil(3h/dx)`` rows (h = h_factor·dx), so a fluid
particle at the wall has full kernel support. The `Domain` is periodic in x on ``[0, box_width)``
and non-periodic in y, with a margin of 3h beyond the outermost wall rows (so that jax-md's cell
list does not crowd the walls together).

``lattice="hexagonal"`` puts fluid and walls on one hexagonal lattice instead (`base.hexagonal_rows`,
rows parallel to the walls, Δx² per particle): the box becomes a whole number of columns a and of
rows s, the nearest to ``box_width`` × ``box_height`` (`Channel.width`, ``lid_y``).
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..geometry import Plane, Shape
from ..model import Domain
from .base import check_lattice, hexagonal_mirror_line, hexagonal_rows, hexagonal_spacing
from .custom import particles_from_geometry

__all__ = ["wall_rows", "hexagonal_wall_rows", "cells", "channel_walls", "Channel", "walled_channel"]


def wall_rows(h_factor: float) -> int:
    """Number of wall rows that cover the kernel cutoff 3h: ceil(3 h/dx) = ceil(3 h_factor)."""
    return int(math.ceil(3.0 * h_factor - 1e-9))


def hexagonal_wall_rows(h_factor: float, dx: float) -> int:
    """Wall rows of the hexagonal channel, s apart and the first s/2 below the surface: ceil(3h/s − ½),
    the fewest that give the first fluid row (s/2 above the surface, reaching 3h − s/2 below it)
    its full support. The wall is then less than 3h thick (by up to s)."""
    _, s = hexagonal_spacing(dx)
    return int(math.ceil(3.0 * h_factor * dx / s - 0.5 - 1e-9))


def cells(name: str, length: float, dx: float) -> int:
    """``length/dx`` as an integer; ValueError if the length is not a whole number of spacings."""
    n = length / dx
    if abs(n - round(n)) > 1e-6 * max(1.0, n):
        raise ValueError(f"{name}={length} must be a whole number of particle spacings dx={dx} "
                         f"(got {name}/dx = {n:.6g})")
    return int(round(n))


def channel_walls(lid_y: float) -> Shape:
    """The channel's solid: the floor below y = 0 and the lid above y = lid_y, a union of two planes."""
    return Plane((0.0, 0.0), (0.0, 1.0)) | Plane((0.0, lid_y), (0.0, -1.0))


class Channel(NamedTuple):
    """The particles and geometry of a walled channel (`walled_channel`)."""

    fluid: np.ndarray  # [Nf, 2] fluid lattice
    walls: np.ndarray  # [Nw, 2] wall particles, bottom rows then top rows
    wall_weight: np.ndarray  # [Nw] V_w/Δx² (ones: the walls are on the fluid's lattice)
    domain: Domain
    rows: int  # wall rows per wall, ceil(3h/dx) (hexagonal: `hexagonal_wall_rows`)
    lid_y: float  # the top wall's surface, ny·dx (hexagonal: ny·s)
    width: float  # the periodic width, nx·dx (hexagonal: nx·a)
    centre_x: float  # the lattice's vertical mirror line nearest width/2 (square: width/2), where drops are centred
    surfaces: Shape  # the solid, `channel_walls(lid_y)`


def walled_channel(box_width: float, box_height: float, dx: float, h_factor: float,
                   lattice_name: str = "square") -> Channel:
    """Fluid lattice, wall particles (bottom and top), `Domain` and solid of a walled channel.

    Square lattice: `custom.particles_from_geometry` of the box [0, nx·dx) × [0, ny·dx), periodic
    in x, and the solid `channel_walls` (the walls are then the lattice rows of the two slabs,
    floor then lid, as `geometry.wall_particles` lays out an axis-aligned plane). Hexagonal
    lattice: the fluid is not the square lattice, so the fluid and wall rows are laid out here
    (`base.hexagonal_rows`) and a scene is made of them by `custom.scene_from_particles`.
    """
    check_lattice("walled_channel", lattice_name)
    if lattice_name == "hexagonal":
        return _hexagonal_channel(box_width, box_height, dx, h_factor)
    nx = cells("box_width", box_width, dx)
    ny = cells("box_height", box_height, dx)
    _check_size(box_width, box_height, nx * dx, ny, dx, h_factor)
    lid_y = ny * dx
    surfaces = channel_walls(lid_y)
    parts = particles_from_geometry(box=((0.0, 0.0), (nx * dx, lid_y)), dx=dx, periodic=(True, False),
                                    walls=surfaces, h_factor=h_factor)
    return Channel(parts.fluid, parts.wall, parts.wall_weight, parts.domain, wall_rows(h_factor), lid_y, nx * dx,
                   nx * dx / 2, surfaces)


def _hexagonal_channel(box_width: float, box_height: float, dx: float, h_factor: float) -> Channel:
    """The hexagonal channel: ``rows`` wall rows s apart below y = 0 and above ny·s, the `Domain`
    reaching 3h beyond them (as `custom.particles_from_geometry`'s)."""
    a, s = hexagonal_spacing(dx)
    nx, ny = max(1, round(box_width / a)), max(1, round(box_height / s))
    rows = hexagonal_wall_rows(h_factor, dx)
    _check_size(box_width, box_height, nx * a, ny, dx, h_factor)
    fluid = hexagonal_rows(nx, range(ny), dx)
    walls = hexagonal_rows(nx, [*range(-rows, 0), *range(ny, ny + rows)], dx)
    width, lid_y, depth, margin = nx * a, ny * s, rows * s, 3.0 * (h_factor * dx)
    domain = Domain((0.0, -depth - margin), (width, lid_y + depth + margin), (True, False))
    return Channel(fluid, walls, np.ones(len(walls)), domain, rows, lid_y, width,
                   hexagonal_mirror_line(width / 2, dx), channel_walls(lid_y))


def _check_size(box_width: float, box_height: float, width: float, ny: int, dx: float, h_factor: float):
    """The lattice's ``width`` (for the box_width asked for) and its ``ny`` rows (for box_height)."""
    if width <= (6.0 * h_factor + 1.0) * dx:  # minimum image: > two cutoffs plus the list skin
        raise ValueError(f"box_width={box_width} must exceed two kernel cutoffs plus dx "
                         f"(6 h + dx = {(6 * h_factor + 1) * dx:.4g})")
    if ny < 2:
        raise ValueError(f"box_height={box_height} must hold at least 2 rows of particles at dx={dx}, got {ny}")
