"""Periodic two-phase drop scenes (no walls): the Laplace test and the square-drop relaxation."""
from __future__ import annotations

import math

import numpy as np

from ..geometry import lattice
from ..model import Domain
from . import defaults as D
from .base import (assemble, check_dtype, check_lattice, hexagonal_mirror_line, hexagonal_rows, hexagonal_spacing,
                   parameters, require_positive, require_range, scene_builder, sigma_matrix)


def _check_common(name: str, kw: dict):
    """The shared keywords, before any arithmetic uses them (errors name the keyword)."""
    require_positive(box=kw["box"], dx=kw["dx"], sigma=kw["sigma"], rho_drop=kw["rho_drop"],
                     rho_ambient=kw["rho_ambient"], eta_drop=kw["eta_drop"], eta_ambient=kw["eta_ambient"],
                     h_factor=kw["h_factor"], dt=kw["dt"], dt_factor=kw["dt_factor"],
                     sound_speed=kw["sound_speed"], delta=kw["delta"])
    require_range("chi", kw["chi"], lo=0.0)
    require_range("chi_factor", kw["chi_factor"], lo=0.0)
    check_dtype(kw["dtype"])
    check_lattice(name, kw["lattice"])


def periodic_lattice(box: float, dx: float, lattice_name: str):
    """Positions and the ``(width, height)`` of a periodic square box of side ``box`` on the
    square lattice, or on the hexagonal one (`base.hexagonal_rows`) of the nearest whole number of
    columns and of an even number of rows (so that it is periodic in both axes)."""
    if lattice_name == "square":
        return lattice((0.0, 0.0), (box, box), dx), (box, box)
    a, s = hexagonal_spacing(dx)
    columns, rows = round(box / a), 2 * round(box / (2 * s))
    return hexagonal_rows(columns, range(rows), dx), (columns * a, rows * s)


def _two_phase_box(name, kw: dict, inside, length, mirror_centre=False):
    """The scene of the builder keywords ``kw`` with the drop ``inside(x, centre)`` (its
    particles, for the box's ``centre``: its middle; with ``mirror_centre`` on the hexagonal
    lattice, x on the lattice's mirror line nearest the middle, `base.hexagonal_mirror_line`, so
    that a shape symmetric in x is cut symmetrically)."""
    box, dx = kw["box"], kw["dx"]
    if box / dx < 8:
        raise ValueError(f"dx={dx} is too coarse for box={box}: need box/dx >= 8")
    x, size = periodic_lattice(box, dx, kw["lattice"])
    centre = np.asarray(size) / 2
    if mirror_centre and kw["lattice"] == "hexagonal":
        centre[0] = hexagonal_mirror_line(centre[0], dx)
    phase = np.where(inside(x, centre), 0, 1)
    if not (phase == 0).any():
        raise ValueError(f"{name}: the drop contains no particle at dx={dx}; use a larger drop or smaller dx")
    return assemble(
        name=name, kwargs=kw, position=x, phase=phase, is_wall=np.zeros(len(x), bool),
        domain=Domain((0.0, 0.0), size, (True, True)), dx=dx, h_factor=kw["h_factor"],
        rho0=[kw["rho_drop"], kw["rho_ambient"]], eta=[kw["eta_drop"], kw["eta_ambient"]],
        sigma=sigma_matrix(2, False, sigma_12=kw["sigma"]), gravity=(0.0, 0.0), length=length,
        delta=kw["delta"], chi_factor=kw["chi_factor"], chi=kw["chi"], sound_speed=kw["sound_speed"],
        dt=kw["dt"], dt_factor=kw["dt_factor"], dtype=kw["dtype"], kernel=kw["kernel"],
        allow_unstable_dt=kw["allow_unstable_dt"], info={"centre": tuple(float(c) for c in centre), "n_drop": int((phase == 0).sum())})


