"""Periodic two-phase drop scenes (no walls): the Laplace test and the square-drop relaxation."""
from __future__ import annotations

import math

import numpy as np

from ..model import Domain
from ..model import DTYPES
from .base import (assemble, check_kwargs, check_lattice, hexagonal_mirror_line, hexagonal_rows, hexagonal_spacing,
                   lattice, require_positive, require_range, sigma_matrix)

_COMMON = dict(dx=None, sigma=1.0, rho_drop=1.0, rho_ambient=1.0, eta_drop=0.1, eta_ambient=0.1,
               h_factor=1.0, dtype="float64", dt=None, dt_factor=1.0, chi=None, chi_factor=4.0,
               sound_speed=None, delta=0.01, allow_unstable_dt=False, lattice="square")


def _check_common(name: str, kw: dict):
    """The shared keywords, before any arithmetic uses them (errors name the keyword)."""
    require_positive(box=kw["box"], dx=kw["dx"], sigma=kw["sigma"], rho_drop=kw["rho_drop"],
                     rho_ambient=kw["rho_ambient"], eta_drop=kw["eta_drop"], eta_ambient=kw["eta_ambient"],
                     h_factor=kw["h_factor"], dt=kw["dt"], dt_factor=kw["dt_factor"],
                     sound_speed=kw["sound_speed"], delta=kw["delta"])
    require_range("chi", kw["chi"], lo=0.0)
    require_range("chi_factor", kw["chi_factor"], lo=0.0)
    if kw["dtype"] not in DTYPES:
        raise ValueError(f"{name}: dtype must be one of {DTYPES}, got {kw['dtype']!r}")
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


def _two_phase_box(name, kwargs, box, inside, dx, length, mirror_centre=False, **kw):
    """``inside(x, centre)``: the drop's particles, for the box's ``centre`` (its middle; with
    ``mirror_centre`` on the hexagonal lattice, x on the lattice's mirror line nearest the middle,
    `base.hexagonal_mirror_line`, so that a shape symmetric in x is cut symmetrically)."""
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
        name=name, kwargs=kwargs, position=x, phase=phase, is_wall=np.zeros(len(x), bool),
        domain=Domain((0.0, 0.0), size, (True, True)), dx=dx, h_factor=kw["h_factor"],
        rho0=[kw["rho_drop"], kw["rho_ambient"]], eta=[kw["eta_drop"], kw["eta_ambient"]],
        sigma=sigma_matrix(2, False, sigma_12=kw["sigma"]), gravity=(0.0, 0.0), length=length,
        delta=kw["delta"], chi_factor=kw["chi_factor"], chi=kw["chi"], sound_speed=kw["sound_speed"],
        dt=kw["dt"], dt_factor=kw["dt_factor"], dtype=kw["dtype"], allow_unstable_dt=kw["allow_unstable_dt"],
        info={"centre": tuple(float(c) for c in centre), "n_drop": int((phase == 0).sum())})


def periodic_drop(**kwargs):
    """A circular drop of phase 1 in phase 2, periodic square box (the Laplace test).

    radius=0.25, box=1.0, dx=1/40, sigma=1 (σ¹²), rho_drop=1, rho_ambient=1, eta_drop=0.1,
    eta_ambient=0.1, h_factor=1 (h/Δx), dtype="float64", dt=None (from the criteria),
    dt_factor=1, chi=None / chi_factor=4 (background pressure rule), sound_speed=None, delta=0.01,
    allow_unstable_dt=False (True: accept a dt above the stable time step ``info["dt_stable"]``),
    lattice="square" or "hexagonal" (`periodic_lattice`: the box then the nearest whole number of
    cells), kernel="quintic" or "wendland_c4" (`Model.kernel`).
    ``info["radius_discrete"]`` is the radius of a circle with the drop's lattice area.
    """
    allowed = dict(_COMMON, radius=0.25, box=1.0, dx=1 / 40)
    check_kwargs("periodic_drop", kwargs, allowed)
    kw = dict(allowed, **kwargs)
    _check_common("periodic_drop", kw)
    require_positive(radius=kw["radius"])
    radius, box = kw.pop("radius"), kw.pop("box")
    if radius >= box / 2 - 3 * kw["dx"]:
        raise ValueError(f"radius={radius} must be < box/2 - 3 dx = {box / 2 - 3 * kw['dx']} (the drop must not touch its images)")
    scene = _two_phase_box("periodic_drop", kwargs, box, lambda x, c: np.sum((x - c) ** 2, 1) < radius**2,
                           length=radius, **kw)
    scene.info["radius"] = radius
    scene.info["radius_discrete"] = math.sqrt(scene.info["n_drop"] * kw["dx"] ** 2 / math.pi)
    return scene


def square_drop(**kwargs):
    """A square patch of phase 1 (side ``side``) in phase 2 relaxing to a circle; periodic box.

    The classic spurious-current test. side=0.5, height=None (the patch's height; None: ``side``,
    a square — a rectangle is the mirrored sessile drop of `symmetric_reference`), box=1.0,
    dx=1/40, and the keywords of `periodic_drop`. The patch is the particles with
    |x − cₓ| < side/2 and |y − c_y| < height/2, centred on the box's middle (on the hexagonal
    lattice on the mirror line nearest it in x). The final circle has radius √(side·height/π).
    The length scale of the sound speed, χ and dt is half the shorter side.
    """
    return patch_drop(kwargs)


def patch_drop(kwargs: dict, length: float | None = None):
    """`square_drop` of the keywords ``kwargs``, with ``length`` (None: half the shorter side) the
    length scale of its sound speed, χ and dt (`symmetric_reference` gives the sessile drop's)."""
    allowed = dict(_COMMON, side=0.5, height=None, box=1.0, dx=1 / 40)
    check_kwargs("square_drop", kwargs, allowed)
    kw = dict(allowed, **kwargs)
    _check_common("square_drop", kw)
    if kw["height"] is None:
        kw["height"] = kw["side"]
    require_positive(side=kw["side"], height=kw["height"])
    side, height, box = kw.pop("side"), kw.pop("height"), kw.pop("box")
    for name, value in (("side", side), ("height", height)):
        if value >= box - 6 * kw["dx"]:
            raise ValueError(f"{name}={value} must be < box - 6 dx = {box - 6 * kw['dx']}")
    half = np.array([side, height]) / 2
    scene = _two_phase_box("square_drop", kwargs, box, lambda x, c: np.all(np.abs(x - c) < half, axis=1),
                           length=min(side, height) / 2 if length is None else length, mirror_centre=True, **kw)
    scene.info["radius"] = math.sqrt(side * height / math.pi)
    scene.info["radius_discrete"] = math.sqrt(scene.info["n_drop"] * kw["dx"] ** 2 / math.pi)
    return scene
