"""Cost of the full multi-phase step against the number of particles.

For each size and precision a fresh subprocess builds the scene, compiles the jitted chunk of K
steps that `sphjax.simulate` runs (`sphjax.engine.compiled_chunk`: velocity Verlet, neighbour update,
density, wall extrapolation, the contact-line condition (the scenes' default, the smooth image
colour), CSS surface stress, forces, and the
per-step failure checks), runs it once to warm up, then times `--repeats` further chunks and
keeps the fastest (best-of-N: the least disturbed by other processes). Reported per case:
time per step, particle-steps per second, compile time, neighbour rebuilds seen, list capacity
K, and the peak resident memory of that subprocess (resource.getrusage, so one size never
inherits another's memory). The fitted exponent p of t_step ∝ N^p over 16k–256k particles goes
into the JSON and onto the log-log chart.

Scenes: "sessile" (default; the full step: walls, contact-line condition, CSS stress;
sessile_drop on its 3 × 1.5 channel with Δx chosen for N) and "periodic" (periodic_drop, no
walls, Δx = 1/√N). The lattice start is at rest, so few rebuilds happen inside the timed chunks:
bench_terms.py measures the rebuild cost and how often a real run rebuilds.

    python experiments/bench_step.py                                # 4k … 256k, f32 and f64
    python experiments/bench_step.py --sizes 4k 16k 64k 256k 1M --scenes sessile periodic
    python experiments/bench_step.py --threads 1                    # pinned to one core
"""
from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)  # the scenes are float64 (sphjax leaves the choice to the program)

import argparse
import json
import math
import os
import pathlib
import subprocess
import sys
import time

HERE = pathlib.Path(__file__).parent
sys.path.insert(0, str(HERE))
from _machine import machine_info, max_rss_mb, pin_to_one_core, proc_times  # noqa: E402

RESULTS = HERE / "results"
FIT_RANGE = (16_000, 270_000)


def parse_size(s: str) -> int:
    s = s.strip().lower()
    mult = {"k": 1_000, "m": 1_000_000}.get(s[-1], 1)
    return int(float(s[:-1] if s[-1] in "km" else s) * mult) if mult != 1 else int(s)


def build_scene(kind: str, n_target: int, dtype: str):
    import sphjax
    if kind == "sessile":  # 3 × 1.5 fluid channel + 6 wall rows; 1.5/Δx must be whole: even 1/Δx
        inv = max(10, 2 * round(math.sqrt(n_target / 4.5) / 2))
        return sphjax.scenes.sessile_drop(dx=1.0 / inv, dtype=dtype, box_width=3.0, box_height=1.5), inv
    if kind == "periodic":
        inv = max(16, round(math.sqrt(n_target)))
        return sphjax.scenes.periodic_drop(dx=1.0 / inv, dtype=dtype), inv
    raise ValueError(f"unknown scene {kind!r}")


def steps_for(n: int) -> int:
    """Steps per timed chunk when --steps 0 is given: about 0.3–1 s of work, at least 4 steps."""
    return int(min(40, max(4, round(4e5 / n))))


