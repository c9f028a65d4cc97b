"""Drops on a wall: the paper's static drop and its gravity-spreading drop (docs/method.md §7,
§10), in the walled channel of `sphjax.scenes.channel`, and the free drop that is the
90° static drop's symmetric reference (Fig. 5).

Wall particles have phase P (= the number of fluid phases), ``is_wall`` True, zero velocity;
the σ matrix's wall row applies to both walls (the engine has no "neutral lid": the top wall
carries σ²ʷ against the ambient; a flat, uniform wall tension exerts no tangential force).
"""
from __future__ import annotations

import functools
import math

import numpy as np

from .. import theory
from ..model import CONTACT_LINE_TREATMENTS
from . import defaults as D
from .base import check_choice, check_dtype, check_lattice, parameters, require_positive, scene_builder
from .channel import Channel, walled_channel
from .custom import scene_from_particles
from .drops import SQUARE_DROP_DEFAULTS, patch_drop, periodic_drop

__all__ = ["sessile_drop", "spreading_drop", "symmetric_reference", "START_SHAPES"]

START_SHAPES = ("rectangle", "tall", "flat", "cap")
DROP_OBSERVABLES = ("contact_angle", "drop_height", "base_width")  # names in observables.SHAPE_OBSERVABLES a drop run records


def check_wall_tensions(builder: str, sigma_12: float, sigma_1w: float, sigma_2w: float) -> float:
    """Check the three surface tensions; return the Young angle in degrees (inside the drop)."""
    for name, value in (("sigma_12", sigma_12), ("sigma_1w", sigma_1w), ("sigma_2w", sigma_2w)):
        if isinstance(value, (str, bytes, bool, np.bool_)):
            raise TypeError(f"{builder}: {name} must be a number, got {value!r}")
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise TypeError(f"{builder}: {name} must be a number, got {value!r}") from None
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"{builder}: {name} must be a finite number >= 0, got {value}")
    if not sigma_12 > 0:
        raise ValueError(f"{builder}: sigma_12 must be > 0 (no contact angle without a 1-2 tension), got {sigma_12}")
    diff = sigma_2w - sigma_1w
    if abs(diff) > sigma_12:
        raise ValueError(
            f"{builder}: no equilibrium contact angle exists for sigma_1w={sigma_1w}, sigma_2w={sigma_2w}, "
            f"sigma_12={sigma_12}: Young's law needs |sigma_2w - sigma_1w| <= sigma_12 "
            f"(here {abs(diff):.6g} > {sigma_12}); the drop would wet or dewet completely")
    if abs(diff) == sigma_12:
        raise ValueError(
            f"{builder}: sigma_1w={sigma_1w}, sigma_2w={sigma_2w}, sigma_12={sigma_12} give a Young angle of "
            f"{'0' if diff > 0 else '180'} degrees (complete {'wetting' if diff > 0 else 'dewetting'}): "
            f"no equilibrium cap exists; need |sigma_2w - sigma_1w| < sigma_12")
    return theory.young_angle(sigma_12, sigma_1w, sigma_2w)


def _common_checks(builder: str, kw: dict):
    require_positive(dx=kw["dx"], h_factor=kw["h_factor"], rho_drop=kw["rho_drop"],
                     rho_ambient=kw["rho_ambient"], eta_drop=kw["eta_drop"], eta_ambient=kw["eta_ambient"],
                     delta=kw["delta"])
    check_dtype(kw["dtype"])
    check_lattice(builder, kw["lattice"])
    check_choice("contact_line", kw["contact_line"], CONTACT_LINE_TREATMENTS)
    return check_wall_tensions(builder, kw["sigma_12"], kw["sigma_1w"], kw["sigma_2w"])


