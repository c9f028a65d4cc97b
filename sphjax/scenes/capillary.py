"""Capillary rise between two vertical plates (2-D): a reservoir of liquid (phase 1) under an
ambient (phase 2), gravity, and a slot of width d between two plates dipping into it
(`sphjax.theory.capillary_rise_area`, `slot_meniscus`, `bosanquet_slot`; the observables in
`sphjax.meniscus`).

Layout (lengths whole numbers of Δx): the fluid box [0, W) × [0, H), periodic in x, a floor
below y = 0 and a lid above y = H; the liquid fills y < ``level`` (the slot's meniscus on top
for ``start="meniscus"``); the plates are boxes ``plate_thickness`` thick (at least 6h) from
``level − immersion`` up to ``H − top_gap``, their inner faces at the slot's edges
x = W/2 ∓ d/2. Periodic in x rather than closed: there is no side wall with its own meniscus,
and the reservoir's far level is measured half a period from the slot, as far from both plates
as the box allows. The plates stop short of the lid so that the ambient displaced from the slot
can leave it (with plates up to the lid the slot's ambient would be trapped and hold the liquid
down).
"""
from __future__ import annotations

import math

import numpy as np

from .. import theory
from ..meniscus import OBSERVABLES as MENISCUS_OBSERVABLES
from ..geometry import Box, Plane
from ..model import CONTACT_LINE_TREATMENTS
from . import defaults as D
from .base import check_choice, check_dtype, require_positive, scene_builder
from .channel import cells
from .custom import scene_from_geometry
from .wetting import check_wall_tensions

__all__ = ["capillary_rise", "START_SHAPES"]

START_SHAPES = ("flat", "meniscus")


def _liquid_region(level: float, left: float, right: float, meniscus: dict | None):
    """The liquid's region, points ``[N, 2] -> bool[N]``: y < level, and in the slot (left < x <
    right) y < level + the meniscus y(x − centre) when one is given."""
    centre = 0.5 * (left + right)

    def region(points):
        x, y = points[:, 0], points[:, 1]
        top = np.full(len(points), level)
        if meniscus is not None:
            in_slot = (x > left) & (x < right)
            top[in_slot] += np.interp(x[in_slot] - centre, meniscus["x"], meniscus["y"])
        return y < top

    return region


def _settling_time(bosanquet: dict, h_eq: float) -> float:
    """The time after which `theory.bosanquet_slot` from the flat start stays within 5% of h_eq."""
    tau = 12.0 * bosanquet["eta"] * (bosanquet["depth"] + abs(h_eq)) / (
        (bosanquet["rho"] - bosanquet["rho_ambient"]) * bosanquet["g"] * bosanquet["gap"] ** 2)
    tau = max(tau, math.sqrt(bosanquet["gap"] / bosanquet["g"]))
    t = np.linspace(0.0, 40.0 * tau, 801)
    kw = dict(bosanquet)
    h = theory.bosanquet_slot(t, kw.pop("gap"), kw.pop("theta_deg"), kw.pop("sigma"), kw.pop("rho"), kw.pop("eta"),
                              kw.pop("g"), **kw)
    outside = np.flatnonzero(np.abs(h - h_eq) > 0.05 * abs(h_eq))
    return float(t[min(outside[-1] + 1, len(t) - 1)]) if outside.size else 0.0


