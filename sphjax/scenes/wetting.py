"""Scenes with walls: the paper's static drop on a wall, its gravity-spreading drop, and a
hydrostatic column (METHOD.md §6, §7, §10.2–10.4, §11 item 5).

Geometry shared by all three: a fluid region ``0 <= x < box_width`` (periodic in x),
``0 <= y < box_height`` on the lattice of spacing ``dx`` (points at cell centres), a bottom
wall whose surface is ``y = 0`` (wall rows at ``y = -dx/2, -3dx/2, ...``) and a top wall whose
surface is ``y = box_height`` (rows at ``box_height + dx/2, ...``). Each wall has
``ceil(3h/dx)`` rows (h = h_factor·dx), so a fluid particle at the wall has full kernel support.
The `Domain` is periodic in x on ``[0, box_width)`` and non-periodic in y, with a margin of 3h
beyond the outermost wall rows (so that jax-md's cell list does not crowd the walls together).

Wall particles have phase P (= the number of fluid phases), ``is_wall`` True, zero velocity;
the σ matrix's wall row applies to both walls (the engine has no "neutral lid": the top wall
carries σ²ʷ against the ambient; a flat, uniform wall tension exerts no tangential force).
"""
from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np
from scipy import optimize

from .. import theory
from ..model import Domain
from .base import assemble, check_kwargs, lattice, require_positive, sigma_matrix

__all__ = ["sessile_drop", "spreading_drop", "hydrostatic_column", "wall_rows", "START_SHAPES"]

START_SHAPES = ("rectangle", "tall", "flat")

# Keywords shared by the two drop builders (values are the sessile-drop defaults).
_DROP_COMMON = dict(sigma_12=1.0, sigma_1w=0.0, sigma_2w=0.0, dx=1 / 30, h_factor=1.0,
                    rho_drop=1.0, rho_ambient=1.0, eta_drop=0.1, eta_ambient=0.1,
                    contact_line="smooth_image", wall_stress="S", wall_pressure="traction",
                    wall_average="shepard", no_slip=True, dtype="float64", dt=None, dt_factor=1.0,
                    chi=None, chi_factor=4.0, sound_speed=None, delta=0.01)


# ----------------------------------------------------------------------------- geometry helpers


def wall_rows(h_factor: float) -> int:
    """Number of wall rows that cover the kernel cutoff 3h: ceil(3 h/dx) = ceil(3 h_factor)."""
    return int(math.ceil(3.0 * h_factor - 1e-9))


def _cells(name: str, length: float, dx: float) -> int:
    """``length/dx`` as an integer; ValueError if the length is not a whole number of spacings."""
    n = length / dx
    if abs(n - round(n)) > 1e-6 * max(1.0, n):
        raise ValueError(f"{name}={length} must be a whole number of particle spacings dx={dx} "
                         f"(got {name}/dx = {n:.6g})")
    return int(round(n))


def _channel(box_width: float, box_height: float, dx: float, h_factor: float):
    """Fluid lattice, wall particles (bottom and top) and the `Domain` of a walled channel.

    Returns ``(fluid[Nf, 2], walls[Nw, 2], domain, rows)``.
    """
    nx = _cells("box_width", box_width, dx)
    ny = _cells("box_height", box_height, dx)
    rows = wall_rows(h_factor)
    if nx * dx <= (6.0 * h_factor + 1.0) * dx:  # minimum image: > two cutoffs plus the list skin
        raise ValueError(f"box_width={box_width} must exceed two kernel cutoffs plus dx "
                         f"(6 h + dx = {(6 * h_factor + 1) * dx:.4g})")
    if ny < 2:
        raise ValueError(f"box_height={box_height} must hold at least 2 rows of dx={dx}")
    fluid = lattice((0.0, 0.0), (nx * dx, ny * dx), dx)
    bottom = lattice((0.0, -rows * dx), (nx * dx, 0.0), dx)
    top = lattice((0.0, ny * dx), (nx * dx, (ny + rows) * dx), dx)
    margin = 3.0 * h_factor * dx
    domain = Domain((0.0, -rows * dx - margin), (nx * dx, ny * dx + rows * dx + margin), (True, False))
    return fluid, np.concatenate([bottom, top]), domain, rows


def channel_wall_mirror(walls, lid_y: float):
    """2 d_w n_w of each wall particle of `_channel` (``Particles.wall_mirror``): the vector to
    its mirror image in the surface of its own wall, y = 0 below the fluid, y = ``lid_y`` above."""
    y = walls[:, 1]
    return np.stack([np.zeros_like(y), np.where(y < 0, -2.0 * y, 2.0 * (lid_y - y))], axis=-1)


