"""The flat wall over the whole range of Young angles, 30°–150° in 15° steps, from two starts.

For each angle θ_Y the wall tensions are σ¹ʷ = 0.75 − cos θ_Y/2, σ²ʷ = 0.75 + cos θ_Y/2
(σ¹² = 1, so cos θ_Y = σ²ʷ − σ¹ʷ; the paper's 60° and 120° pairs are among them). The drop
(area 0.5) starts as a rectangle taller ("tall": height 1.5 e) or flatter ("flat": height
0.6 e) than the equilibrium cap of height e, so the two runs approach the angle from either
side. The angle (`sphjax.observables.contact_angle`) is averaged over the last quarter of the run.
Writes experiments/results/angle_range.json; ``--plot`` draws results/angle_range.png.

    python experiments/angle_range.py --dx 20 --t-end 24
    python experiments/angle_range.py --plot
"""
from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)

import argparse
import json
import math
import pathlib
import platform

import numpy as np

import sphjax
from _runs import simulate_kept, wall_tensions

OUT = pathlib.Path(__file__).parent / "results" / "angle_range.json"
AREA = 0.5
STARTS = {"tall": 1.5, "flat": 0.6}  # start height / cap height


def run_case(theta: int, start: str, inv_dx: int, t_end: float) -> dict:
    dx = 1.0 / inv_dx
    cap = sphjax.theory.circular_cap(AREA, theta)
    height = STARTS[start] * cap["height"]
    width = AREA / height
    box_width = math.ceil((max(width, cap["max_width"]) + 0.8) * 10) / 10
    box_height = math.ceil((max(height, cap["height"]) + 0.5) * 10) / 10
    s1w, s2w = wall_tensions(theta)
    scene = sphjax.scenes.sessile_drop(width=width, height=height, sigma_1w=s1w, sigma_2w=s2w, dx=dx,
                                       box_width=box_width, box_height=box_height)
    result, failed, wall = simulate_kept(scene, t_end, n_records=48, progress=False)
    h = result.history
    late = h["t"] >= 0.75 * h["t"][-1]
    ref = scene.info["theory"]
    return {"angle_young": theta, "start": start, "dx": dx, "t_end": float(h["t"][-1]), "failed": failed,
            "sigma_1w": s1w, "sigma_2w": s2w, "box": [box_width, box_height], "start_size": [width, height],
            "angle": float(np.mean(h["contact_angle"][late])), "angle_std": float(np.std(h["contact_angle"][late])),
            "height": float(np.mean(h["drop_height"][late])), "height_theory": ref["height"],
            "base": float(np.mean(h["base_width"][late])), "base_theory": ref["base"],
            "ke_drop_late": float(np.mean(h["kinetic_energy"][late, 0])),
            "n_particles": scene.particles.n, "steps": result.stats["steps"], "wall_time_s": wall,
            "history": {"t": h["t"].tolist(), "angle": h["contact_angle"].tolist()}}


def plot(data: dict):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4))
    for inv in sorted({round(1 / c["dx"]) for c in data["cases"]}):
        for start, marker in (("tall", "^"), ("flat", "v")):
            cs = sorted((c for c in data["cases"] if round(1 / c["dx"]) == inv and c["start"] == start),
                        key=lambda c: c["angle_young"])
            if not cs:
                continue
            y = [c["angle_young"] for c in cs]
            ax.plot(y, [c["angle"] for c in cs], marker, label=f"1/{inv}, {start} start")
            bx.plot(y, [c["angle"] - c["angle_young"] for c in cs], marker + "-", label=f"1/{inv}, {start}")
    ax.plot([25, 155], [25, 155], "k-", lw=0.8, label="Young")
    ax.set(xlabel="Young angle (°)", ylabel="measured angle (°)")
    bx.axhspan(-2, 2, color="0.9")
    bx.set(xlabel="Young angle (°)", ylabel="measured − Young (°)")
    for a in (ax, bx):
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(OUT.with_suffix(".png"), dpi=120)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dx", type=int, nargs="+", default=[20], help="1/dx values")
    ap.add_argument("--angles", type=int, nargs="+", default=list(range(30, 151, 15)))
    ap.add_argument("--starts", nargs="+", default=list(STARTS), choices=list(STARTS))
    ap.add_argument("--t-end", type=float, default=24.0)
    ap.add_argument("--plot", action="store_true")
    args = ap.parse_args()
    data = json.loads(OUT.read_text()) if OUT.exists() else {"cases": []}
    if args.plot:
        return plot(data)
    data["machine"] = f"{platform.processor() or platform.machine()}, {platform.system()}, {jax.devices()[0].device_kind}"
    for inv in args.dx:
        for theta in args.angles:
            for start in args.starts:
                case = run_case(theta, start, inv, args.t_end)
                key = (theta, start, inv)
                data["cases"] = [c for c in data["cases"]
                                 if (c["angle_young"], c["start"], round(1 / c["dx"])) != key] + [case]
                OUT.write_text(json.dumps(data, indent=1))
                print(f"1/dx={inv} θ_Y={theta} {start}: θ = {case['angle']:.2f} ± {case['angle_std']:.2f} "
                      f"({case['wall_time_s']:.0f} s){'  FAILED' if case['failed'] else ''}", flush=True)
    plot(data)


if __name__ == "__main__":
    main()
