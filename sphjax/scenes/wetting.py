"""Drops on a wall: the paper's static drop and its gravity-spreading drop (METHOD.md §7,
§10.2–10.4), in the walled channel of `sphjax.scenes.channel`, and the free drop that is the
90° static drop's symmetric reference (Fig. 5).

Wall particles have phase P (= the number of fluid phases), ``is_wall`` True, zero velocity;
the σ matrix's wall row applies to both walls (the engine has no "neutral lid": the top wall
carries σ²ʷ against the ambient; a flat, uniform wall tension exerts no tangential force).
"""
from __future__ import annotations

import math

import numpy as np

from .. import theory
from .base import UNIVERSAL_KWARGS, assemble, check_kwargs, check_lattice, require_positive, sigma_matrix
from .channel import Channel, walled_channel
from .drops import patch_drop, periodic_drop

__all__ = ["sessile_drop", "spreading_drop", "symmetric_reference", "START_SHAPES"]

START_SHAPES = ("rectangle", "tall", "flat", "cap")

# Keywords shared by the two drop builders (values are the sessile-drop defaults).
_DROP_COMMON = dict(sigma_12=1.0, sigma_1w=0.0, sigma_2w=0.0, dx=1 / 30, h_factor=1.0,
                    rho_drop=1.0, rho_ambient=1.0, eta_drop=0.1, eta_ambient=0.1,
                    contact_line="smooth_image", wall_stress="S", wall_pressure="traction",
                    wall_average="shepard", no_slip=True, dtype="float64", dt=None, dt_factor=1.0,
                    chi=None, chi_factor=4.0, sound_speed=None, delta=0.01, lattice="square")


def _validate_sigmas(builder: str, sigma_12: float, sigma_1w: float, sigma_2w: float) -> float:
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
    check_lattice(builder, kw["lattice"])
    return _validate_sigmas(builder, kw["sigma_12"], kw["sigma_1w"], kw["sigma_2w"])


def _assemble_drop(name: str, kwargs: dict, kw: dict, channel: Channel, in_drop, *, gravity,
                   length: float, height: float, info: dict):
    position = np.concatenate([channel.fluid, channel.walls])
    n_f = len(channel.fluid)
    phase = np.concatenate([np.where(in_drop, 0, 1), np.full(len(channel.walls), 2)])
    is_wall = np.arange(len(position)) >= n_f
    sigma = sigma_matrix(2, True, sigma_12=kw["sigma_12"], sigma_1w=kw["sigma_1w"], sigma_2w=kw["sigma_2w"])
    return assemble(
        name=name, kwargs=kwargs, position=position, phase=phase, is_wall=is_wall, domain=channel.domain,
        dx=kw["dx"], h_factor=kw["h_factor"], rho0=[kw["rho_drop"], kw["rho_ambient"]],
        eta=[kw["eta_drop"], kw["eta_ambient"]], sigma=sigma, gravity=gravity, length=length,
        height=height, delta=kw["delta"], chi_factor=kw["chi_factor"], chi=kw["chi"],
        sound_speed=kw["sound_speed"], dt=kw["dt"], dt_factor=kw["dt_factor"], dtype=kw["dtype"],
        contact_line=kw["contact_line"], wall_stress=kw["wall_stress"], wall_pressure=kw["wall_pressure"],
        wall_average=kw["wall_average"], wall_mirror=channel.wall_mirror, walls=channel.surfaces,
        no_slip=kw["no_slip"], info=info)


def _shape_observables() -> dict:
    from .. import drop_shape
    return {"contact_angle": drop_shape.contact_angle, "drop_height": drop_shape.drop_height,
            "base_width": drop_shape.base_width}


# ----------------------------------------------------------------------------- sessile drop


def _rectangle_mask(fluid, dx: float, centre_x: float, width: float, height: float):
    """Drop particles of a ``width × height`` block standing on y = 0, centred on ``centre_x``.

    ``n_cols = round(width/dx)`` whole columns; the target number of particles is
    ``round(width·height/dx²)``: ``n // n_cols`` full rows and, if the height is not a whole
    number of spacings, the remaining particles centred in one more row (so that the "tall" and
    "flat" starts keep the rectangle's area exactly). Returns (mask, actual centre x).
    """
    n_cols = max(1, int(round(width / dx)))
    n_target = max(1, int(round(width * height / dx**2)))
    full, rest = divmod(n_target, n_cols)
    col0 = int(math.floor(centre_x / dx - n_cols / 2 + 0.5))
    col = np.floor(fluid[:, 0] / dx).astype(int)
    row = np.floor(fluid[:, 1] / dx).astype(int)
    in_cols = (col >= col0) & (col < col0 + n_cols)
    mask = in_cols & (row < full)
    if rest:
        start = col0 + (n_cols - rest) // 2
        mask |= (row == full) & (col >= start) & (col < start + rest)
    return mask, (col0 + n_cols / 2) * dx


