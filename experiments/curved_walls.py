"""Drops on walls that are not the lattice's floor: a flat wall inclined at α, a fibre and a pipe.

Cases (σ¹² = 1, no gravity, area 0.5, the default Δx = 1/30):
  incline-T-aA   `inclined_drop` at the Young angle T = 60, 90, 120° on a wall at α = 0, 15, 30,
                 45°, from the 1 × 0.5 rectangle (α = 0 is the flat sessile drop in a closed box);
  fibre-T-rR, pipe-T-rR   `drop_on_cylinder` on a fibre / in a pipe of radius R = 0.5, 1 at
                 T = 60, 120°, from the 90° lens of the same area ("cap90").
Wall tensions σ¹ʷ = 0.75 − cos T/2, σ²ʷ = 0.75 + cos T/2 (experiments/angle_range.py).

Each run records the contact angles against the local wall normal (both sides and their mean),
the drop height, the wetted length and, at every record, the deepest penetration of a fluid
particle into the solid, max φ(x_i) over the fluid (φ the solid's signed distance; < 0: none).
The summary averages the last quarter of the run and sets it beside the exact equilibrium
(`theory.circular_cap` rotated with the wall, `theory.drop_on_circle`); drop_height, the largest
distance −φ from the wall, is set beside the theory's height, or beside R_c in a pipe where the
drop reaches past the centre ("wall_distance_theory"). Cost: ms per step of each
scene and of a flat sessile drop with the same number of particles (`sessile_drop` on a channel
of height 1 and the width that matches the count), timed alike (`ms_per_step`: the jitted chunk of
`--time-steps` steps, best of 3 after a warm-up).

The lattice cut by a wall that is no lattice line leaves fluid particles closer to the wall than
Δx/2, whose summation density at t = 0 is off by up to ~20 %: `simulate`'s density check allows
for the start's own error (``--max-density-error`` sets a fixed bound instead; stored with each case).

Writes experiments/results/curved_walls.json (summaries and the recorded series, no particle
histories; reruns replace their cases) and curved_walls.png.

    python experiments/curved_walls.py                           # every case, Δx = 1/30, t_end 10
    python experiments/curved_walls.py --cases 'incline-*' --dx 20 --t-end 5
    python experiments/curved_walls.py --cases fibre-60-r0.5 --t-end 0.05 --time-steps 5   # smoke test
    python experiments/curved_walls.py --plot
"""
from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)

import argparse
import fnmatch
import json
import math
import pathlib
import sys
import time

import jax.numpy as jnp
import numpy as np

import sphjax
from sphjax import engine, failures
from sphjax.scenes.cylinder import drop_on_cylinder
from sphjax.scenes.inclined import inclined_drop

HERE = pathlib.Path(__file__).parent
sys.path.insert(0, str(HERE))
from _machine import machine_info  # noqa: E402
from _runs import simulate_kept, wall_tensions  # noqa: E402

OUT = HERE / "results" / "curved_walls.json"
AREA = 0.5
INCLINE_ANGLES, INCLINES = (60, 90, 120), (0, 15, 30, 45)
CIRCLE_ANGLES, RADII = (60, 120), (0.5, 1.0)
SERIES = ("contact_angle", "contact_angles", "drop_height", "wetted_length", "penetration", "kinetic_energy")


def all_cases() -> dict:
    """{name: (builder, keywords)} of every case."""
    cases = {}
    for theta in INCLINE_ANGLES:
        for alpha in INCLINES:
            cases[f"incline-{theta}-a{alpha}"] = (inclined_drop, {"incline": float(alpha), "theta": theta})
    for kind in ("fibre", "pipe"):
        for theta in CIRCLE_ANGLES:
            for radius in RADII:
                cases[f"{kind}-{theta}-r{radius:g}"] = (drop_on_cylinder, {"wall_radius": radius, "area": AREA,
                                                                           "concave": kind == "pipe", "theta": theta})
    return cases


def build(name: str, inv_dx: int):
    builder, kw = all_cases()[name]
    kw = dict(kw)
    s1w, s2w = wall_tensions(kw.pop("theta"))
    return builder(**kw, sigma_1w=s1w, sigma_2w=s2w, dx=1.0 / inv_dx)


def penetration(state, scene):
    """The deepest fluid particle in the solid: max over the fluid of φ(x) (< 0: none inside)."""
    phi = scene.walls.signed_distance(state.position)
    return jnp.max(jnp.where(jnp.asarray(scene.particles.is_wall), -jnp.inf, phi))


