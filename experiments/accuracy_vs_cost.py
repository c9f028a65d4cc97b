"""Accuracy against cost: error of the static contact angle and of the Laplace jump against the
wall-clock time of the run, for several resolutions, float32/float64, and the contact-line
treatments (smooth image colour, the paper's image phase, the original method).

Problems
  angle    sessile_drop at θ_Y = 120° (σ¹ʷ = 1, σ²ʷ = 0.5, σ¹² = 1; --angles 90 for σ¹ʷ = σ²ʷ = 0),
           rectangle start, run to t_end = 8; error = |θ − θ_Y| with θ (circle fit,
           `observables.contact_angle`) averaged over the last 20 % of the records. Methods:
           contact_line="smooth_image" (the default), "image" (Adami, Hu & Adams), "original"
           (original Hu & Adams).
  laplace  periodic_drop (R = 0.25, σ = 1, h = 1.3 Δx as in the validation test), t_end = 1;
           error = |Δp − σ/R|/(σ/R) with R the lattice radius and Δp averaged over the second half.

Cost is the wall-clock time of `sphjax.simulate` (compilation included: it is what a user waits
for); the process CPU time is recorded too, because on a shared machine it is the steadier
measure. Each case is a fresh scene; results are appended to the JSON as they finish, so a
partial run is usable, and --plot redraws the chart from the JSON.

    python experiments/accuracy_vs_cost.py --fresh --dtypes float64 --laplace-dx 20 30 40 50   # the committed chart (~15 min)
    python experiments/accuracy_vs_cost.py --angle-dx 10 20 30 40 50 --laplace-dx 20 30 40 50
    python experiments/accuracy_vs_cost.py --plot                # redraw from the JSON
"""
from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)  # the scenes are float64 (sphjax leaves the choice to the program)

import argparse
import json
import os
import pathlib
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from _machine import cpu_seconds, machine_info  # noqa: E402

RESULTS = pathlib.Path(__file__).parent / "results"
OUT_JSON = RESULTS / "accuracy_vs_cost.json"
OUT_PNG = RESULTS / "accuracy_vs_cost.png"
OUT_MD = RESULTS / "accuracy_vs_cost.md"
WALL_TENSIONS = {90: (0.0, 0.0), 120: (1.0, 0.5)}  # (σ¹ʷ, σ²ʷ), σ¹² = 1


def _key(c: dict) -> tuple:
    return (c["problem"], c.get("angle_young"), c["inv_dx"], c["dtype"], c["method"])


def _timed_run(scene, t_end: float, case: dict, n_records: int, **kwargs):
    """`sphjax.simulate` with its wall and CPU time, steps and rebuilds written into ``case``;
    returns (result, failure message or None) — a failed run keeps what it computed."""
    import sphjax
    wall0, cpu0 = time.perf_counter(), cpu_seconds()
    failed = None
    try:
        result = sphjax.simulate(scene, t_end, n_records=n_records, progress=False, **kwargs)
    except sphjax.SimulationError as err:
        result, failed = err.result, f"{err.cause} at t = {err.time:.4g}"
    case.update(wall_s=time.perf_counter() - wall0, cpu_s=cpu_seconds() - cpu0, failed=failed,
                steps=int(result.stats["steps"]), rebuilds=int(result.stats["rebuilds"]))
    return result, failed


def run_angle(inv_dx: int, dtype: str, method: str, angle: int, t_end: float) -> dict:
    import sphjax
    s1w, s2w = WALL_TENSIONS[angle]
    scene = sphjax.scenes.sessile_drop(dx=1.0 / inv_dx, sigma_1w=s1w, sigma_2w=s2w, dtype=dtype,
                                       contact_line=method, box_width=3.0, box_height=1.5)
    case = {"problem": "angle", "angle_young": angle, "inv_dx": inv_dx, "dtype": dtype, "method": method,
            "n_particles": scene.particles.n, "t_end": t_end}
    result, failed = _timed_run(scene, t_end, case, n_records=50)
    h = result.history
    late = h["t"] >= 0.8 * t_end
    if failed or not late.any():
        case.update(value=None, error=None)
        return case
    theta = float(np.mean(h["contact_angle"][late]))
    case.update(value=theta, value_std=float(np.std(h["contact_angle"][late])), error=abs(theta - angle),
                error_units="degrees")
    return case


