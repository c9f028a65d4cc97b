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

import jax.numpy as jnp
import numpy as np

from ..geometry import Plane, Walls
from ..model import Domain
from .base import (check_lattice, hexagonal_mirror_line, hexagonal_rows, hexagonal_spacing, lattice,
                   wall_mirror_from_distance)

__all__ = ["wall_rows", "hexagonal_wall_rows", "cells", "Channel", "walled_channel"]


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


class Channel(NamedTuple):
    """The particles and geometry of a walled channel (`walled_channel`)."""

    fluid: np.ndarray  # [Nf, 2] fluid lattice
    walls: np.ndarray  # [Nw, 2] wall particles, bottom rows then top rows
    domain: Domain
    rows: int  # wall rows per wall, ceil(3h/dx) (hexagonal: `hexagonal_wall_rows`)
    lid_y: float  # the top wall's surface, ny·dx (hexagonal: ny·s)
    wall_mirror: np.ndarray  # [Nw, 2] 2 d_w n_w of each wall particle (`Particles.wall_mirror`)
    width: float  # the periodic width, nx·dx (hexagonal: nx·a)
    centre_x: float  # the lattice's vertical mirror line nearest width/2 (square: width/2), where drops are centred

    @property
    def surfaces(self) -> Walls:
        """The floor y = 0 and the lid y = lid_y as `geometry.Walls`."""
        return Walls((Plane((0.0, 0.0), (0.0, 1.0)), Plane((0.0, self.lid_y), (0.0, -1.0))))


def walled_channel(box_width: float, box_height: float, dx: float, h_factor: float,
                   lattice_name: str = "square") -> Channel:
    """Fluid lattice, wall particles (bottom and top), `Domain` and wall mirror offsets of a walled channel.

    The mirror offset of a wall particle is the vector to its image in the surface of its own wall,
    y = 0 below the fluid and y = lid_y above (`wall_mirror_from_distance` with the channel's solid,
    φ = max(−y, y − lid_y)).
    """
    check_lattice("walled_channel", lattice_name)
    if lattice_name == "hexagonal":
        return _hexagonal_channel(box_width, box_height, dx, h_factor)
    nx = cells("box_width", box_width, dx)
    ny = cells("box_height", box_height, dx)
    rows = wall_rows(h_factor)
    _check_size(box_width, box_height, nx * dx, ny, dx, h_factor)
    lid_y = ny * dx
    fluid = lattice((0.0, 0.0), (nx * dx, lid_y), dx)
    bottom = lattice((0.0, -rows * dx), (nx * dx, 0.0), dx)
    top = lattice((0.0, lid_y), (nx * dx, lid_y + rows * dx), dx)
    return _channel(fluid, np.concatenate([bottom, top]), nx * dx, lid_y, rows, rows * dx, h_factor * dx,
                    nx * dx / 2)


def _hexagonal_channel(box_width: float, box_height: float, dx: float, h_factor: float) -> Channel:
    a, s = hexagonal_spacing(dx)
    nx, ny = max(1, round(box_width / a)), max(1, round(box_height / s))
    rows = hexagonal_wall_rows(h_factor, dx)
    _check_size(box_width, box_height, nx * a, ny, dx, h_factor)
    fluid = hexagonal_rows(nx, range(ny), dx)
    walls = hexagonal_rows(nx, [*range(-rows, 0), *range(ny, ny + rows)], dx)
    return _channel(fluid, walls, nx * a, ny * s, rows, rows * s, h_factor * dx, hexagonal_mirror_line(nx * a / 2, dx))


def _check_size(box_width: float, box_height: float, width: float, ny: int, dx: float, h_factor: float):
    """The lattice's ``width`` (for the box_width asked for) and its ``ny`` rows (for box_height)."""
    if width <= (6.0 * h_factor + 1.0) * dx:  # minimum image: > two cutoffs plus the list skin
        raise ValueError(f"box_width={box_width} must exceed two kernel cutoffs plus dx "
                         f"(6 h + dx = {(6 * h_factor + 1) * dx:.4g})")
    if ny < 2:
        raise ValueError(f"box_height={box_height} must hold at least 2 rows of particles at dx={dx}, got {ny}")


def _channel(fluid, walls, width: float, lid_y: float, rows: int, depth: float, h: float, centre_x: float) -> Channel:
    """The `Channel` of ``fluid`` and ``walls`` (bottom then top, ``rows`` each, ``depth`` deep)."""
    margin = 3.0 * h
    domain = Domain((0.0, -depth - margin), (width, lid_y + depth + margin), (True, False))
    mirror = wall_mirror_from_distance(walls, lambda x: jnp.maximum(-x[1], x[1] - lid_y))
    return Channel(fluid, walls, domain, rows, lid_y, mirror, width, centre_x)