def sessile_like(n_particles: int, inv_dx: int, theta: float):
    """A flat `sessile_drop` (Δx = 1/inv_dx, the same tensions) with about ``n_particles`` particles:
    a channel of height 1 (30 fluid rows at 1/30 and the two walls' rows), its width matched to the
    count, the largest of the 1 × 0.5, ½ × ¼, … rectangles that fits."""
    dx = 1.0 / inv_dx
    rows = inv_dx + 2 * math.ceil(3.0 - 1e-9)
    nx = max(8, round(n_particles / rows))
    s1w, s2w = wall_tensions(theta)
    for size in (1.0, 0.5, 0.25, 0.125):
        try:
            return sphjax.scenes.sessile_drop(width=size, height=size / 2, box_width=nx * dx, box_height=1.0,
                                              sigma_1w=s1w, sigma_2w=s2w, dx=dx)
        except ValueError:
            continue
    raise ValueError(f"no sessile drop fits a channel of {nx} columns at dx = 1/{inv_dx}")


def ms_per_step(scene, steps: int, repeats: int = 3) -> float:
    """Wall-clock ms per step of the jitted chunk of ``steps`` guarded steps that `sphjax.simulate`
    runs (`engine.compiled_chunk`, as experiments/bench_step.py times it): compiled, run once, then
    the fastest of ``repeats`` further chunks. The guard computes its flags but never stops the chunk."""
    state, nbrs = engine.prepare(scene)
    bounds = failures.bounds(scene, failures.Limits(), 1e30)
    bounds["enabled"] = jnp.asarray(False)
    args = (scene.particles, scene.params, bounds)
    chunk = engine.compiled_chunk(scene.model, steps, scene.walls)
    out = chunk(state, nbrs, *args)
    jax.block_until_ready(out)
    best = math.inf
    for _ in range(repeats):
        started = time.perf_counter()
        out = chunk(out["state"], out["nbrs"], *args)
        jax.block_until_ready(out)
        best = min(best, time.perf_counter() - started)
    return 1e3 * best / steps


def late_stats(t, values):
    """Mean and standard deviation over the last quarter of the run (per column for [T, k] series)."""
    v = np.asarray(values)[t >= 0.75 * t[-1]]
    return np.mean(v, axis=0).tolist(), np.std(v, axis=0).tolist()


def summary(scene, h: dict) -> dict:
    t = np.asarray(h["t"])
    info = scene.info
    ref = info["theory"]
    out = {"young_angle": info["young_angle"], "area": info["area"]}
    for key in ("contact_angle", "contact_angles", "drop_height", "wetted_length", "kinetic_energy"):
        if key in h:
            mean, std = late_stats(t, h[key])
            out[key], out[key + "_std"] = mean, std
    out["height_theory"] = ref["height"]
    # drop_height is the largest distance from the wall, −φ_s: in a pipe at most R_c (the drop past the centre)
    out["wall_distance_theory"] = min(ref["height"], info["wall_radius"]) if info.get("concave") else ref["height"]
    out["wetted_length_theory"] = ref["base"] if "base" in ref else ref["wetted_length"]
    out["max_penetration"] = float(np.max(h["penetration"]))
    out["max_penetration_dx"] = out["max_penetration"] / scene.model.dx
    return out


def run_case(name: str, inv_dx: int, t_end: float, n_records: int, time_steps: int,
             max_density_error: float | None = None) -> dict:
    scene = build(name, inv_dx)
    result, failed, wall = simulate_kept(scene, t_end, n_records=n_records, progress=False,
                                         max_density_error=max_density_error, observables={"penetration": penetration})
    h = {k: np.asarray(v) for k, v in result.history.items()}
    case = {"case": name, "dx": 1.0 / inv_dx, "t_end": float(h["t"][-1]), "failed": failed,
            "max_density_error": max_density_error,
            "n_particles": scene.particles.n, "n_fluid": scene.info["n_fluid"], "n_wall": scene.info["n_wall"],
            "steps": result.stats["steps"], "wall_time_s": wall, "kwargs": scene.info["kwargs"],
            "theory": scene.info["theory"], "summary": summary(scene, h),
            "series": {"t": h["t"].tolist(), **{k: h[k].tolist() for k in SERIES if k in h}}}
    if time_steps:
        reference = sessile_like(scene.particles.n, inv_dx, scene.info["young_angle"])
        case["ms_per_step"] = ms_per_step(scene, time_steps)
        case["ms_per_step_sessile"] = ms_per_step(reference, time_steps)
        case["n_particles_sessile"] = reference.particles.n
    return case


