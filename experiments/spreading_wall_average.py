"""The spreading drop (the paper's Fig. 7) with mirror-point against Shepard wall averages.

Parts (each adds its entries to experiments/results/spreading_wall_average.json; ``plot`` draws
results/spreading_wall_average.png from that file):

  committed  the Δx = 1/20 runs already in experiments/results (paper_fig7_dx20_S.json: Shepard,
             paper_fig7_dx20_mirror.json: mirror point; R₀ = 20 Δx, 8 × 2 channel, σ¹ʷ = σ²ʷ = 1,
             made with `paper_figures.py fig7`), reduced to the Eo = 1 and 10 cases: e/e₀ over the
             last quarter of the run, its final value, the Young–Laplace outline-fit angle, against
             the exact 2-D drop (`theory.sessile_drop_2d`). Nothing is run.
  run        the same drop with the current code, both averages side by side at one Δx: the
             history of the height and the base width, and the outline-fit angle at the end of each
             of the four quarters of the run; e/e₀ and the base 2a are the means over the last
             quarter of the records, against the exact e and 2a of the nominal R₀ (as in
             paper_figures.py; those of the drop's lattice area, 0.6 % larger, are stored beside).

    python experiments/spreading_wall_average.py committed --eo 1 10 20
    python experiments/spreading_wall_average.py run --dx 10 --eo 1 --t-end 10
    python experiments/spreading_wall_average.py run --dx 10 --eo 10 --t-end 20
    python experiments/spreading_wall_average.py plot
"""
from __future__ import annotations

import argparse
import json
import math
import pathlib
import time

import numpy as np

import sphjax
from sphjax import shape_fit, theory

RESULTS = pathlib.Path(__file__).parent / "results"
OUT = RESULTS / "spreading_wall_average.json"
AVERAGES = ("shepard", "mirror")
COMMITTED = {"shepard": "paper_fig7_dx20_S.json", "mirror": "paper_fig7_dx20_mirror.json"}


def load() -> dict:
    return json.loads(OUT.read_text()) if OUT.exists() else {}


def store(key: str, entry: dict):
    data = load()
    data[key] = entry
    RESULTS.mkdir(exist_ok=True)
    OUT.write_text(json.dumps(data, indent=1))
    print("wrote", OUT, key, flush=True)


def thin(values, n=41):
    """At most ``n`` evenly spaced entries of a history (the compact JSON keeps its shape only)."""
    values = list(values)
    idx = sorted(set(np.linspace(0, len(values) - 1, min(n, len(values))).round().astype(int).tolist()))
    return [values[i] for i in idx]


def part_committed(args):
    for average, name in COMMITTED.items():
        src = json.loads((RESULTS / name).read_text())
        for case in src["cases"]:
            if case["eotvos"] not in args.eo:
                continue
            h = case["history"]
            store(f"dx20_eo{case['eotvos']:g}_{average}", {
                "source": name, "dx": src["dx"], "eotvos": case["eotvos"], "wall_average": average,
                "variant": src["variant"], "contact_line": src["contact_line"], "t_end": h["t"][-1],
                "e_over_e0": case["e_over_e0"], "e_over_e0_final": h["e_over_e0"][-1], "exact": case["exact"],
                "error": case["e_over_e0"] / case["exact"] - 1.0,
                "error_final": h["e_over_e0"][-1] / case["exact"] - 1.0,
                "angle_fit": case["angle_fit"], "angle_fit_final": h["angle_fit"][-1],
                "wall_time_s": case["wall_time_s"], "n_particles": case["n_particles"], "steps": case["steps"],
                "history": {"t": thin(h["t"]), "e_over_e0": thin(h["e_over_e0"])}})