def _assemble_drop(name: str, kw: dict, channel: Channel, drop, *, gravity, length: float, height: float,
                   info: dict):
    """The drop scene of the builder keywords ``kw``: the region ``drop`` (points -> bool) of
    phase 1 in ``channel`` (`custom.scene_from_particles`, the lower half of `scene_from_geometry`:
    the length scale depends on the drop's lattice area, so the channel's particles come first)."""
    return scene_from_particles(
        fluid=channel.fluid, wall=channel.walls, wall_weight=channel.wall_weight, domain=channel.domain,
        walls=channel.surfaces, phases=(drop,), dx=kw["dx"], h_factor=kw["h_factor"],
        sigma={"sigma_12": kw["sigma_12"], "sigma_1w": kw["sigma_1w"], "sigma_2w": kw["sigma_2w"]},
        density=[kw["rho_drop"], kw["rho_ambient"]], viscosity=[kw["eta_drop"], kw["eta_ambient"]],
        gravity=gravity, length=length, height=height, delta=kw["delta"], chi_factor=kw["chi_factor"], chi=kw["chi"],
        sound_speed=kw["sound_speed"], dt=kw["dt"], dt_factor=kw["dt_factor"], dtype=kw["dtype"],
        kernel=kw["kernel"], contact_line=kw["contact_line"], no_slip=kw["no_slip"],
        allow_unstable_dt=kw["allow_unstable_dt"], name=name, kwargs=kw, info=info, observables=DROP_OBSERVABLES)


# ----------------------------------------------------------------------------- sessile drop


def _rectangle_mask(fluid, dx: float, centre_x: float, width: float, height: float):
    """Drop particles of a ``width × height`` block standing on y = 0, centred on ``centre_x``.

    ``n_cols = round(width/dx)`` whole columns; the target number of particles is
    ``round(width·height/dx²)``: ``n // n_cols`` full rows and, if the height is not a whole
    number of spacings, the remaining particles centred in one more row (so that the "tall" and
    "flat" starts keep the rectangle's area exactly). Returns the mask; the block's centre is
    `_rectangle_centre`.
    """
    n_cols, col0 = _rectangle_columns(dx, centre_x, width)
    n_target = max(1, int(round(width * height / dx**2)))
    full, rest = divmod(n_target, n_cols)
    col = np.floor(fluid[:, 0] / dx).astype(int)
    row = np.floor(fluid[:, 1] / dx).astype(int)
    in_cols = (col >= col0) & (col < col0 + n_cols)
    mask = in_cols & (row < full)
    if rest:
        start = col0 + (n_cols - rest) // 2
        mask |= (row == full) & (col >= start) & (col < start + rest)
    return mask


def _rectangle_columns(dx: float, centre_x: float, width: float) -> tuple[int, int]:
    """(n_cols, col0): the `_rectangle_mask` block's whole columns and its first column's index."""
    n_cols = max(1, int(round(width / dx)))
    return n_cols, int(math.floor(centre_x / dx - n_cols / 2 + 0.5))


def _rectangle_centre(dx: float, centre_x: float, width: float) -> float:
    """The x of the `_rectangle_mask` block's middle, (col0 + n_cols/2) Δx."""
    n_cols, col0 = _rectangle_columns(dx, centre_x, width)
    return (col0 + n_cols / 2) * dx


def _block_mask(fluid, dx: float, centre_x: float, width: float, height: float):
    """`_rectangle_mask` on the hexagonal lattice: the particles with |x − centre_x| < width/2 and
    y < height, as symmetric as the rectangle when ``centre_x`` is a mirror line of the lattice
    (`Channel.centre_x`), which is then the block's centre."""
    return (np.abs(fluid[:, 0] - centre_x) < width / 2) & (fluid[:, 1] < height)


def _cap_mask(fluid, centre_x: float, cap: dict):
    """The fluid particles inside the circle of the circular cap ``cap`` (`theory.circular_cap`:
    radius R, centre −R cos θ above the wall) centred on ``centre_x`` (`Channel.centre_x`, a mirror
    line of the lattice)."""
    return (fluid[:, 0] - centre_x) ** 2 + (fluid[:, 1] - cap["centre_height"]) ** 2 < cap["R"] ** 2