def child(kind: str, n_target: int, dtype: str, repeats: int, steps: int | None, threads: int):
    if threads == 1:
        pin_to_one_core()
    import importlib

    import jax
    import jax.numpy as jnp

    sim = importlib.import_module("sphjax.engine")
    from sphjax import failures

    load_before = os.getloadavg()
    scene, inv = build_scene(kind, n_target, dtype)
    n = scene.particles.n
    k = steps or steps_for(n)
    t0 = time.perf_counter()
    state, nbrs = sim.prepare(scene)
    jax.block_until_ready(state)
    prepare_s = time.perf_counter() - t0
    bounds = failures.bounds(scene, failures.Limits(), 1e30)
    bounds["enabled"] = jnp.asarray(True)
    args = (scene.particles, scene.params, bounds)
    chunk = sim.compiled_chunk(scene.model, k, scene.walls)
    t0 = time.perf_counter()
    compiled = chunk.lower(state, nbrs, *args).compile()
    compile_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    out = compiled(state, nbrs, *args)
    jax.block_until_ready(out)
    first_s = time.perf_counter() - t0
    times, cpu, user, rebuilds, overflow = [], [], [], int(out["rebuilds"]), bool(out["overflow"])
    for _ in range(repeats):
        t0, (u0, s0) = time.perf_counter(), proc_times()
        out = compiled(out["state"], out["nbrs"], *args)
        jax.block_until_ready(out)
        times.append(time.perf_counter() - t0)
        u1, s1 = proc_times()
        cpu.append(u1 - u0 + s1 - s0)
        user.append(u1 - u0)
        rebuilds += int(out["rebuilds"])
        overflow |= bool(out["overflow"])
    best = min(times) / k
    return {"scene": kind, "inv_dx": inv, "n_particles": n, "n_fluid": int(scene.info["n_fluid"]), "dtype": dtype,
            "threads": threads, "steps_per_chunk": k, "repeats": repeats, "capacity_K": int(nbrs.idx.shape[1]),
            "t_step_s": best, "t_step_median_s": sorted(times)[len(times) // 2] / k,
            "cpu_per_step_s": min(cpu) / k, "user_per_step_s": min(user) / k, "cpu_per_wall": sum(cpu) / sum(times),
            "particle_steps_per_s": n / best, "compile_s": compile_s, "first_chunk_s": first_s,
            "prepare_s": prepare_s, "rebuilds": rebuilds, "steps_timed": k * (repeats + 1), "overflow": overflow,
            "failed": bool(out["failed"]), "max_rss_mb": max_rss_mb(),
            "load_before": list(load_before), "load_after": list(os.getloadavg())}


def fit_exponent(cases: list[dict], key: str = "t_step_s") -> dict | None:
    import numpy as np
    sel = [c for c in cases if FIT_RANGE[0] <= c["n_particles"] <= FIT_RANGE[1] and c.get(key)]
    if len(sel) < 2:
        return None
    x, y = np.log([c["n_particles"] for c in sel]), np.log([c[key] for c in sel])
    p, logc = np.polyfit(x, y, 1)
    return {"p": float(p), "c": float(math.exp(logc)), "n_min": int(min(np.exp(x))), "n_max": int(max(np.exp(x))),
            "points": len(sel)}


def all_fits(data: dict) -> dict:
    """Exponent fits over 16k–256k for each scene/dtype/threads group, of the wall time per step
    and of the CPU time per step (all threads; the steadier one on a shared machine)."""
    fits = {}
    for g in sorted({(c["scene"], c["dtype"], c["threads"]) for c in data["cases"]}):
        sel = [c for c in data["cases"] if (c["scene"], c["dtype"], c["threads"]) == g]
        for key, suffix in (("t_step_s", ""), ("cpu_per_step_s", "/cpu")):
            fit = fit_exponent(sel, key)
            if fit:
                fits["/".join(map(str, g)) + suffix] = fit
    return fits


def plot(data: dict, path: pathlib.Path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6))
    for ax, (key, suffix, what) in zip(axes, (("t_step_s", "", "wall-clock time per step"),
                                              ("cpu_per_step_s", "/cpu", "CPU time per step (all threads)"))):
        _panel(ax, data, key, suffix, what)
    m = data["machine"]
    fig.suptitle(f"sphjax full step — {m['cpu']}, {m['cores_usable']} cores, jax {m['jax']}, "
                 f"load average {data['load_range']} (dotted: fit over 16k–256k)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def _panel(ax, data, key, suffix, what):
    import numpy as np
    groups = sorted({(c["scene"], c["dtype"], c["threads"]) for c in data["cases"]})
    for i, g in enumerate(groups):
        sel = sorted([c for c in data["cases"] if (c["scene"], c["dtype"], c["threads"]) == g and c.get(key)],
                     key=lambda c: c["n_particles"])
        if not sel:
            continue
        n = np.array([c["n_particles"] for c in sel])
        t = np.array([c[key] for c in sel]) * 1e3
        fit = data["fits"].get("/".join(map(str, g)) + suffix)
        lab = f"{g[0]}, {g[1]}" + (", 1 thread" if g[2] == 1 else "")
        if fit:
            lab += f"  (p = {fit['p']:.3f})"
        line, = ax.loglog(n, t, "o-", color=f"C{i}", label=lab)
        if fit:
            nn = np.array([fit["n_min"], fit["n_max"]])
            ax.loglog(nn, fit["c"] * nn ** fit["p"] * 1e3, ":", color=line.get_color(), lw=2)
    ref = [c for c in data["cases"] if c.get(key) and FIT_RANGE[0] <= c["n_particles"]]
    if ref:
        c0 = min(ref, key=lambda c: (c["n_particles"], c[key]))
        nn = np.array([c0["n_particles"], max(c["n_particles"] for c in data["cases"])])
        ax.loglog(nn, c0[key] * 1e3 * nn / c0["n_particles"], "k--", lw=0.8, label="∝ N")
    ax.set_xlabel("particles N")
    ax.set_ylabel(f"{what} (ms), best of repeats")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", nargs="+", default=["4k", "16k", "64k", "256k"], help="target particle counts")
    ap.add_argument("--dtypes", nargs="+", default=["float32", "float64"])
    ap.add_argument("--scenes", nargs="+", default=["sessile"], choices=["sessile", "periodic"])
    ap.add_argument("--repeats", type=int, default=3, help="timed chunks per case (the fastest counts)")
    ap.add_argument("--steps", type=int, default=10, help="steps per timed chunk, the same at every size: XLA:CPU "
                    "faults in its buffers once per call, so a fixed chunk length keeps that share the same")
    ap.add_argument("--threads", type=int, default=0, choices=[0, 1], help="1: pin each case to one core")
    ap.add_argument("--out", default=str(RESULTS / "bench_step.json"))
    ap.add_argument("--plot", action="store_true", help="only redraw the PNG from the JSON")
    ap.add_argument("--child", nargs=3, metavar=("SCENE", "N", "DTYPE"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print("RESULT " + json.dumps(child(args.child[0], int(args.child[1]), args.child[2], args.repeats,
                                           args.steps, args.threads)), flush=True)
        return
    out = pathlib.Path(args.out)
    if args.plot:
        data = json.loads(out.read_text())
        data["fits"] = all_fits(data)
        out.write_text(json.dumps(data, indent=1))
        plot(data, out.with_suffix(".png"))
        return
    RESULTS.mkdir(exist_ok=True)
    data = {"what": "full multi-phase step, time per step after compilation (best of repeats)",
            "machine": machine_info(), "cases": [], "fits": {}, "errors": []}
    loads = [os.getloadavg()[0]]
    for kind in args.scenes:
        for size in args.sizes:
            for dtype in args.dtypes:
                cmd = [sys.executable, __file__, "--child", kind, str(parse_size(size)), dtype,
                       "--repeats", str(args.repeats), "--threads", str(args.threads)]
                cmd += ["--steps", str(args.steps)]
                proc = subprocess.run(cmd, capture_output=True, text=True)
                lines = [l for l in proc.stdout.splitlines() if l.startswith("RESULT ")]
                if proc.returncode != 0 or not lines:
                    err = (proc.stderr or proc.stdout).strip().splitlines()[-3:]
                    data["errors"].append({"scene": kind, "size": size, "dtype": dtype, "returncode": proc.returncode,
                                           "tail": err})
                    print(f"{kind} {size} {dtype}: FAILED (rc {proc.returncode}) {' | '.join(err)}", flush=True)
                    continue
                case = json.loads(lines[-1][7:])
                data["cases"].append(case)
                loads += [case["load_before"][0], case["load_after"][0]]
                print(f"{kind:8s} N={case['n_particles']:8d} {dtype}: {1e3 * case['t_step_s']:9.2f} ms/step "
                      f"{case['particle_steps_per_s']:10.3g} particle-steps/s  cpu {1e3 * case['cpu_per_step_s']:8.2f} ms  compile {case['compile_s']:6.1f} s  "
                      f"RSS {case['max_rss_mb']:7.0f} MiB  K={case['capacity_K']}  rebuilds {case['rebuilds']}"
                      f"/{case['steps_timed']}  load {case['load_before'][0]:.1f}", flush=True)
                data["load_range"] = f"{min(loads):.1f}–{max(loads):.1f}"
                out.write_text(json.dumps(data, indent=1))
    data["fits"] = all_fits(data)
    for name, fit in data["fits"].items():
        print(f"{name}: time per step ∝ N^{fit['p']:.3f} over {fit['n_min']}–{fit['n_max']} ({fit['points']} sizes)")
    data["machine"]["load_average_end"] = list(os.getloadavg())
    data["load_range"] = f"{min(loads):.1f}–{max(loads + [os.getloadavg()[0]]):.1f}"
    out.write_text(json.dumps(data, indent=1))
    plot(data, out.with_suffix(".png"))
    print(f"wrote {out} and {out.with_suffix('.png')}")


if __name__ == "__main__":
    main()