@scene_builder
def periodic_drop(*, radius=0.25, box=1.0, dx=1 / 40, sigma=D.SIGMA, rho_drop=D.DENSITY, rho_ambient=D.DENSITY,
                  eta_drop=D.VISCOSITY, eta_ambient=D.VISCOSITY, h_factor=D.H_FACTOR, lattice=D.LATTICE,
                  kernel=D.KERNEL, dtype=D.DTYPE, dt=None, dt_factor=D.DT_FACTOR, chi=None,
                  chi_factor=D.CHI_FACTOR, sound_speed=None, delta=D.DELTA, allow_unstable_dt=False):
    """A circular drop of phase 1 in phase 2 in a periodic square box (the Laplace test).

    radius       the drop's radius; box  the box's side (a whole number of dx on the square lattice).
    dx           particle spacing; h_factor  h/dx (kernel support 3h).
    sigma        σ¹², the surface tension between drop and ambient.
    rho_drop, rho_ambient, eta_drop, eta_ambient   densities and dynamic viscosities.
    lattice      "square" or "hexagonal" (`periodic_lattice`: the box is then the nearest whole
                 number of cells); kernel  "quintic" or "wendland_c4" (`sphjax.kernels`).
    dtype        "float64" (needs jax_enable_x64) or "float32".
    dt           the time step (None: dt_factor times the stable one, `integrate.time_step_limits`);
                 allow_unstable_dt=True accepts a dt above the stable one.
    chi          background pressure χ (None: the rule of `sphjax.scales` with chi_factor).
    sound_speed  c (None: the rule of `sphjax.scales` for the density variation delta).

    ``info["radius_discrete"]`` is the radius of a circle with the drop's lattice area.
    """
    kw = dict(locals())
    _check_common("periodic_drop", kw)
    require_positive(radius=radius)
    if radius >= box / 2 - 3 * dx:
        raise ValueError(f"radius={radius} must be < box/2 - 3 dx = {box / 2 - 3 * dx} (the drop must not touch its images)")
    scene = _two_phase_box("periodic_drop", kw, lambda x, c: np.sum((x - c) ** 2, 1) < radius**2, length=radius)
    scene.info["radius"] = radius
    scene.info["radius_discrete"] = math.sqrt(scene.info["n_drop"] * dx**2 / math.pi)
    return scene


@scene_builder
def square_drop(*, side=0.5, height=None, box=1.0, dx=1 / 40, sigma=D.SIGMA, rho_drop=D.DENSITY,
                rho_ambient=D.DENSITY, eta_drop=D.VISCOSITY, eta_ambient=D.VISCOSITY, h_factor=D.H_FACTOR,
                lattice=D.LATTICE, kernel=D.KERNEL, dtype=D.DTYPE, dt=None, dt_factor=D.DT_FACTOR, chi=None,
                chi_factor=D.CHI_FACTOR, sound_speed=None, delta=D.DELTA, allow_unstable_dt=False):
    """A rectangular patch of phase 1 in phase 2 relaxing to a circle; periodic box (the
    spurious-current test).

    side, height  the patch's width and height (height None: ``side``, a square). The patch is
                  the particles with |x − cₓ| < side/2 and |y − c_y| < height/2 about the box's
                  middle (on the hexagonal lattice, the mirror line nearest it in x); the final
                  circle has radius √(side·height/π).
    The other parameters are those of `periodic_drop`. The length scale of the sound speed, χ
    and dt is half the shorter side.
    """
    return patch_drop(dict(locals()))


def patch_drop(kw: dict, length: float | None = None):
    """`square_drop` of its full keyword set ``kw``, with ``length`` (None: half the shorter side)
    the length scale of its sound speed, χ and dt (`symmetric_reference` gives the sessile drop's)."""
    kw = dict(kw)
    _check_common("square_drop", kw)
    if kw["height"] is None:
        kw["height"] = kw["side"]
    side, height, box = kw["side"], kw["height"], kw["box"]
    require_positive(side=side, height=height)
    for name, value in (("side", side), ("height", height)):
        if value >= box - 6 * kw["dx"]:
            raise ValueError(f"{name}={value} must be < box - 6 dx = {box - 6 * kw['dx']}")
    half = np.array([side, height]) / 2
    scene = _two_phase_box("square_drop", kw, lambda x, c: np.all(np.abs(x - c) < half, axis=1),
                           length=min(side, height) / 2 if length is None else length, mirror_centre=True)
    scene.info["radius"] = math.sqrt(side * height / math.pi)
    scene.info["radius_discrete"] = math.sqrt(scene.info["n_drop"] * kw["dx"] ** 2 / math.pi)
    return scene


SQUARE_DROP_DEFAULTS = parameters(square_drop)