@scene_builder
def sessile_drop(*, width=1.0, height=0.5, start="rectangle", box_width=2.0, box_height=1.0, sigma_12=D.SIGMA,
                 sigma_1w=0.0, sigma_2w=0.0, dx=1 / 30, h_factor=D.H_FACTOR, rho_drop=D.DENSITY,
                 rho_ambient=D.DENSITY, eta_drop=D.VISCOSITY, eta_ambient=D.VISCOSITY,
                 contact_line=D.CONTACT_LINE, no_slip=D.NO_SLIP, lattice=D.LATTICE, kernel=D.KERNEL,
                 dtype=D.DTYPE, dt=None, dt_factor=D.DT_FACTOR, chi=None, chi_factor=D.CHI_FACTOR,
                 sound_speed=None, delta=D.DELTA, allow_unstable_dt=False):
    """The paper's static case: a drop of phase 1 on a flat wall relaxing to a circular cap.

    width, height  the start rectangle, standing on the wall y = 0 in the middle of the box.
    start        "rectangle"; "tall" (width/2 × 2 height) or "flat" (2 width × height/2), the same
                 area, to approach the equilibrium angle from either side; or "cap", the
                 equilibrium cap of the Young angle with the rectangle's area (a start at rest).
    box_width    periodic width of the channel; box_height  the fluid's height, with a wall below
                 y = 0 and one above y = box_height (both a whole number of dx).
    sigma_12, sigma_1w, sigma_2w   surface tensions, Young: cos θ = (σ²ʷ − σ¹ʷ)/σ¹² (θ in the drop).
    dx, h_factor   particle spacing and h/dx (the walls have ceil(3 h_factor) rows).
    rho_drop, rho_ambient, eta_drop, eta_ambient   densities and dynamic viscosities.
    contact_line   the wall treatment (`sphjax.Model`): "smooth_image" (recommended), "image"
                 (the paper's image phase) or "original" (Hu & Adams 2006).
    no_slip      no-slip (True) or free-slip walls.
    lattice      "square" or "hexagonal" (fluid and walls on one hexagonal lattice, rows parallel
                 to the wall; the box is then the nearest whole number of columns and rows).
    kernel       "quintic" or "wendland_c4" (`sphjax.kernels`).
    dtype        "float64" (needs jax_enable_x64) or "float32".
    dt, dt_factor, allow_unstable_dt   the time step (None: dt_factor × the stable one).
    chi, chi_factor, sound_speed, delta   background pressure and sound speed (None: the rules
                 of `sphjax.scales`, for the density variation delta and the cap radius).

    ``info``: "area", "n_drop", "young_angle" (degrees), "theory" (`theory.circular_cap`),
    "centre_x", "t_end", "wall_rows", "start", "start_size". Runs record contact_angle,
    drop_height and base_width. The options compared: docs/options.md, experiments/README.md.
    """
    kw = dict(locals())
    young = _common_checks("sessile_drop", kw)
    require_positive(width=kw["width"], height=kw["height"], box_width=kw["box_width"], box_height=kw["box_height"])
    start = kw["start"]
    if start not in START_SHAPES:
        raise ValueError(f"sessile_drop: start must be one of {START_SHAPES}, got {start!r}")
    dx, width, height = kw["dx"], kw["width"], kw["height"]
    if start == "cap":
        cap0 = theory.circular_cap(width * height, young)
        w, hgt = cap0["max_width"], cap0["height"]
    else:
        w, hgt = {"rectangle": (width, height), "tall": (width / 2, 2 * height), "flat": (2 * width, height / 2)}[start]
    box_width, box_height = kw["box_width"], kw["box_height"]
    cutoff = 3.0 * kw["h_factor"] * dx
    if w > box_width - 2 * cutoff:
        raise ValueError(f"sessile_drop: the {start} start is {w:.4g} wide; box_width={box_width} must exceed it "
                         f"by two kernel cutoffs ({2 * cutoff:.4g})")
    if hgt > box_height - cutoff:
        raise ValueError(f"sessile_drop: the {start} start is {hgt:.4g} high; box_height={box_height} must exceed "
                         f"it by a kernel cutoff ({cutoff:.4g})")
    if w < dx or hgt < dx:
        raise ValueError(f"sessile_drop: the {start} start ({w:.4g} × {hgt:.4g}) must be at least dx={dx} in each direction")

    channel = walled_channel(box_width, box_height, dx, kw["h_factor"], kw["lattice"])
    centre_x = channel.centre_x
    if start == "cap":
        drop = functools.partial(_cap_mask, centre_x=centre_x, cap=cap0)
    elif kw["lattice"] == "square":
        drop = functools.partial(_rectangle_mask, dx=dx, centre_x=centre_x, width=w, height=hgt)
        centre_x = _rectangle_centre(dx, centre_x, w)
    else:
        drop = functools.partial(_block_mask, dx=dx, centre_x=centre_x, width=w, height=hgt)
    n_drop = int(drop(channel.fluid).sum())
    area = n_drop * dx**2
    cap = theory.circular_cap(area, young)
    if cap["max_width"] > box_width - 2 * cutoff or cap["height"] > box_height - cutoff:
        raise ValueError(f"sessile_drop: the equilibrium cap ({cap['max_width']:.4g} wide, {cap['height']:.4g} high "
                         f"at θ = {young:.4g}°) does not fit box_width={box_width}, box_height={box_height} "
                         f"with a kernel cutoff to spare")
    info = {"area": area, "n_drop": n_drop, "young_angle": young, "theory": cap, "centre_x": centre_x, "t_end": 7.0,
            "wall_rows": channel.rows, "start": start, "start_size": (w, hgt)}
    return _assemble_drop("sessile_drop", kw, channel, drop, gravity=(0.0, 0.0), length=cap["R"], height=0.0,
                          info=info)


