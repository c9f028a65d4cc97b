"""Side by side: PySPH's square-droplet example (scheme adami_stress) and sphjax's square_drop,
same particle count, same Δx, same number of steps, measured in the same run. Run by hand (not
in CI): PySPH is compiled from its published sources and takes minutes to install.

    python experiments/bench_vs_pysph.py --install      # make the PySPH venv, then benchmark
    python experiments/bench_vs_pysph.py                 # benchmark (PySPH venv already made)
    python experiments/bench_vs_pysph.py --skip-pysph    # only our side

PySPH is used as published and unmodified (`pip install pysph`, 1.0b2 at the time of writing):
its example `pysph.examples.surface_tension.square_droplet` hard-codes Δx = 0.0125 (6 400
particles) as module constants, so the driver here imports the example module, sets its
resolution constants (dx, h0 = 1.3 Δx, the particle volume, the time step that depends on h0)
to Δx = 1/120 before building the application, and runs it with `--scheme adami_stress
--max-steps S --disable-output` in one thread (OMP_NUM_THREADS=1, no --openmp). Its time per
step is its own "Run took" (the integration loop, setup and code generation excluded) / S.
PySPH integrates with a predictor-corrector (one force evaluation per step), like our
velocity Verlet.

Our side: `sphjax.scenes.square_drop(dx=1/120)` (14 400 particles, periodic), the full step of
`sphjax.simulate` (compiled chunk incl. failure checks), best of repeated chunks, for h = 1.3 Δx
(PySPH's kernel support: the same neighbour count) and our default h = Δx, each on one core
(pinned) and on all cores. If PySPH cannot be run, the brief's reference figure (PySPH ~0.09 s
per step at 14 400 particles, one thread, on this machine type) is printed and stored, clearly
labelled as a reference and not a measurement.
"""
from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)  # the scenes are float64 (sphjax leaves the choice to the program)

import argparse
import json
import os
import pathlib
import re
import subprocess
import sys
import tempfile
import time

HERE = pathlib.Path(__file__).parent
sys.path.insert(0, str(HERE))
from _machine import machine_info, max_rss_mb, pin_to_one_core, write_results  # noqa: E402

RESULTS = HERE / "results"
DEFAULT_VENV = pathlib.Path.home() / ".cache" / "sphjax-pysph-venv"
REFERENCE_PYSPH_S_PER_STEP = 0.09  # the brief's figure: PySPH 1.0b2, adami_stress, 14 400 particles, 1 thread

PYSPH_DRIVER = r"""
import sys, time, json
import pysph
import pysph.examples.surface_tension.square_droplet as ex
inv, steps, outdir = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
# the example's resolution constants, recomputed exactly as the module computes them
ex.dx = ex.dy = 1.0 / inv
ex.dxb2 = ex.dyb2 = 0.5 * ex.dx
ex.volume = ex.dx * ex.dx
ex.h0 = ex.hdx * ex.dx
ex.epsilon = 0.01 / ex.h0
ex.dt_cfl = 0.25 * ex.h0 / (1.1 * ex.c0)
ex.dt_viscous = 0.125 * ex.h0**2 / ex.nu
ex.dt = 0.9 * min(ex.dt_cfl, ex.dt_viscous, ex.dt_force)
app = ex.SquareDroplet()
t0 = time.perf_counter()
app.run(["--scheme", "adami_stress", "--max-steps", str(steps), "--disable-output", "-d", outdir,
         "--pfreq", "100000000"])
total = time.perf_counter() - t0
pa = app.particles[0]
n = int((pa.get("tag") == 0).sum())  # real particles (periodic ghosts excluded)
print("PYSPH " + json.dumps({"version": pysph.__version__, "n_particles": n, "n_with_ghosts":
                             int(pa.get_number_of_particles()), "dt": ex.dt, "h_over_dx": ex.hdx, "total_s": total}))
"""