def part_run(args):
    dx = 1.0 / args.dx
    for eo in args.eo:
        for average in args.averages:
            scene = sphjax.scenes.spreading_drop(eotvos=eo, dx=dx, wall_average=average)
            radius = float(scene.info["radius"])
            exact = theory.sessile_drop_2d(eo, 90.0, radius)  # as paper_figures.py: the nominal R₀
            r0 = math.sqrt(2.0 * float(scene.info["area"]) / math.pi)  # the radius of the lattice area
            exact_lattice = theory.sessile_drop_2d(eo * (r0 / radius) ** 2, 90.0, r0)
            e0 = theory.cap_height_small_eotvos(radius, 90.0)
            started, state, rows, fits = time.perf_counter(), None, [], []
            for q in range(1, 5):
                r = sphjax.simulate(scene, args.t_end * q / 4, n_records=10, progress=False, initial_state=state)
                state = r.state
                rows.append({k: np.asarray(v) for k, v in r.history.items()})
                fit = shape_fit.young_laplace_angle(state, scene)
                fits.append({"t": float(state.time), "angle": fit["angle"], "rms_distance": fit["rms_distance"]})
                print(f"Eo={eo} {average} t={float(state.time):.2f}: e = {float(rows[-1]['drop_height'][-1]):.4f}"
                      f" (exact {exact['height']:.4f}), θ_fit = {fit['angle']:.2f}", flush=True)
            wall = time.perf_counter() - started
            t = np.concatenate([h["t"] for h in rows])
            e = np.concatenate([h["drop_height"] for h in rows])
            b = np.concatenate([h["base_width"] for h in rows])
            late = t >= 0.75 * t[-1]
            store(f"dx{args.dx}_eo{eo:g}_{average}", {
                "dx": dx, "eotvos": eo, "wall_average": average, "t_end": float(t[-1]),
                "contact_line": scene.model.contact_line, "variant": scene.model.wall_stress,
                "n_particles": int(scene.particles.n), "radius_discrete": r0,
                "e_over_e0": float(e[late].mean()) / e0, "e_over_e0_final": float(e[-1]) / e0,
                "exact": exact["height"] / e0, "error": float(e[late].mean()) / exact["height"] - 1.0,
                "error_final": float(e[-1]) / exact["height"] - 1.0,
                "base": float(b[late].mean()), "base_exact": 2.0 * exact["half_width"],
                "base_error": float(b[late].mean()) / (2.0 * exact["half_width"]) - 1.0,
                "exact_lattice_area": {"e_over_e0": exact_lattice["height"] / e0,
                                       "base": 2.0 * exact_lattice["half_width"]},
                "angle_fit": float(np.mean([f["angle"] for f in fits[-2:]])), "angle_fit_final": fits[-1]["angle"],
                "fits": fits, "wall_time_s": wall,
                "history": {"t": t.tolist(), "e_over_e0": (e / e0).tolist(), "base": b.tolist()}})


def part_plot(args):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    data = load()
    groups = sorted({(v["dx"], v["eotvos"]) for v in data.values()}, key=lambda g: (-g[0], g[1]))
    fig, axes = plt.subplots(1, len(groups), figsize=(4.5 * len(groups), 4), squeeze=False)
    for ax, (dx, eo) in zip(axes[0], groups):
        for average, colour in zip(AVERAGES, ("C0", "C1")):
            for v in data.values():
                if v["dx"] == dx and v["eotvos"] == eo and v["wall_average"] == average:
                    ax.plot(v["history"]["t"], v["history"]["e_over_e0"], color=colour,
                            label=f"{average}: {100 * v['error']:+.2f} %, θ {v['angle_fit']:.1f}°")
                    ax.axhline(v["exact"], color="k", ls=":", lw=0.8)
        ax.set_title(f"Eo = {eo:g}, Δx = 1/{round(1 / dx)}")
        ax.set_xlabel("t")
        ax.set_ylabel("e / e₀ (dotted: exact 2-D)")
        ax.legend(fontsize=8)
    fig.tight_layout()
    path = RESULTS / "spreading_wall_average.png"
    fig.savefig(path, dpi=110)
    print("wrote", path)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("part", choices=["committed", "run", "plot"])
    ap.add_argument("--dx", type=int, default=10, help="1/dx")
    ap.add_argument("--eo", type=float, nargs="+", default=[1.0, 10.0])
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--averages", nargs="+", default=list(AVERAGES), choices=AVERAGES)
    args = ap.parse_args()
    {"committed": part_committed, "run": part_run, "plot": part_plot}[args.part](args)


if __name__ == "__main__":
    main()