def run_laplace(inv_dx: int, dtype: str, t_end: float) -> dict:
    import sphjax
    from sphjax import observables, theory
    scene = sphjax.scenes.periodic_drop(radius=0.25, dx=1.0 / inv_dx, h_factor=1.3, dtype=dtype)
    case = {"problem": "laplace", "angle_young": None, "inv_dx": inv_dx, "dtype": dtype, "method": "-",
            "n_particles": scene.particles.n, "t_end": t_end}
    result, failed = _timed_run(scene, t_end, case, n_records=20, observables={"dp": observables.laplace_jump})
    h = result.history
    late = h["t"] >= 0.5 * t_end
    if failed or not late.any():
        case.update(value=None, error=None)
        return case
    expected = theory.laplace_jump(1.0, scene.info["radius_discrete"])
    dp = float(np.mean(h["dp"][late]))
    case.update(value=dp, expected=expected, error=abs(dp - expected) / expected, error_units="relative")
    return case


def pareto(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the non-dominated points (smaller cost and smaller error are better)."""
    front = []
    for i, (c, e) in enumerate(points):
        if not any((c2 <= c and e2 <= e) and (c2 < c or e2 < e) for j, (c2, e2) in enumerate(points) if j != i):
            front.append(i)
    return sorted(front, key=lambda i: points[i][0])


def label(c: dict) -> str:
    dt = "f32" if c["dtype"] == "float32" else "f64"
    return f"{dt}, {c['method']}" if c["problem"] == "angle" else dt


def plot(data: dict, cost: str = "wall_s"):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    problems = [("angle", "static contact angle (sessile drop, θ_Y = {a}°)", "|θ − θ_Y| (degrees)"),
                ("laplace", "Laplace jump (periodic drop, R = 0.25)", "|Δp − σ/R| / (σ/R)")]
    angles = sorted({c["angle_young"] for c in data["cases"] if c["problem"] == "angle"})
    panels = [(p, t.format(a=a), y, a) for p, t, y in problems[:1] for a in angles] + \
             [(p, t, y, None) for p, t, y in problems[1:]]
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.4), squeeze=False)
    styles = {"float64, image": ("C0", "o"), "float32, image": ("C1", "s"), "float64, none": ("C2", "^"),
              "float32, none": ("C3", "v"), "float64": ("C0", "o"), "float32": ("C1", "s")}
    lines = []
    for ax, (prob, title, ylabel, angle) in zip(axes[0], panels):
        cases = [c for c in data["cases"] if c["problem"] == prob and c.get("angle_young") == angle
                 and c.get("error") is not None and c["error"] > 0]
        groups = sorted({(c["dtype"], c["method"]) for c in cases})
        for dtype, method in groups:
            sel = sorted([c for c in cases if (c["dtype"], c["method"]) == (dtype, method)], key=lambda c: c["inv_dx"])
            name = f"{dtype}, {method}" if prob == "angle" else dtype
            colour, marker = styles.get(name, ("k", "x"))
            ax.plot([c[cost] for c in sel], [c["error"] for c in sel], marker=marker, color=colour, label=name, lw=1)
            for c in sel:
                ax.annotate(f"1/{c['inv_dx']}", (c[cost], c["error"]), fontsize=7, xytext=(3, 3),
                            textcoords="offset points", color=colour)
        front = pareto([(c[cost], c["error"]) for c in cases])
        if front:
            ax.plot([cases[i][cost] for i in front], [cases[i]["error"] for i in front], "k--", lw=0.8,
                    zorder=0, label="Pareto front")
            ax.scatter([cases[i][cost] for i in front], [cases[i]["error"] for i in front], s=110,
                       facecolors="none", edgecolors="k", lw=1.0, zorder=3)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("wall-clock time of the run (s)" if cost == "wall_s" else "CPU time of the run (s)")
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
        lines.append(ax)
    m = data.get("machine", {})
    fig.suptitle(f"Accuracy against cost — {m.get('cpu', '?')}, {m.get('cores_usable', '?')} cores, "
                 f"jax {m.get('jax', '?')}, load {data.get('load_range', '?')}", fontsize=9)
    fig.tight_layout()
    fig.savefig(OUT_PNG, dpi=130)
    plt.close(fig)


def table(data: dict, cost: str = "wall_s") -> str:
    rows = ["| problem | 1/Δx | N | dtype | method | steps | wall (s) | CPU (s) | value | error | Pareto front |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    fronts = set()
    for prob in ("angle", "laplace"):
        for angle in sorted({c.get("angle_young") or 0 for c in data["cases"] if c["problem"] == prob}):
            cases = [c for c in data["cases"] if c["problem"] == prob and (c.get("angle_young") or 0) == angle
                     and c.get("error") is not None]
            fronts |= {_key(cases[i]) for i in pareto([(c[cost], c["error"]) for c in cases])}
    for c in sorted(data["cases"], key=lambda c: (c["problem"], c.get("angle_young") or 0, c["inv_dx"],
                                                  c["dtype"], c["method"])):
        prob = f"angle {c['angle_young']}°" if c["problem"] == "angle" else "Laplace"
        if c.get("error") is None:
            val, err = "—", f"failed: {c.get('failed')}"
        elif c["problem"] == "angle":
            val, err = f"{c['value']:.2f}°", f"{c['error']:.2f}°"
        else:
            val, err = f"{c['value']:.3f} (σ/R {c['expected']:.3f})", f"{100 * c['error']:.2f} %"
        rows.append(f"| {prob} | {c['inv_dx']} | {c['n_particles']} | {c['dtype']} | {c['method']} | {c['steps']} | "
                    f"{c['wall_s']:.1f} | {c['cpu_s']:.1f} | {val} | {err} | {'★' if _key(c) in fronts else ''} |")
    return "\n".join(rows) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--angle-dx", type=int, nargs="*", default=[10, 16, 20, 30], help="1/Δx of the sessile drops "
                    "(box 3 × 1.5: 1.5/Δx must be whole)")
    ap.add_argument("--laplace-dx", type=int, nargs="*", default=[16, 20, 30, 40, 50])
    ap.add_argument("--angles", type=int, nargs="+", default=[120], choices=sorted(WALL_TENSIONS))
    ap.add_argument("--dtypes", nargs="+", default=["float64", "float32"])
    ap.add_argument("--methods", nargs="+", default=["smooth_image", "image", "original"])
    ap.add_argument("--angle-t-end", type=float, default=8.0)
    ap.add_argument("--laplace-t-end", type=float, default=1.0)
    ap.add_argument("--fresh", action="store_true", help="start a new JSON instead of adding to it")
    ap.add_argument("--plot", action="store_true", help="only redraw the chart and table from the JSON")
    ap.add_argument("--cost", choices=["wall_s", "cpu_s"], default="wall_s", help="x axis of the chart")
    args = ap.parse_args()
    RESULTS.mkdir(exist_ok=True)
    data = json.loads(OUT_JSON.read_text()) if OUT_JSON.exists() and not args.fresh else {"cases": []}
    if not args.plot:
        data["machine"] = machine_info()
        loads = [os.getloadavg()[0]]
        todo = []
        for inv in sorted(set(args.angle_dx) | set(args.laplace_dx)):
            for dtype in args.dtypes:
                if inv in args.laplace_dx:
                    todo.append(("laplace", inv, dtype, "-", None))
                if inv in args.angle_dx:
                    todo += [("angle", inv, dtype, method, a) for a in args.angles for method in args.methods]
        for prob, inv, dtype, method, angle in todo:
            if prob == "angle":
                case = run_angle(inv, dtype, method, angle, args.angle_t_end)
            else:
                case = run_laplace(inv, dtype, args.laplace_t_end)
            case["load_average"] = list(os.getloadavg())
            loads.append(case["load_average"][0])
            data["cases"] = [c for c in data["cases"] if _key(c) != _key(case)] + [case]
            data["load_range"] = f"{min(loads):.1f}–{max(loads):.1f}"
            OUT_JSON.write_text(json.dumps(data, indent=1))
            err = "failed: " + case["failed"] if case.get("error") is None else f"error {case['error']:.4g}"
            print(f"{prob:8s} 1/dx={inv:3d} {dtype} {method:5s} N={case['n_particles']:6d} steps={case['steps']:6d} "
                  f"wall {case['wall_s']:7.1f} s  cpu {case['cpu_s']:7.1f} s  {err}  load {case['load_average'][0]:.1f}",
                  flush=True)
    if data["cases"]:
        loads = [c["load_average"][0] for c in data["cases"] if c.get("load_average")]
        if loads:
            data["load_range"] = f"{min(loads):.1f}–{max(loads):.1f}"
            OUT_JSON.write_text(json.dumps(data, indent=1))
        plot(data, args.cost)
        OUT_MD.write_text(f"Pareto front (★) by {'wall-clock' if args.cost == 'wall_s' else 'CPU'} time; machine: "
                          f"{data['machine']['cpu']}, {data['machine']['cores_usable']} cores, load "
                          f"{data.get('load_range', '?')}.\n\n" + table(data, args.cost))
        print(f"wrote {OUT_JSON}, {OUT_PNG}, {OUT_MD}")


if __name__ == "__main__":
    main()
