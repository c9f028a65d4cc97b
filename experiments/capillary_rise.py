"""Capillary rise and depression in a 2-D slot: the raised area against 2σ cos θ/(Δρ g), the
meniscus angles, and the rise h(t) beside Bosanquet's equation.

Cases: θ = 60° (σ¹ʷ = 0.5, σ²ʷ = 1) and 120° (σ¹ʷ = 1, σ²ʷ = 0.5), σ¹² = 1, at Bond numbers
Bo = d² Δρ g/σ in [0.1, 1] (`sphjax.scenes.capillary_rise`, slot d = 0.5, from the flat start
unless ``--start meniscus``). The box is sized from the theory: 3 l_c of reservoir beside each
plate (l_c = d/√Bo), the plates dipping 0.5 (120°: the depression at the wall + 0.3) into the
liquid, 0.4 of liquid under them, their top 0.4 above the meniscus and 0.4 below the lid.
Recorded (`sphjax.meniscus.OBSERVABLES`): raised area, rise height at the centre, far level,
angles at both plates; averaged over the last quarter of the run.

The rise curve h(t) = raised area/d is drawn beside `theory.bosanquet_slot` for the same slot
(column from the plates' bottom, ambient column above, Poiseuille friction) and its viscous
limit `theory.lucas_washburn_slot`. What Bosanquet leaves out, and so what the difference
shows: the entrance losses at the plates' bottom ends (the flow turns into the slot: a
pressure drop ~ ρ ḣ²/2 and a developing profile, which slow the rise), the reservoir and the
flow around the plates (the liquid drawn from the reservoir and the ambient pushed out of the
slot's top have inertia and shear outside the slot too), the far level falling as the slot and
the plates' outer menisci fill (the SPH heights are measured from the measured far level,
Bosanquet's from the start level), and the meniscus' own dynamics (a dynamic contact angle
and the contact line's friction while it moves: the driving 2σ cos θ is the static one only
at rest).

Writes experiments/results/capillary_rise.json (compact) and, with the cases it holds,
results/capillary_rise.png (area and angles against Bo) and results/capillary_rise_curve.png
(h(t) beside Bosanquet); ``--plot`` redraws them from the JSON.

    python experiments/capillary_rise.py --dx 30 --angles 60 120 --bonds 0.25 0.5 1
    python experiments/capillary_rise.py --dx 20 --angles 60 --bonds 1 --t-end 0.02 --out /tmp/cap.json  # smoke
    python experiments/capillary_rise.py --plot
"""
from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)

import argparse
import json
import math
import pathlib
import platform
import time

import numpy as np

import sphjax
from sphjax import meniscus, theory
from sphjax.scenes.capillary import capillary_rise

OUT = pathlib.Path(__file__).parent / "results" / "capillary_rise.json"
GAP = 0.5
TENSIONS = {60: (0.5, 1.0), 120: (1.0, 0.5)}  # (σ¹ʷ, σ²ʷ), σ¹² = 1
T_END_FACTOR = 2.0  # default run length: this many times Bosanquet's settling time (the rise in SPH is slower)
WALL_MARGIN = 0.5  # tolerated depth (in dx) in a wall: particles grazing the plates' square corners dip into them


def _whole(length: float, dx: float) -> float:
    """``length`` rounded up to a whole number of dx."""
    return math.ceil(length / dx - 1e-9) * dx


def layout(theta: int, bond: float, dx: float, rho_liquid: float, rho_ambient: float) -> dict:
    """The builder's box keywords for the case, sized from `theory.slot_meniscus`."""
    delta_rho = rho_liquid - rho_ambient
    g = bond / (delta_rho * GAP**2)
    lc = GAP / math.sqrt(bond)
    wall = theory.slot_meniscus(GAP, theta, 1.0, delta_rho, g)["wall_height"]
    thickness = _whole(6.0 * dx, dx)
    immersion = _whole(max(0.5, -wall + 0.3), dx)
    level = immersion + _whole(0.4, dx)
    top = level + _whole(max(0.0, wall) + 0.4, dx)
    return {"gap": GAP, "bond": bond, "dx": dx, "plate_thickness": thickness, "immersion": immersion, "level": level,
            "top_gap": _whole(0.4, dx), "box_height": top + _whole(0.4, dx),
            "box_width": _whole(GAP + 2 * thickness + 6.0 * lc, dx)}