# the sessile drop's keywords that its symmetric reference shares (sigma_12 becomes periodic_drop's sigma)
_SHARED_WITH_FREE_DROP = ("dx", "rho_drop", "rho_ambient", "eta_drop", "eta_ambient", "h_factor", "dtype", "dt",
                          "dt_factor", "chi", "chi_factor", "sound_speed", "delta", "allow_unstable_dt", "kernel",
                          "lattice")


def symmetric_reference(sessile, box=2.0, start="circle"):
    """The free drop whose half is a 90° sessile drop with a symmetry plane for its wall (Fig. 5).

    start="circle": a circle of twice the sessile drop's area, A_free = 2 A (radius √(2A/π), the
    90° cap's radius), the drop at its equilibrium from t = 0 (`periodic_drop`).
    start="mirror": the sessile drop's own start with its mirror image in the wall, the paper's
    reference ("one symmetry at the drop center"): the rectangle w × h becomes a w × 2h patch
    (`square_drop(side=w, height=2h)`; a "cap" start, mirrored, is the circle). It goes through
    the same relaxation as the sessile drop.
    Either sits in a periodic ``box`` × ``box`` square with the sessile scene's σ¹², densities,
    viscosities, h/Δx, Δx, lattice, kernel, time-step and background-pressure keywords (given or
    default), and the cap's radius as length scale, so that both have the same sound speed, χ and dt.
    Compare half its kinetic energy with the sessile drop's. Only defined at 90° (σ¹ʷ = σ²ʷ): at
    any other angle a symmetry plane is not the wall.
    """
    if sessile.info.get("name") != "sessile_drop":
        raise ValueError(f"symmetric_reference: sessile must be a sessile_drop scene, got {sessile.info.get('name')!r}")
    if start not in ("circle", "mirror"):
        raise ValueError(f"symmetric_reference: start must be 'circle' or 'mirror', got {start!r}")
    young = sessile.info["young_angle"]
    if abs(young - 90.0) > 1e-9:
        raise ValueError(f"symmetric_reference: defined only for a 90° sessile drop (sigma_1w == sigma_2w); "
                         f"this one's Young angle is {young:.4g}°")
    given = {**parameters(sessile_drop), **sessile.info["kwargs"]}  # a file's scene may list only what was given
    shared = {k: given[k] for k in _SHARED_WITH_FREE_DROP}
    radius = math.sqrt(2.0 * sessile.info["area"] / math.pi)
    if start == "circle" or sessile.info["start"] == "cap":
        scene = periodic_drop(radius=radius, box=box, sigma=given["sigma_12"], **shared)
    else:
        width, height = sessile.info["start_size"]
        scene = patch_drop(dict(SQUARE_DROP_DEFAULTS, side=width, height=2.0 * height, box=box, sigma=given["sigma_12"],
                                **shared), length=radius)
    scene.info["reference_of"] = "sessile_drop"
    return scene


# ----------------------------------------------------------------------------- spreading drop