@scene_builder
def capillary_rise(*, gap=0.5, bond=0.5, sigma_12=D.SIGMA, sigma_1w=0.5, sigma_2w=1.0, rho_liquid=D.DENSITY,
                   rho_ambient=0.1, eta_liquid=D.VISCOSITY, eta_ambient=D.VISCOSITY, box_width=5.0, box_height=3.0,
                   level=1.0, immersion=0.5, top_gap=0.5, plate_thickness=None, start="flat", dx=1 / 30,
                   h_factor=D.H_FACTOR, contact_line=D.CONTACT_LINE, no_slip=D.NO_SLIP, kernel=D.KERNEL, dtype=D.DTYPE,
                   dt=None, dt_factor=D.DT_FACTOR, chi=None, chi_factor=D.CHI_FACTOR, sound_speed=None, delta=D.DELTA,
                   allow_unstable_dt=False):
    """Liquid rising (θ < 90°) or sinking (θ > 90°) in the slot between two vertical plates.

    gap          d, the slot's width (a whole number of dx, at least 10 dx).
    bond         Bo = d² Δρ g/σ¹² > 0, Δρ = rho_liquid − rho_ambient: gravity (0, −g), g = Bo σ¹²/(Δρ d²);
                 the capillary length is l_c = d/√Bo.
    sigma_12, sigma_1w, sigma_2w   surface tensions; Young: cos θ = (σ²ʷ − σ¹ʷ)/σ¹² (θ in the liquid),
                 the same on the plates, the floor and the lid.
    rho_liquid, rho_ambient, eta_liquid, eta_ambient   densities (rho_liquid > rho_ambient) and
                 dynamic viscosities.
    box_width, box_height   the periodic width W and the height H of the fluid box.
    level        the reservoir's liquid depth at the start.
    immersion    how deep the plates dip below ``level``: their bottom ends at level − immersion,
                 which must leave two kernel cutoffs (6h) under them for the liquid to pass.
    top_gap      the opening between the plates' top ends and the lid (at least 6h).
    plate_thickness   each plate's thickness (None: 6h rounded up to a whole dx; at least 6h).
    start        "flat": every interface at ``level`` (the liquid then rises or sinks);
                 "meniscus": the slot's equilibrium meniscus (`theory.slot_meniscus`) on top of the
                 liquid in the slot, the reservoir flat (its menisci at the plates' outer faces form
                 during the run and lower the level a little).
    The other parameters are those of `sessile_drop`; the sound-speed rule uses the length d and
    the hydrostatic height H. The plates' ends are square: a particle grazing a corner may dip a
    fraction of dx into it, so run with ``limits=failures.Limits(wall_margin=0.5)``.

    ``info``: "young_angle" (degrees), "g", "bond", "capillary_length", "start", "t_end" (when
    `theory.bosanquet_slot` from the flat start stays within 5% of its equilibrium),
    "slot" (left, right, centre: the plates' inner faces and the slot's axis; bottom, top: the
    plates' ends; reference: the height above which `sphjax.meniscus` counts the slot's liquid;
    far, far_width: the band of the far level; far_margin: its distance from the plates' outer
    faces in units of l_c), "theory" (area: `theory.capillary_rise_area`; mean_height: area/d;
    rise_height, wall_height: the meniscus at the slot's centre and at the plates above the level
    (`theory.slot_meniscus`, whose profile is "meniscus": {x, y}); outer_wall_height: the single
    plate's l_c (2(1 − sin θ))^½ with the sign of cos θ; bosanquet: the keyword arguments of
    `theory.bosanquet_slot` for this slot, its mean height h above the level). Runs record the
    observables of `sphjax.meniscus` (raised_area, rise_height, meniscus_angles, reservoir_level).
    """
    kw = dict(locals())
    name = "capillary_rise"
    young = check_wall_tensions(name, sigma_12, sigma_1w, sigma_2w)
    require_positive(gap=gap, bond=bond, rho_liquid=rho_liquid, rho_ambient=rho_ambient, eta_liquid=eta_liquid,
                     eta_ambient=eta_ambient, box_width=box_width, box_height=box_height, level=level,
                     immersion=immersion, top_gap=top_gap, plate_thickness=plate_thickness, dx=dx, h_factor=h_factor,
                     delta=delta)
    check_dtype(dtype)
    check_choice("contact_line", contact_line, CONTACT_LINE_TREATMENTS)
    check_choice("start", start, START_SHAPES)
    if not rho_liquid > rho_ambient:
        raise ValueError(f"{name}: rho_liquid must exceed rho_ambient (a liquid heavier than its ambient), got "
                         f"rho_liquid={rho_liquid}, rho_ambient={rho_ambient}")
    h = h_factor * dx
    cutoff = 3.0 * h
    n_gap = cells("gap", gap, dx)
    if n_gap < 10:
        raise ValueError(f"{name}: gap={gap} must be at least 10 dx = {10 * dx:.4g} (the meniscus angles fit 3 heights "
                         f"at each plate)")
    for key in ("box_width", "box_height", "level", "immersion", "top_gap"):
        cells(key, kw[key], dx)
    thickness = math.ceil(2.0 * cutoff / dx - 1e-9) * dx if plate_thickness is None else plate_thickness
    cells("plate_thickness", thickness, dx)
    if thickness < 2.0 * cutoff - 1e-9 * dx:
        raise ValueError(f"{name}: plate_thickness={plate_thickness} must be at least 6h = {2 * cutoff:.4g}")

    delta_rho = rho_liquid - rho_ambient
    g = bond * sigma_12 / (delta_rho * gap**2)
    lc = gap / math.sqrt(bond)
    meniscus = theory.slot_meniscus(gap, young, sigma_12, delta_rho, g)
    area = theory.capillary_rise_area(sigma_12, young, delta_rho, g)
    bottom, top = level - immersion, box_height - top_gap
    if bottom < 2.0 * cutoff - 1e-9 * dx:
        raise ValueError(f"{name}: level - immersion = {bottom:.4g} (the plates' bottom) must leave 6h = "
                         f"{2 * cutoff:.4g} of liquid under the plates")
    if top_gap < 2.0 * cutoff - 1e-9 * dx:
        raise ValueError(f"{name}: top_gap={top_gap} must be at least 6h = {2 * cutoff:.4g} (the ambient leaves the "
                         f"slot through it)")
    lowest, highest = level + min(0.0, meniscus["wall_height"]), level + max(0.0, meniscus["wall_height"])
    if lowest - bottom < cutoff:
        raise ValueError(f"{name}: immersion={immersion} must exceed the meniscus' depression at the plates "
                         f"({-min(0.0, meniscus['wall_height']):.4g}) by a kernel cutoff ({cutoff:.4g})")
    if top - highest < cutoff:
        raise ValueError(f"{name}: the plates' top (box_height - top_gap = {top:.4g}) must stand a kernel cutoff "
                         f"({cutoff:.4g}) above the meniscus at the plates ({highest:.4g}); raise box_height")
    centre = dx * round((box_width / 2 - gap / 2) / dx) + gap / 2
    left, right = centre - gap / 2, centre + gap / 2
    outer = 0.5 * (box_width - gap - 2.0 * thickness)  # reservoir width beside each plate
    margin = min(2.0 * lc, 0.5 * outer)
    far_width = dx * math.floor(2.0 * (outer - margin) / dx + 1e-9)
    if far_width < 2.0 * dx:
        raise ValueError(f"{name}: box_width={box_width} leaves no reservoir beside the plates to measure the level "
                         f"in; make it larger than gap + 2 plate_thickness + 4 dx")
    far = (centre + 0.5 * box_width) % box_width

    plates = (Box((left - thickness, bottom), (left, top)), Box((right, bottom), (right + thickness, top)))
    walls = Plane((0.0, 0.0), (0.0, 1.0)) | Plane((0.0, box_height), (0.0, -1.0)) | plates[0] | plates[1]
    region = _liquid_region(level, left, right, meniscus if start == "meniscus" else None)
    single = math.copysign(lc * math.sqrt(2.0 * (1.0 - math.sin(math.radians(young)))), math.cos(math.radians(young)))
    bosanquet = {"gap": gap, "theta_deg": young, "sigma": sigma_12, "rho": rho_liquid, "eta": eta_liquid, "g": g,
                 "depth": immersion, "rho_ambient": rho_ambient, "eta_ambient": eta_ambient, "length": top - level}
    info = {
        "young_angle": young, "g": g, "bond": bond, "capillary_length": lc, "start": start,
        "t_end": _settling_time(bosanquet, area / gap),
        "slot": {"left": left, "right": right, "centre": centre, "bottom": bottom, "top": top,
                 "reference": bottom + dx * math.ceil(cutoff / dx - 1e-9), "far": far, "far_width": far_width,
                 "far_margin": margin / lc, "thickness": thickness},
        "theory": {"area": area, "mean_height": area / gap, "rise_height": meniscus["centre_height"],
                   "wall_height": meniscus["wall_height"], "outer_wall_height": single,
                   "meniscus": {"x": meniscus["x"].tolist(), "y": meniscus["y"].tolist()}, "bosanquet": bosanquet},
    }
    scene = scene_from_geometry(
        box=((0.0, 0.0), (box_width, box_height)), dx=dx, periodic=(True, False), walls=walls, phases=(region,),
        sigma={"sigma_12": sigma_12, "sigma_1w": sigma_1w, "sigma_2w": sigma_2w}, density=(rho_liquid, rho_ambient),
        viscosity=(eta_liquid, eta_ambient), gravity=(0.0, -g), h_factor=h_factor, length=gap, height=box_height,
        contact_line=contact_line, no_slip=no_slip, kernel=kernel, dtype=dtype, dt=dt, dt_factor=dt_factor, chi=chi,
        chi_factor=chi_factor, sound_speed=sound_speed, delta=delta, allow_unstable_dt=allow_unstable_dt,
        name=name, info=info, observables=tuple(MENISCUS_OBSERVABLES))
    scene.info["kwargs"] = kw
    return scene