def run_case(theta: int, bond: float, inv_dx: int, t_end: float, start: str, args) -> dict:
    s1w, s2w = TENSIONS[theta]
    box = layout(theta, bond, 1.0 / inv_dx, args.rho_liquid, args.rho_ambient)
    scene = capillary_rise(
        **box, sigma_1w=s1w, sigma_2w=s2w, start=start, rho_liquid=args.rho_liquid, rho_ambient=args.rho_ambient,
        eta_liquid=args.eta_liquid, eta_ambient=args.eta_ambient, sound_speed=args.sound_speed)
    t_end = T_END_FACTOR * scene.info["t_end"] if t_end is None else t_end
    started = time.time()
    try:
        result = sphjax.simulate(scene, t_end, n_records=args.records, observables=meniscus.OBSERVABLES, progress=False,
                                 limits=sphjax.failures.Limits(wall_margin=WALL_MARGIN))
        failed = None
    except sphjax.SimulationError as err:
        result, failed = err.result, str(err)
    wall = time.time() - started
    h = result.history
    t = np.asarray(h["t"])
    late = t >= 0.75 * t[-1]
    ref = scene.info["theory"]
    angles, area = np.asarray(h["meniscus_angles"]), np.asarray(h["raised_area"])
    bos = dict(ref["bosanquet"])
    args_b = [bos.pop(k) for k in ("gap", "theta_deg", "sigma", "rho", "eta", "g")]
    h0 = ref["mean_height"] if start == "meniscus" else 0.0
    t_theory = np.linspace(0.0, float(t[-1]), 200)
    bosanquet = theory.bosanquet_slot(t_theory, *args_b, h0=h0, **bos)
    washburn = (theory.lucas_washburn_slot(t_theory, args_b[0], theta, 1.0, args.eta_liquid, h0=h0,
                                           depth=box["immersion"]) if theta < 90 else None)

    def r(v, n=5):
        return np.round(np.asarray(v, dtype=float), n).tolist()

    return {"theta": theta, "bond": bond, "dx": 1.0 / inv_dx, "start": start, "t_end": float(t[-1]), "failed": failed,
            "box": box, "g": scene.info["g"], "capillary_length": scene.info["capillary_length"],
            "area": float(np.mean(area[late])), "area_std": float(np.std(area[late])),
            "area_theory": ref["area"], "rise_height": float(np.mean(np.asarray(h["rise_height"])[late])),
            "rise_height_theory": ref["rise_height"], "angles": r(np.mean(angles[late], axis=0), 3),
            "angles_std": r(np.std(angles[late], axis=0), 3), "t_settle_bosanquet": scene.info["t_end"],
            "n_particles": int(scene.particles.n), "steps": result.stats["steps"], "wall_time_s": round(wall, 1),
            "history": {"t": r(t), "mean_height": r(area / GAP), "level": r(h["reservoir_level"]),
                        "rise_height": r(h["rise_height"]), "angles": r(angles, 2)},
            "bosanquet": {"t": r(t_theory), "h": r(bosanquet),
                          "lucas_washburn": None if washburn is None else r(washburn)}}