@scene_builder
def spreading_drop(*, radius=1.0, eotvos=1.0, box_width=8.0, box_height=2.0, sigma_12=D.SIGMA, sigma_1w=1.0,
                   sigma_2w=1.0, dx=1 / 30, h_factor=D.H_FACTOR, rho_drop=D.DENSITY, rho_ambient=0.1,
                   eta_drop=D.VISCOSITY, eta_ambient=D.VISCOSITY, contact_line=D.CONTACT_LINE, no_slip=D.NO_SLIP,
                   lattice=D.LATTICE, kernel=D.KERNEL, dtype=D.DTYPE, dt=None, dt_factor=D.DT_FACTOR, chi=None,
                   chi_factor=D.CHI_FACTOR, sound_speed=None, delta=D.DELTA, allow_unstable_dt=False):
    """The paper's gravity case: a semicircle of phase 1 on a wall flattening under gravity.

    radius       R0 of the start semicircle, centred on the wall y = 0 in the middle of the box.
    eotvos       Eo = Δρ g R0²/σ¹², Δρ = rho_drop − rho_ambient: gravity is (0, −g) with
                 g = Eo σ¹²/(Δρ R0²); Eo = 0: no gravity. (The paper writes ρ_L; with a dense
                 ambient the buoyancy-corrected Δρ is the density of the exact solution.)
    box_width, box_height   the channel (periodic in x, walls below y = 0 and above box_height).
    rho_drop, rho_ambient   rho_drop > rho_ambient when eotvos > 0.
    sigma_12, sigma_1w, sigma_2w   surface tensions (the paper's σ¹ʷ = σ²ʷ: θ = 90°).
    The other parameters are those of `sessile_drop`; the hydrostatic rules of the sound speed
    and χ use the height box_height.

    ``info``: "area", "n_drop", "radius", "radius_discrete" (√(2 area/π)), "eotvos", "g",
    "young_angle", "centre_x", "t_end", "wall_rows", "theory" (`theory.sessile_drop_2d` for
    Eo > 0, the circular cap for Eo = 0) and "e0" (the paper's eq. 10 height). Runs record
    contact_angle, drop_height and base_width. Check that the height has settled: heavy drops
    need longer than ``info["t_end"]`` (experiments/README.md, "Fig. 7").
    """
    kw = dict(locals())
    young = _common_checks("spreading_drop", kw)
    radius, eotvos = kw["radius"], kw["eotvos"]
    box_width, box_height, dx = kw["box_width"], kw["box_height"], kw["dx"]
    require_positive(radius=radius, box_width=box_width, box_height=box_height)
    if not (math.isfinite(eotvos) and eotvos >= 0):
        raise ValueError(f"spreading_drop: eotvos must be a finite number >= 0, got {eotvos}")
    delta_rho = kw["rho_drop"] - kw["rho_ambient"]
    if eotvos > 0 and not delta_rho > 0:
        raise ValueError(f"spreading_drop: eotvos={eotvos} > 0 needs rho_drop > rho_ambient (a drop heavier than "
                         f"its ambient), got rho_drop={kw['rho_drop']}, rho_ambient={kw['rho_ambient']}")
    cutoff = 3.0 * kw["h_factor"] * dx
    if radius < 3 * dx:
        raise ValueError(f"spreading_drop: radius={radius} must be at least 3 dx = {3 * dx:.4g}")
    if 2 * radius > box_width - 2 * cutoff or radius > box_height - cutoff:
        raise ValueError(f"spreading_drop: the semicircle of radius={radius} must fit box_width={box_width} "
                         f"(2 R0 + two cutoffs) and box_height={box_height} (R0 + a cutoff)")
    g = eotvos * kw["sigma_12"] / (delta_rho * radius**2) if eotvos > 0 else 0.0

    channel = walled_channel(box_width, box_height, dx, kw["h_factor"], kw["lattice"])
    centre_x = channel.centre_x
    drop = functools.partial(_cap_mask, centre_x=centre_x, cap={"centre_height": 0.0, "R": radius})
    n_drop = int(drop(channel.fluid).sum())
    area = n_drop * dx**2
    if eotvos > 0:
        ref = theory.sessile_drop_2d(eotvos, young, radius)
    else:
        cap = theory.circular_cap(math.pi * radius**2 / 2, young)
        ref = {"height": cap["height"], "half_width": cap["half_width"], "apex_curvature": 1.0 / cap["R"],
               "area": math.pi * radius**2 / 2}
    info = {"area": area, "n_drop": n_drop, "radius": radius,
            "radius_discrete": math.sqrt(2 * area / math.pi), "eotvos": eotvos, "g": g,
            "young_angle": young, "theory": ref, "e0": theory.cap_height_small_eotvos(radius, young),
            "centre_x": centre_x, "t_end": 10.0, "wall_rows": channel.rows}
    return _assemble_drop("spreading_drop", kw, channel, drop, gravity=(0.0, -g), length=radius,
                          height=box_height, info=info)