def install(venv: pathlib.Path) -> None:
    """A fresh venv with PySPH from PyPI (compiles its Cython sources: several minutes)."""
    py = sys.executable
    steps = [[py, "-m", "venv", str(venv)],
             [str(venv / "bin" / "pip"), "install", "-U", "pip", "setuptools", "wheel"],
             [str(venv / "bin" / "pip"), "install", "numpy<2.3", "cython", "mako"],
             [str(venv / "bin" / "pip"), "install", "pysph"]]
    for cmd in steps:
        print("+ " + " ".join(cmd), flush=True)
        t0 = time.time()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-25:])
            raise RuntimeError(f"PySPH install step failed ({' '.join(cmd)}), rc {proc.returncode}:\n{tail}")
        print(f"  done in {time.time() - t0:.0f} s", flush=True)


def run_pysph(venv: pathlib.Path, inv: int, steps: int) -> dict:
    py = venv / "bin" / "python"
    if not py.exists():
        raise RuntimeError(f"no PySPH venv at {venv} (run with --install)")
    env = dict(os.environ, OMP_NUM_THREADS="1")
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        proc = subprocess.run([str(py), "-c", PYSPH_DRIVER, str(inv), str(steps), tmp], capture_output=True,
                              text=True, env=env, cwd=tmp)
        wall = time.perf_counter() - t0
    text = proc.stdout + proc.stderr
    if proc.returncode != 0:
        raise RuntimeError("PySPH run failed:\n" + "\n".join(text.strip().splitlines()[-20:]))
    info = json.loads([l for l in proc.stdout.splitlines() if l.startswith("PYSPH ")][-1][6:])
    run_took = re.findall(r"Run took:\s*([0-9.eE+-]+)\s*secs", text)
    setup_took = re.findall(r"Setup took:\s*([0-9.eE+-]+)\s*secs", text)
    if not run_took:
        raise RuntimeError("PySPH did not print 'Run took':\n" + "\n".join(text.strip().splitlines()[-20:]))
    info.update(steps=steps, run_s=float(run_took[-1]), setup_s=float(setup_took[-1]) if setup_took else None,
                s_per_step=float(run_took[-1]) / steps, process_wall_s=wall, threads=1)
    return info