def plot(data: dict, out: pathlib.Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cases = sorted(data["cases"], key=lambda c: (c["theta"], round(1 / c["dx"]), c["start"], c["bond"]))
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4))
    groups = sorted({(c["theta"], round(1 / c["dx"]), c["start"]) for c in cases})
    for theta, inv, start in groups:
        cs = [c for c in cases if (c["theta"], round(1 / c["dx"]), c["start"]) == (theta, inv, start)]
        bo = [c["bond"] for c in cs]
        label = f"θ = {theta}°, 1/{inv}, {start}"
        ax.errorbar(bo, [c["area"] / c["area_theory"] for c in cs], [c["area_std"] / abs(c["area_theory"]) for c in cs],
                    fmt="o-", capsize=3, label=label)
        for k, marker in ((0, "<"), (1, ">")):
            bx.plot(bo, [c["angles"][k] for c in cs], marker, label=f"{label}, {'left' if k == 0 else 'right'}")
        bx.axhline(theta, color="k", lw=0.8)
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set(xlabel="Bond number d²Δρg/σ", ylabel="raised area / (2σ cos θ/(Δρ g))")
    bx.set(xlabel="Bond number d²Δρg/σ", ylabel="meniscus angle (°)")
    for a in (ax, bx):
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out.with_suffix(".png"), dpi=120)

    fig, ax = plt.subplots(figsize=(6, 4))
    for c in cases:
        label = f"SPH θ = {c['theta']}°, Bo = {c['bond']}, 1/{round(1 / c['dx'])}"
        line, = ax.plot(c["history"]["t"], c["history"]["mean_height"], label=label)
        ax.plot(c["bosanquet"]["t"], c["bosanquet"]["h"], "--", color=line.get_color(), lw=1)
        if c["bosanquet"]["lucas_washburn"] is not None:
            ax.plot(c["bosanquet"]["t"], c["bosanquet"]["lucas_washburn"], ":", color=line.get_color(), lw=1)
        ax.axhline(c["area_theory"] / GAP, color=line.get_color(), lw=0.5)
    ax.set(xlabel="t", ylabel="mean height h = raised area / d",
           title="SPH (solid), Bosanquet (dashed), Lucas–Washburn (dotted)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out.with_name(out.stem + "_curve.png"), dpi=120)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dx", type=int, nargs="+", default=[30], help="1/dx values")
    ap.add_argument("--angles", type=int, nargs="+", default=[60, 120], choices=sorted(TENSIONS))
    ap.add_argument("--bonds", type=float, nargs="+", default=[0.25, 0.5, 1.0], help="Bond numbers in [0.1, 1]")
    ap.add_argument("--start", default="flat", choices=["flat", "meniscus"])
    ap.add_argument("--t-end", type=float, default=None,
                    help=f"None: {T_END_FACTOR} x the scene's info['t_end'] (Bosanquet's settling time)")
    ap.add_argument("--records", type=int, default=60)
    ap.add_argument("--rho-liquid", type=float, default=1.0)
    ap.add_argument("--rho-ambient", type=float, default=0.1)
    ap.add_argument("--eta-liquid", type=float, default=0.1)
    ap.add_argument("--eta-ambient", type=float, default=0.1)
    ap.add_argument("--sound-speed", type=float, default=None, help="None: the builder's rule")
    ap.add_argument("--out", type=pathlib.Path, default=OUT, help="the JSON (figures beside it)")
    ap.add_argument("--plot", action="store_true")
    args = ap.parse_args()
    out = args.out
    data = json.loads(out.read_text()) if out.exists() else {"cases": []}
    if args.plot:
        return plot(data, out)
    machine = platform.processor() or platform.machine()
    data["machine"] = f"{machine}, {platform.system()}, {jax.devices()[0].device_kind}"
    for inv in args.dx:
        for theta in args.angles:
            for bond in args.bonds:
                case = run_case(theta, bond, inv, args.t_end, args.start, args)
                key = (theta, bond, inv, args.start)
                data["cases"] = [c for c in data["cases"]
                                 if (c["theta"], c["bond"], round(1 / c["dx"]), c["start"]) != key] + [case]
                out.parent.mkdir(parents=True, exist_ok=True)
                out.write_text(json.dumps(data, separators=(",", ":")))
                print(f"1/dx={inv} θ={theta} Bo={bond}: area {case['area']:.4f} (theory {case['area_theory']:.4f}), "
                      f"angles {case['angles']} ({case['wall_time_s']:.0f} s){'  FAILED' if case['failed'] else ''}",
                      flush=True)
    plot(data, out)


if __name__ == "__main__":
    main()