def _block_mask(fluid, dx: float, centre_x: float, width: float, height: float):
    """`_rectangle_mask` on the hexagonal lattice: the particles with |x − centre_x| < width/2 and
    y < height, as symmetric as the rectangle when ``centre_x`` is a mirror line of the lattice
    (`Channel.centre_x`). Returns (mask, centre_x)."""
    return (np.abs(fluid[:, 0] - centre_x) < width / 2) & (fluid[:, 1] < height), centre_x


def _cap_mask(fluid, centre_x: float, cap: dict):
    """The fluid particles inside the circle of the circular cap ``cap`` (`theory.circular_cap`:
    radius R, centre −R cos θ above the wall) centred on ``centre_x`` (`Channel.centre_x`, a mirror
    line of the lattice)."""
    return (fluid[:, 0] - centre_x) ** 2 + (fluid[:, 1] - cap["centre_height"]) ** 2 < cap["R"] ** 2


def sessile_drop(**kwargs):
    """The paper's static case: a rectangle of phase 1 on a flat wall relaxing to a circular cap.

    Keywords (defaults):
      width=1.0, height=0.5   the rectangle (450 particles at dx = 1/30);
      start="rectangle"       or "tall" (width/2 × 2·height) or "flat" (2·width × height/2):
                              same area, used to approach the equilibrium angle from both sides
                              (a height that is not a whole number of rows gets a partial,
                              centred top row so that the particle count stays the same);
                              or "cap": the equilibrium circular cap of the Young angle with the
                              rectangle's area (`_cap_mask`), a start at rest in its final shape,
                              so that whatever moves is driven by the method, not by the relaxation;
      box_width=2.0           periodic width of the channel (a whole number of dx);
      box_height=1.0          fluid region 0 <= y < box_height (a whole number of dx), top wall above.
                              The smallest box that holds the rectangle start and the caps of
                              60°–120°: at 90° the 3 × 1.5 box gives the same angle to 0.05° at
                              twice the cost. A wetting cap is 1.56 wide at 60° and creeps on
                              longer; the experiments use box_width=3.0, box_height=1.5, which the
                              tall and flat starts also need;
      sigma_12=1.0, sigma_1w=0.0, sigma_2w=0.0   surface tensions (>= 0, sigma_12 > 0,
                              |sigma_2w − sigma_1w| < sigma_12; Young: cos θ = (σ²ʷ − σ¹ʷ)/σ¹²);
      dx=1/30, h_factor=1.0   spacing and h/dx (walls have ceil(3 h_factor) rows);
      rho_drop=1.0, rho_ambient=1.0, eta_drop=0.1, eta_ambient=0.1;
      contact_line="smooth_image"   the wall particles' colour is the mean colour of their
                              fluid neighbours (continuous: least pinning, usable gradients);
                              "image" is the paper's (the phase of the nearest fluid particle),
                              "none" the original Hu & Adams method (experiments/README.md);
      wall_stress="S"         which surface stress wall particles carry: "0", "A", "B"
                              (METHOD.md §7.2), "C" or "S" (`Model.wall_stress`);
      wall_pressure="traction"  or "adami" (`Model.wall_pressure`: whether the wall pressure
                              makes the normal traction continuous, with the surface stress);
      wall_average="mirror"   the walls' pressure, ghost velocity, stress and colour from the
                              fluid around each wall particle's mirror point in the wall surface,
                              or "shepard", from the fluid around the wall particle itself
                              (`Model.wall_average`; the mirror point keeps the 90° contact line
                              10⁴× quieter than the original method at Δx = 1/20 — 64× at 1/30
                              over t ∈ [30, 40] and 30× at 1/40 over t ∈ [12, 16], where bursts
                              recur (a sideways mode growing from round-off; chi_factor=16:
                              980–1 690× for three drops at 1/30, 300× at 1/40, but 2 400× at
                              1/20 and the 90° angle 0.8°–1.7° high), as quiet as a
                              free drop with no wall — and the angles at 60°, 90°, 120° within 1°
                              of Young at Δx = 1/20, 1/30 and 1/40, experiments/README.md);
      no_slip=True            no-slip (True) or free-slip walls;
      lattice="square"        or "hexagonal": fluid and walls on one hexagonal lattice, rows
                              parallel to the wall (`scenes.channel`; the box is then the
                              nearest whole number of columns and rows, and the start block
                              the particles with |x − centre| < width/2, y < height);
      kernel="quintic"        or "wendland_c4" (`Model.kernel`). With the hexagonal lattice the
                              free drop comes to rest, and so does this drop from start="cap"
                              with the image method (90°: KE 9.6·10⁻²⁴ over t ≥ 30 at Δx = 1/30;
                              from the rectangle 2.3·10⁻⁷ at 1/20, 8.1·10⁻⁹ at 1/30 but at
                              92.1°; at 60° noisy, 1–3·10⁻⁵; and it pins the contact line,
                              advancing and receding starts ending 7–8° apart:
                              experiments/README.md);
      dtype="float64", dt=None (from the criteria), dt_factor=1.0, chi=None, chi_factor=4.0,
      sound_speed=None, delta=0.01 (admissible density variation for the sound speed).

    ``info``: "wall_y" (0.0), "lid_y" (box_height, the top wall's surface; `sphjax.failures` flags
    fluid particles beyond either surface), "area" (n_drop dx²), "n_drop", "young_angle" (degrees),
    "theory" (`theory.circular_cap(area, young_angle)`), "centre_x" (initial drop centre,
    box_width/2 up to dx/2 when the column counts' parities differ), "t_end" (7.0: at the
    default Δx = 1/30 the 90° drop's angle has then settled to 90.08°, steady to 0.1°), "wall_rows", "start",
    "start_size" (the start's width and height), and "observables"
    (contact_angle, drop_height, base_width from `sphjax.drop_shape`, recorded by `simulate`).
    The length scale for the sound speed and χ is the cap radius.
    """
    allowed = dict(_DROP_COMMON, wall_average="mirror", width=1.0, height=0.5, start="rectangle", box_width=2.0,
                   box_height=1.0)
    check_kwargs("sessile_drop", kwargs, allowed)
    kw = dict(allowed, **kwargs)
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
    if start == "cap":
        in_drop, centre_x = _cap_mask(channel.fluid, channel.centre_x, cap0), channel.centre_x
    else:
        mask = _rectangle_mask if kw["lattice"] == "square" else _block_mask
        in_drop, centre_x = mask(channel.fluid, dx, channel.centre_x, w, hgt)
    n_drop = int(in_drop.sum())
    area = n_drop * dx**2
    cap = theory.circular_cap(area, young)
    if cap["max_width"] > box_width - 2 * cutoff or cap["height"] > box_height - cutoff:
        raise ValueError(f"sessile_drop: the equilibrium cap ({cap['max_width']:.4g} wide, {cap['height']:.4g} high "
                         f"at θ = {young:.4g}°) does not fit box_width={box_width}, box_height={box_height} "
                         f"with a kernel cutoff to spare")
    info = {"wall_y": 0.0, "lid_y": channel.lid_y, "area": area, "n_drop": n_drop,
            "young_angle": young, "theory": cap,
            "centre_x": centre_x, "t_end": 7.0, "wall_rows": channel.rows, "start": start,
            "start_size": (w, hgt), "observables": _shape_observables()}
    return _assemble_drop("sessile_drop", kwargs, kw, channel, in_drop, gravity=(0.0, 0.0),
                          length=cap["R"], height=0.0, info=info)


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
    given = {**_DROP_COMMON, **UNIVERSAL_KWARGS, **sessile.info["kwargs"]}
    shared = {k: given[k] for k in _SHARED_WITH_FREE_DROP}
    radius = math.sqrt(2.0 * sessile.info["area"] / math.pi)
    if start == "circle" or sessile.info["start"] == "cap":
        scene = periodic_drop(radius=radius, box=box, sigma=given["sigma_12"], **shared)
    else:
        width, height = sessile.info["start_size"]
        scene = patch_drop(dict(side=width, height=2.0 * height, box=box, sigma=given["sigma_12"], **shared),
                           length=radius)
    scene.info["reference_of"] = "sessile_drop"
    return scene