def ours_child(inv: int, h_factor: float, dtype: str, steps: int, repeats: int, threads: int) -> dict:
    if threads == 1:
        pin_to_one_core()
    import importlib

    import jax
    import jax.numpy as jnp

    import sphjax
    sim = importlib.import_module("sphjax.engine")
    from sphjax import failures
    scene = sphjax.scenes.square_drop(dx=1.0 / inv, h_factor=h_factor, dtype=dtype)
    state, nbrs = sim.prepare(scene)
    bounds = failures.bounds(scene, failures.Limits(), 1e30)
    bounds["enabled"] = jnp.asarray(True)
    chunk = sim.compiled_chunk(scene.model, steps, scene.walls)
    t0 = time.perf_counter()
    out = chunk(state, nbrs, scene.particles, scene.params, bounds)
    jax.block_until_ready(out)
    first = time.perf_counter() - t0
    times, cpu, rebuilds = [], [], int(out["rebuilds"])
    for _ in range(repeats):  # each chunk continues the run: `steps` more steps of the same simulation
        t0, c0 = time.perf_counter(), time.process_time()
        out = chunk(out["state"], out["nbrs"], scene.particles, scene.params, bounds)
        jax.block_until_ready(out)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        rebuilds += int(out["rebuilds"])
    return {"n_particles": scene.particles.n, "h_over_dx": h_factor, "dtype": dtype, "threads": threads,
            "steps": steps, "repeats": repeats, "s_per_step": min(times) / steps,
            "s_per_step_median": sorted(times)[len(times) // 2] / steps, "cpu_s_per_step": min(cpu) / steps,
            "compile_and_first_chunk_s": first, "capacity_K": int(nbrs.idx.shape[1]), "rebuilds": rebuilds,
            "failed": bool(out["failed"]), "max_rss_mb": max_rss_mb(), "dt": float(scene.params.dt)}


def run_ours(inv, h_factor, dtype, steps, repeats, threads) -> dict:
    cmd = [sys.executable, __file__, "--child", str(inv), str(h_factor), dtype, str(steps), str(repeats), str(threads)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    lines = [l for l in proc.stdout.splitlines() if l.startswith("OURS ")]
    if proc.returncode != 0 or not lines:
        raise RuntimeError("our side failed:\n" + "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-15:]))
    return json.loads(lines[-1][5:])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--install", action="store_true", help="create the PySPH venv first (pip install pysph)")
    ap.add_argument("--venv", default=str(DEFAULT_VENV))
    ap.add_argument("--inv-dx", type=int, default=120, help="1/Δx (box 1: 120 -> 14 400 particles)")
    ap.add_argument("--steps", type=int, default=20, help="steps of each timed run (PySPH and each of our chunks)")
    ap.add_argument("--repeats", type=int, default=3, help="our timed chunks (best counts)")
    ap.add_argument("--dtypes", nargs="+", default=["float64", "float32"])
    ap.add_argument("--skip-pysph", action="store_true")
    ap.add_argument("--out", default=str(RESULTS / "bench_vs_pysph.json"))
    ap.add_argument("--child", nargs=6, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        inv, hf, dtype, steps, repeats, threads = args.child
        print("OURS " + json.dumps(ours_child(int(inv), float(hf), dtype, int(steps), int(repeats), int(threads))))
        return
    venv = pathlib.Path(args.venv)
    data = {"machine": machine_info(), "inv_dx": args.inv_dx, "steps": args.steps, "pysph": None, "ours": [],
            "reference": {"pysph_s_per_step": REFERENCE_PYSPH_S_PER_STEP,
                          "note": "the brief's figure for PySPH 1.0b2 adami_stress, 14 400 particles, one thread, "
                                  "on this machine type: a reference, NOT measured in this run"}}
    if args.install:
        try:
            install(venv)
        except RuntimeError as err:
            data["pysph_error"] = str(err)
            print(err, flush=True)
    if not args.skip_pysph and "pysph_error" not in data:
        try:
            print(f"PySPH square_droplet adami_stress, 1/dx = {args.inv_dx}, {args.steps} steps, 1 thread ...", flush=True)
            data["pysph"] = run_pysph(venv, args.inv_dx, args.steps)
            data["pysph"]["load_after"] = list(os.getloadavg())
            p = data["pysph"]
            print(f"  PySPH {p['version']}: N = {p['n_particles']}, {p['s_per_step']:.4f} s/step "
                  f"({p['n_particles'] / p['s_per_step']:.3g} particle-steps/s), setup {p['setup_s']} s", flush=True)
        except RuntimeError as err:
            data["pysph_error"] = str(err)
            print(err, flush=True)
    for threads in (1, 0):
        for hf in (1.3, 1.0):
            for dtype in args.dtypes:
                r = run_ours(args.inv_dx, hf, dtype, args.steps, args.repeats, threads)
                r["load_after"] = list(os.getloadavg())
                data["ours"].append(r)
                print(f"  sphjax h={hf}Δx {dtype} {'1 core' if threads == 1 else 'all cores'}: N = {r['n_particles']}, "
                      f"{r['s_per_step']:.4f} s/step ({r['n_particles'] / r['s_per_step']:.3g} particle-steps/s), "
                      f"K = {r['capacity_K']}", flush=True)
    ref = data["pysph"]["s_per_step"] if data["pysph"] else REFERENCE_PYSPH_S_PER_STEP
    label = "measured in this run" if data["pysph"] else "REFERENCE figure (not measured here)"
    data["ratio_basis"] = label
    print(f"\nspeed-up over PySPH ({label}: {ref:.4f} s/step):")
    for r in data["ours"]:
        r["speedup_vs_pysph"] = ref / r["s_per_step"]
        print(f"  h={r['h_over_dx']}Δx {r['dtype']} {'1 core   ' if r['threads'] == 1 else 'all cores'}: "
              f"{r['speedup_vs_pysph']:.2f}×")
    write_results(args.out, data)


if __name__ == "__main__":
    main()
