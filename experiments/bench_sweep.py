"""Throughput of a vmapped batch of 8 σ¹ʷ values against the same 8 runs one after another.

    python experiments/bench_sweep.py [--inv-dx 15] [--t-end 0.6] [--repeats 2]

Three ways to run the same 8 simulations (sessile drop, σ¹ʷ = 0 ... 0.8):
  sequential  `sphjax.simulate` for each member in turn;
  sweep       `sphjax.sweep` (rebuild decided for the batch outside the vmapped body);
  naive vmap  the plain step vmapped (jax-md's skin test inside vmap: lax.cond -> select, the
              rebuild is computed every step), for comparison.
Compilation is excluded (each variant runs once before it is timed); the timed repeats of
sequential and sweep alternate (the load of a shared machine drifts); the best of ``repeats``.
Every sweep member is checked against its sequential run. Writes
experiments/results/sweep_bench.json (with the machine description and its load average).
"""
from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)  # the scenes are float64 (sphjax leaves the choice to the program)

import argparse
import json
import os
import pathlib
import platform
import time

import jax.numpy as jnp
import numpy as np

import sphjax
from sphjax.engine import rollout
from sphjax.derivatives.batching import batch_params, sweep
from sphjax.engine import allocate_batch
from sphjax.integrate import initial_state

OUT = pathlib.Path(__file__).parent / "results" / "sweep_bench.json"


def machine() -> dict:
    return {"cpu": platform.processor() or platform.machine(), "system": platform.system(),
            "cores": os.cpu_count(), "devices": [str(d) for d in jax.devices()], "jax": jax.__version__,
            "load_average_1_5_15": list(os.getloadavg())}


def naive_runner(scene, n_steps, values):
    """vmap of the plain rollout step (jax-md's lax.cond under vmap)."""
    model = scene.model
    roll = rollout.make_rollout(model, n_steps, chunk=n_steps, checkpoint=False)
    pb, B = batch_params(scene.params, sigma_1w=values)
    nbrs = allocate_batch(model, jnp.broadcast_to(scene.state.position, (B,) + scene.state.position.shape))
    states = jax.vmap(lambda n, p: initial_state(scene.state, n, scene.particles, p, model))(nbrs, pb)
    fn = jax.jit(jax.vmap(roll, in_axes=(0, 0, None, 0)))
    return lambda: jax.block_until_ready(fn(states, nbrs, scene.particles, pb))


def best_of(fn, repeats):
    fn()  # compile / warm up
    times = []
    for _ in range(repeats):
        started = time.time()
        fn()
        times.append(time.time() - started)
    return min(times), times


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--inv-dx", type=int, default=15)
    ap.add_argument("--t-end", type=float, default=0.6)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--no-naive", action="store_true")
    args = ap.parse_args()
    scene = sphjax.scenes.sessile_drop(dx=1.0 / args.inv_dx, box_width=2.0, box_height=1.0)
    values = np.linspace(0.0, 0.8, args.batch)
    n_records = 4
    data = {"machine": machine(), "scene": {"name": "sessile_drop", "inv_dx": args.inv_dx, "n": scene.particles.n,
                                             "dt": float(scene.params.dt)},
            "t_end": args.t_end, "batch": args.batch, "sigma_1w": values.tolist()}

    singles = {}

    def sequential():
        for v in values:
            singles[float(v)] = sphjax.simulate(scene.replace(params=scene.params.replace(sigma_1w=float(v))),
                                                args.t_end, n_records=n_records, progress=False)

    box = {}

    def batched():
        box["res"] = sweep(scene, args.t_end, n_records=n_records, progress=False, sigma_1w=jnp.asarray(values))

    # compile both, then alternate the timed repeats (the machine's load drifts)
    sequential()
    batched()
    all_seq, all_batch = [], []
    for _ in range(args.repeats):
        for fn, times in ((sequential, all_seq), (batched, all_batch)):
            started = time.time()
            fn()
            times.append(time.time() - started)
    t_seq, t_batch = min(all_seq), min(all_batch)
    res = box["res"]
    steps = res.stats["steps"]
    diffs = [float(np.abs(np.asarray(res.state.position[i]) - np.asarray(singles[float(v)].state.position)).max())
             for i, v in enumerate(values)]
    data.update({"steps": steps, "sequential_s": t_seq, "sequential_all_s": all_seq, "sweep_s": t_batch,
                 "sweep_all_s": all_batch, "throughput_ratio_sweep_over_sequential": t_seq / t_batch,
                 "ms_per_member_step": {"sequential": 1e3 * t_seq / (steps * args.batch),
                                        "sweep": 1e3 * t_batch / (steps * args.batch)},
                 "sweep_rebuild_steps": res.stats["rebuild_steps"], "member_rebuilds": res.stats["rebuilds"],
                 "max_position_difference_member_vs_single": max(diffs)})
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(json.dumps(data, indent=1))
    print(json.dumps({k: v for k, v in data.items() if k not in ("sigma_1w",)}, indent=1), flush=True)
    if not args.no_naive:
        t_naive, all_naive = best_of(naive_runner(scene, steps, values), args.repeats)
        data.update({"naive_vmap_s": t_naive, "naive_vmap_all_s": all_naive,
                     "naive_over_sweep_time": t_naive / t_batch,
                     "ms_per_member_step_naive": 1e3 * t_naive / (steps * args.batch)})
    data["machine"]["load_average_after"] = list(os.getloadavg())
    OUT.write_text(json.dumps(data, indent=1))
    print("naive vmap:", data.get("naive_vmap_s"), "ratio naive/sweep:", data.get("naive_over_sweep_time"))


if __name__ == "__main__":
    main()
