"""The spreading drop (the paper's Fig. 7) with mirror-point against Shepard wall averages.

Parts (each adds its entries to experiments/results/spreading_wall_average.json; ``plot`` draws
results/spreading_wall_average.png from that file):

  committed  the Δx = 1/20 runs already in experiments/results (paper_fig7_dx20_S.json: Shepard,
             paper_fig7_dx20_mirror.json: mirror point; R₀ = 20 Δx, 8 × 2 channel, σ¹ʷ = σ²ʷ = 1,
             made with `paper_figures.py fig7`), reduced to the Eo = 1 and 10 cases: e/e₀ over the
             last quarter of the run, its final value, the Young–Laplace outline-fit angle, against
             the exact 2-D drop (`theory.sessile_drop_2d`). Nothing is run.

The Shepard averages with the mirrored wall stress left the library with this comparison (the
recommended treatment `"smooth_image"` uses the mirror point for every builder), so the
comparison can be read from the committed runs but no longer run.

    python experiments/spreading_wall_average.py committed --eo 1 10 20
    python experiments/spreading_wall_average.py plot
"""
from __future__ import annotations

import argparse
import json
import pathlib

import numpy as np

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
    ap.add_argument("part", choices=["committed", "plot"])
    ap.add_argument("--eo", type=float, nargs="+", default=[1.0, 10.0])
    args = ap.parse_args()
    {"committed": part_committed, "plot": part_plot}[args.part](args)


if __name__ == "__main__":
    main()