# ----------------------------------------------------------------------------- spreading drop


def spreading_drop(**kwargs):
    """The paper's gravity case: a semicircle of phase 1 on a wall flattening under gravity.

    Keywords (defaults):
      radius=1.0              R0 of the initial semicircle (centred on box_width/2, on y = 0);
      eotvos=1.0              Eo = Δρ g R0²/σ¹², Δρ = rho_drop − rho_ambient; gravity is (0, −g) with
                              g = Eo σ¹²/(Δρ R0²). The paper writes ρ_L (its eq. 9); with a dense
                              ambient the buoyancy-corrected Δρ is the right density, because the
                              ambient's hydrostatic pressure pushes back on the drop. Eo = 0: no gravity;
      box_width=8.0, box_height=2.0   the channel (periodic in x, walls at y = 0 and y = box_height);
      rho_drop=1.0, rho_ambient=0.1   (rho_drop > rho_ambient is required when eotvos > 0);
      sigma_12=1.0, sigma_1w=1.0, sigma_2w=1.0   (θ = 90°, as in the paper);
      dx=1/30, h_factor=1.0, eta_drop=0.1, eta_ambient=0.1, contact_line="smooth_image", wall_stress="S",
      wall_pressure="traction", wall_average="shepard", no_slip=True, dtype="float64", dt=None, dt_factor=1.0, chi=None, chi_factor=4.0,
      sound_speed=None, delta=0.01, lattice="square", kernel="quintic" — as in `sessile_drop`
      (Fig. 7's results are the square lattice's). wall_average="mirror" (the sessile
      drop's default) gives e/e₀ within 0.2 % of "shepard" up to Eo = 10 and closer to the exact
      drop at Eo = 20 (+0.3 % against +1.5 %; Fig. 7, experiments/README.md); the default stays
      "shepard", the average the committed spreading results were made with.

    The hydrostatic criteria (sound speed, χ) use the height box_height.
    ``info``: "wall_y" (0.0), "lid_y" (box_height), "area" (n_drop dx²), "n_drop", "radius", "radius_discrete"
    (√(2 area/π)), "eotvos", "g", "young_angle", "centre_x", "t_end" (10.0, a guess — check
    that the height has settled: at Eo = 10 and 20, R0 = 20 Δx, it needs about 20), "wall_rows",
    "observables", and "theory":
    `theory.sessile_drop_2d(eotvos, young, R0)` (keys height, half_width, apex_curvature, area)
    for Eo > 0, the circular cap of area π R0²/2 for Eo = 0; plus "e0", the paper's eq. 10 height.
    """
    allowed = dict(_DROP_COMMON, radius=1.0, eotvos=1.0, box_width=8.0, box_height=2.0,
                   rho_ambient=0.1, sigma_1w=1.0, sigma_2w=1.0)
    check_kwargs("spreading_drop", kwargs, allowed)
    kw = dict(allowed, **kwargs)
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
    in_drop = (channel.fluid[:, 0] - centre_x) ** 2 + channel.fluid[:, 1] ** 2 < radius**2
    n_drop = int(in_drop.sum())
    area = n_drop * dx**2
    if eotvos > 0:
        ref = theory.sessile_drop_2d(eotvos, young, radius)
    else:
        cap = theory.circular_cap(math.pi * radius**2 / 2, young)
        ref = {"height": cap["height"], "half_width": cap["half_width"], "apex_curvature": 1.0 / cap["R"],
               "area": math.pi * radius**2 / 2}
    info = {"wall_y": 0.0, "lid_y": channel.lid_y, "area": area, "n_drop": n_drop,
            "radius": radius,
            "radius_discrete": math.sqrt(2 * area / math.pi), "eotvos": eotvos, "g": g,
            "young_angle": young, "theory": ref, "e0": theory.cap_height_small_eotvos(radius, young),
            "centre_x": centre_x, "t_end": 10.0, "wall_rows": channel.rows, "observables": _shape_observables()}
    return _assemble_drop("spreading_drop", kwargs, kw, channel, in_drop, gravity=(0.0, -g),
                          length=radius, height=box_height, info=info)