def plot(data: dict):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax, bx, cx) = plt.subplots(1, 3, figsize=(15, 4.2))
    cases = data["cases"]
    for inv in sorted({round(1 / c["dx"]) for c in cases}):
        for theta, marker in zip(INCLINE_ANGLES, "o^s"):
            cs = sorted((c for c in cases if c["case"].startswith(f"incline-{theta}-") and round(1 / c["dx"]) == inv),
                        key=lambda c: c["kwargs"]["incline"])
            if cs:
                ax.plot([c["kwargs"]["incline"] for c in cs],
                        [c["summary"]["contact_angle"] - c["summary"]["young_angle"] for c in cs],
                        marker + "-", label=f"θ_Y = {theta}°, 1/{inv}")
        circ = [c for c in cases if c["case"].split("-")[0] in ("fibre", "pipe") and round(1 / c["dx"]) == inv]
        if circ:
            kinds = [f"{kind}-{theta}" for kind in ("fibre", "pipe") for theta in CIRCLE_ANGLES]
            x = [kinds.index("-".join(c["case"].split("-")[:2])) + 0.1 * (inv - 25) / 5 for c in circ]
            radii = sorted({c["kwargs"]["wall_radius"] for c in circ})
            bx.plot(x, [c["summary"]["contact_angle"] - c["summary"]["young_angle"] for c in circ], "o",
                    label=f"angle − Young (°), 1/{inv}, R_c = {', '.join(f'{r:g}' for r in radii)}")
            bx.plot(x, [100 * (c["summary"]["drop_height"] / c["summary"]["wall_distance_theory"] - 1) for c in circ],
                    "x", label=f"height / theory − 1 (%), 1/{inv}")
            bx.set_xticks(range(len(kinds)), kinds)
    for c in cases:
        cx.plot(c["series"]["t"], np.asarray(c["series"]["penetration"]) / c["dx"], lw=0.8)
    ax.axhspan(-2, 2, color="0.9")
    ax.set(xlabel="wall incline α (°)", ylabel="measured − Young (°)", title="inclined wall")
    bx.axhline(0, color="k", lw=0.6)
    bx.set(title="fibre and pipe")
    cx.axhline(0, color="k", lw=0.6)
    cx.set(xlabel="t", ylabel="max φ over the fluid / Δx", title="deepest penetration (every case)")
    for a in (ax, bx):
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(OUT.with_suffix(".png"), dpi=120)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", nargs="+", default=["*"], help="case names or shell patterns (default: all)")
    ap.add_argument("--dx", type=int, default=30, help="1/dx")
    ap.add_argument("--t-end", type=float, default=10.0, help="end time (default 10)")
    ap.add_argument("--n-records", type=int, default=50)
    ap.add_argument("--time-steps", type=int, default=20, help="steps per timed chunk (0: no timing)")
    ap.add_argument("--max-density-error", type=float, default=None,
                    help="failure bound on max|ρ/ρ0 − 1| (default: the start's error + 10 δ)")
    ap.add_argument("--list", action="store_true", help="list the case names and exit")
    ap.add_argument("--plot", action="store_true", help="only redraw the figure from the JSON")
    args = ap.parse_args()
    names = [n for n in all_cases() if any(fnmatch.fnmatch(n, p) for p in args.cases)]
    if args.list:
        return print("\n".join(all_cases()))
    data = json.loads(OUT.read_text()) if OUT.exists() else {"cases": []}
    if args.plot:
        return plot(data)
    if not names:
        raise SystemExit(f"no case matches {args.cases}; --list shows them")
    data["machine"] = machine_info()
    for name in names:
        case = run_case(name, args.dx, args.t_end, args.n_records, args.time_steps, args.max_density_error)
        data = json.loads(OUT.read_text()) if OUT.exists() else data  # another run may have written meanwhile
        data["machine"] = machine_info()
        data["cases"] = [c for c in data["cases"] if (c["case"], c["dx"]) != (name, case["dx"])] + [case]
        OUT.parent.mkdir(parents=True, exist_ok=True)
        OUT.write_text(json.dumps(data, indent=1))
        s = case["summary"]
        timing = (f", {case['ms_per_step']:.1f} ms/step (sessile {case['ms_per_step_sessile']:.1f})"
                  if "ms_per_step" in case else "")
        print(f"{name} 1/dx={args.dx}: θ = {s.get('contact_angle', float('nan')):.2f}° (Young {s['young_angle']:.1f}°), "
              f"height {s.get('drop_height', float('nan')):.4f} (theory {s['wall_distance_theory']:.4f}), max penetration "
              f"{s['max_penetration_dx']:.3f} dx ({case['wall_time_s']:.0f} s){timing}"
              f"{'  FAILED' if case['failed'] else ''}", flush=True)
    plot(data)


if __name__ == "__main__":
    main()