def _validate_sigmas(builder: str, sigma_12: float, sigma_1w: float, sigma_2w: float) -> float:
    """Check the three surface tensions; return the Young angle in degrees (inside the drop)."""
    for name, value in (("sigma_12", sigma_12), ("sigma_1w", sigma_1w), ("sigma_2w", sigma_2w)):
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
    return _validate_sigmas(builder, kw["sigma_12"], kw["sigma_1w"], kw["sigma_2w"])


def _assemble_drop(name: str, kwargs: dict, kw: dict, fluid, walls, domain, in_drop, *, gravity,
                   length: float, height: float, info: dict):
    position = np.concatenate([fluid, walls])
    n_f = len(fluid)
    phase = np.concatenate([np.where(in_drop, 0, 1), np.full(len(walls), 2)])
    is_wall = np.arange(len(position)) >= n_f
    sigma = sigma_matrix(2, True, sigma_12=kw["sigma_12"], sigma_1w=kw["sigma_1w"], sigma_2w=kw["sigma_2w"])
    return assemble(
        name=name, kwargs=kwargs, position=position, phase=phase, is_wall=is_wall, domain=domain,
        dx=kw["dx"], h_factor=kw["h_factor"], rho0=[kw["rho_drop"], kw["rho_ambient"]],
        eta=[kw["eta_drop"], kw["eta_ambient"]], sigma=sigma, gravity=gravity, length=length,
        height=height, delta=kw["delta"], chi_factor=kw["chi_factor"], chi=kw["chi"],
        sound_speed=kw["sound_speed"], dt=kw["dt"], dt_factor=kw["dt_factor"], dtype=kw["dtype"],
        contact_line=kw["contact_line"], wall_stress=kw["wall_stress"], wall_pressure=kw["wall_pressure"],
        wall_average=kw["wall_average"], wall_mirror=channel_wall_mirror(walls, info["lid_y"]),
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


def sessile_drop(**kwargs):
    """The paper's static case: a rectangle of phase 1 on a flat wall relaxing to a circular cap.

    Keywords (defaults):
      width=1.0, height=0.5   the rectangle (450 particles at dx = 1/30);
      start="rectangle"       or "tall" (width/2 × 2·height) or "flat" (2·width × height/2):
                              same area, used to approach the equilibrium angle from both sides
                              (a height that is not a whole number of rows gets a partial,
                              centred top row so that the particle count stays the same);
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
                              10³× quieter than the original method and the angles within 1° of
                              Young at Δx = 1/20, experiments/README.md);
      no_slip=True            no-slip (True) or free-slip walls;
      dtype="float64", dt=None (from the criteria), dt_factor=1.0, chi=None, chi_factor=4.0,
      sound_speed=None, delta=0.01 (admissible density variation for the sound speed).

    ``info``: "wall_y" (0.0), "lid_y" (box_height, the top wall's surface; `sphjax.failures` flags
    fluid particles beyond either surface), "area" (n_drop dx²), "n_drop", "young_angle" (degrees),
    "theory" (`theory.circular_cap(area, young_angle)`), "centre_x" (initial drop centre,
    box_width/2 up to dx/2 when the column counts' parities differ), "t_end" (7.0: at the
    default Δx = 1/30 the 90° drop's angle has then settled to 90.08°, steady to 0.1°), "wall_rows", "start", and "observables"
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

    fluid, walls, domain, rows = _channel(box_width, box_height, dx, kw["h_factor"])
    in_drop, centre_x = _rectangle_mask(fluid, dx, box_width / 2, w, hgt)
    n_drop = int(in_drop.sum())
    area = n_drop * dx**2
    cap = theory.circular_cap(area, young)
    if cap["max_width"] > box_width - 2 * cutoff or cap["height"] > box_height - cutoff:
        raise ValueError(f"sessile_drop: the equilibrium cap ({cap['max_width']:.4g} wide, {cap['height']:.4g} high "
                         f"at θ = {young:.4g}°) does not fit box_width={box_width}, box_height={box_height} "
                         f"with a kernel cutoff to spare")
    info = {"wall_y": 0.0, "lid_y": _cells("box_height", box_height, dx) * dx, "area": area, "n_drop": n_drop,
            "young_angle": young, "theory": cap,
            "centre_x": centre_x, "t_end": 7.0, "wall_rows": rows, "start": start,
            "observables": _shape_observables()}
    return _assemble_drop("sessile_drop", kwargs, kw, fluid, walls, domain, in_drop, gravity=(0.0, 0.0),
                          length=cap["R"], height=0.0, info=info)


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
      sound_speed=None, delta=0.01 — as in `sessile_drop`.

    The hydrostatic criteria (sound speed, χ) use the height box_height.
    ``info``: "wall_y" (0.0), "lid_y" (box_height), "area" (n_drop dx²), "n_drop", "radius", "radius_discrete"
    (√(2 area/π)), "eotvos", "g", "young_angle", "centre_x", "t_end" (10.0, a guess — check
    that the height has settled), "wall_rows", "observables", and "theory":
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

    fluid, walls, domain, rows = _channel(box_width, box_height, dx, kw["h_factor"])
    centre_x = box_width / 2
    in_drop = (fluid[:, 0] - centre_x) ** 2 + fluid[:, 1] ** 2 < radius**2
    n_drop = int(in_drop.sum())
    area = n_drop * dx**2
    if eotvos > 0:
        ref = theory.sessile_drop_2d(eotvos, young, radius)
    else:
        cap = theory.circular_cap(math.pi * radius**2 / 2, young)
        ref = {"height": cap["height"], "half_width": cap["half_width"], "apex_curvature": 1.0 / cap["R"],
               "area": math.pi * radius**2 / 2}
    info = {"wall_y": 0.0, "lid_y": _cells("box_height", box_height, dx) * dx, "area": area, "n_drop": n_drop,
            "radius": radius,
            "radius_discrete": math.sqrt(2 * area / math.pi), "eotvos": eotvos, "g": g,
            "young_angle": young, "theory": ref, "e0": theory.cap_height_small_eotvos(radius, young),
            "centre_x": centre_x, "t_end": 10.0, "wall_rows": rows, "observables": _shape_observables()}
    return _assemble_drop("spreading_drop", kwargs, kw, fluid, walls, domain, in_drop, gravity=(0.0, -g),
                          length=radius, height=box_height, info=info)


# ----------------------------------------------------------------------------- hydrostatic column


def _hydrostatic_profile(n_rows: int, dx: float, rho0: float, p0: float, g: float, gamma: float):
    """Row heights and densities of a completely filled, closed column in hydrostatic balance.

    With the Tait EOS p = p0[(ρ/ρ0)^γ − 1] + χ and dp/dy = −ρ g:
        ρ(y)^(γ−1) = ρ_b^(γ−1) − b y,   b = (γ−1) ρ0^γ g/(γ p0),
        M(y) = ∫_0^y ρ dy' = [ρ_b^γ − (ρ_b^(γ−1) − b y)^κ]/(κ b),   κ = γ/(γ−1).
    ρ_b (bottom density) is fixed by conservation of mass, M(H) = ρ0 H with H = n_rows dx (the box
    holds as many particles as the uniform lattice). Row k sits at the mass midpoint of its slab,
    M(y_k) = ρ0 (k + ½) dx. Returns (y[n_rows], rho[n_rows], rho_b, rho_top).
    """
    H = n_rows * dx
    m_k = rho0 * (np.arange(n_rows) + 0.5) * dx
    if g == 0:
        return (m_k / rho0, np.full(n_rows, rho0), rho0, rho0)
    e = gamma - 1.0
    b = e * rho0**gamma * g / (gamma * p0)
    k = gamma / e

    def mass(y, rho_b):
        a = rho_b**e
        return (rho_b**gamma - (a - b * y) ** k) / (k * b)

    lo = max(rho0, (b * H) ** (1 / e))  # ρ_b >= ρ0 (density falls with height) and ρ(H) >= 0
    rho_b = optimize.brentq(lambda r: mass(H, r) - rho0 * H, lo, 2.0 * lo + (b * H) ** (1 / e),
                            xtol=1e-15, rtol=1e-15)
    a = rho_b**e
    y = (a - (rho_b**gamma - k * b * m_k) ** (1 / k)) / b
    rho = (a - b * y) ** (1 / e)
    return y, rho, rho_b, (a - b * H) ** (1 / e)


def hydrostatic_column(**kwargs):
    """One fluid at rest in a closed, completely filled channel under gravity (METHOD.md §11 item 5).

    Keywords (defaults):
      depth=1.0        H: the fluid fills 0 <= y < H; walls (ceil(3 h_factor) rows) below y = 0 and above y = H;
      box_width=0.5    periodic width (a whole number of dx, > 6 h);
      g=1.0            gravity (0, −g) (>= 0);
      rho=1.0, eta=0.1 density and viscosity of the single phase;
      dx=1/20, h_factor=1.0, no_slip=True, wall_average="shepard" (or "mirror", `Model.wall_average`),
      dtype="float64", dt=None, dt_factor=1.0, chi=None (rule: ρ g H), chi_factor=4.0, sound_speed=None,
      delta=0.01;
      start="hydrostatic"   fluid rows placed at the heights of the hydrostatic balance of the Tait
                            EOS (`_hydrostatic_profile`, density varying by ≈ ρgH/(γ p0) ≈ δ over
                            the column), wall particles on the lattice with the pressure of the
                            fluid beside them, so the column starts at rest close to equilibrium; or "uniform"
                            (the plain lattice: it is then compressed by gravity and rings with the
                            acoustic period 2H/c, damped only by viscosity).

    There is no free surface (sphjax has no free-surface treatment): the box is closed and full, so
    the pressure level is set by mass conservation, not by a surface. The mean density stays ρ0,
    so p ≈ χ at mid-depth and p_top ≈ χ − ρ g H/2, p_bottom ≈ χ + ρ g H/2 (to first order in
    ρgH/p0; the exact values of the initial profile are in ``info["theory"]``). Check the slope
    dp/dy = −ρ g and the linearity of the profile, not an absolute p(top).

    ``info``: "wall_y" (0.0), "lid_y" (depth), "depth", "g", "wall_rows", "theory" with "pressure_slope" (−ρ0 g),
    "p_top", "p_bottom", "rho_top", "rho_bottom" (exact Tait–hydrostatic values of the balance the
    start uses), "t_end" (1.0).
    """
    allowed = dict(depth=1.0, box_width=0.5, g=1.0, rho=1.0, eta=0.1, dx=1 / 20, h_factor=1.0, no_slip=True,
                   wall_average="shepard", dtype="float64", dt=None, dt_factor=1.0, chi=None, chi_factor=4.0, sound_speed=None,
                   delta=0.01, start="hydrostatic")
    check_kwargs("hydrostatic_column", kwargs, allowed)
    kw = dict(allowed, **kwargs)
    require_positive(depth=kw["depth"], box_width=kw["box_width"], rho=kw["rho"], eta=kw["eta"], dx=kw["dx"],
                     h_factor=kw["h_factor"], delta=kw["delta"])
    g = kw["g"]
    if not (math.isfinite(g) and g >= 0):
        raise ValueError(f"hydrostatic_column: g must be a finite number >= 0, got {g}")
    if kw["start"] not in ("hydrostatic", "uniform"):
        raise ValueError(f"hydrostatic_column: start must be 'hydrostatic' or 'uniform', got {kw['start']!r}")
    dx, depth = kw["dx"], kw["depth"]
    fluid, walls, domain, rows = _channel(kw["box_width"], depth, dx, kw["h_factor"])
    position = np.concatenate([fluid, walls])
    n_f = len(fluid)
    is_wall = np.arange(len(position)) >= n_f
    phase = np.where(is_wall, 1, 0)
    scene = assemble(
        name="hydrostatic_column", kwargs=kwargs, position=position, phase=phase, is_wall=is_wall, domain=domain,
        dx=dx, h_factor=kw["h_factor"], rho0=[kw["rho"]], eta=[kw["eta"]], sigma=sigma_matrix(1, True),
        gravity=(0.0, -g), length=depth, height=depth, delta=kw["delta"], chi_factor=kw["chi_factor"],
        chi=kw["chi"], sound_speed=kw["sound_speed"], dt=kw["dt"], dt_factor=kw["dt_factor"], dtype=kw["dtype"],
        no_slip=kw["no_slip"], wall_average=kw["wall_average"],
        wall_mirror=channel_wall_mirror(walls, _cells("depth", depth, dx) * dx))
    rho0, p0, chi = kw["rho"], float(scene.params.p0), float(scene.params.chi)
    gamma = scene.model.gamma
    n_rows = _cells("depth", depth, dx)
    y_rows, rho_rows, rho_b, rho_t = _hydrostatic_profile(n_rows, dx, rho0, p0, g, gamma)

    def tait(r):
        return p0 * ((r / rho0) ** gamma - 1.0) + chi

    info = {"wall_y": 0.0, "lid_y": _cells("depth", depth, dx) * dx, "depth": depth, "g": g, "wall_rows": rows,
            "start": kw["start"], "t_end": 1.0,
            "theory": {"pressure_slope": -rho0 * g, "p_top": tait(rho_t), "p_bottom": tait(rho_b),
                       "rho_top": rho_t, "rho_bottom": rho_b}}
    scene.info.update(info)
    if kw["start"] == "uniform":
        return scene
    row = np.floor(fluid[:, 1] / dx).astype(int)
    pos = position.copy()
    pos[:n_f, 1] = y_rows[row]
    # Walls stay on the lattice; the density sum counts them as compressed like the fluid they
    # touch (`physics.density.wall_compression`, from their pressure), so start them at the
    # pressure of the fluid beside them.
    rho = np.concatenate([rho_rows[row], np.where(walls[:, 1] < 0, rho_b, rho_t)])
    state = scene.state
    ftype = state.position.dtype
    state = state.replace(position=jnp.asarray(pos, ftype), density=jnp.asarray(rho, ftype),
                          pressure=jnp.asarray(tait(rho), ftype))
    return scene.replace(state=state)
