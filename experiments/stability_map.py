"""Stability map: where the sessile-drop and periodic-drop setups run stable, fail, or run but miss.

One-at-a-time sweeps around a default point (not a full grid), short runs:

    parameter        values                         applies to
    dt_factor        0.25 0.5 1 2 4 (+ 8 16)        all (dt = dt_factor · dt_stable; > 1 needs allow_unstable_dt;
                                                    8 and 16 bracket the limit the runs show, they cost little)
    chi_multiple     0 0.5 1 2 4                    all (χ = m · 0.23 σ/Δx, passed as chi=...; the
                                                    default point uses the scene's χ rule, ≈ 2.6–2.9 ×)
    density_ratio    1 10 100 1000                  periodic drop (heavy drop: rho_drop = r, rho_ambient = 1)
    viscosity_ratio  1 10 100                       all (η_drop = 0.1, η_ambient = 0.1/r: the larger
                                                    viscosity, hence the viscous criterion, stays the default's)
    dx               1/10 1/15 1/20                 all

Scenes: ``sessile_image`` — `sessile_drop(dx=1/15, box_width=2, box_height=1, σ¹ʷ = 1, σ²ʷ = 0.5)`
(Young 120°, image method, the scene's default wall stress); ``sessile_none`` — the same with
``contact_line="original"`` (the original method; sweeps dt and χ only, the parameters the method
changes most, to keep the script short); ``periodic`` — `periodic_drop(dx=1/20)`. The sessile
drop's dt_factor 0.25 is left to ``--full`` (4× the default's steps; see SCENES).

Classes (`classify`):
  unstable    `simulate` raised `SimulationError` — a non-finite value, a particle outside the
              domain or inside a wall (φ > 0 of the scene's walls, `Scene.walls`), the
              density error max|ρ/ρ0 − 1| above DENSITY_BOUND, or a kinetic-energy blow-up — at any
              step; its cause and time are recorded. A wall-penetration failure is re-run with a
              tolerance of WALL_MARGIN_RERUN = dx/4 (``graze_check``) to tell a particle that grazes
              the wall surface from one that goes on into the wall.
  inaccurate  the run finished but the measured value is off: periodic drop |Δp/(σ/R) − 1| >
              LAPLACE_BOUND (R = info["radius_discrete"], Δp = `observables.laplace_jump`);
              sessile drop |θ − θ_Young| > ANGLE_BOUND (θ = `observables.contact_angle`). Both
              are averaged over the snapshots of the last quarter of the run.
  stable      neither.
  rejected    the scene builder refused the parameters (ValueError), e.g. a drop too coarse
              for its box.

The runs are a screening, not an equilibrium: the sessile drop starts as a rectangle at 90°
and is still relaxing at t = 2 (equilibrium takes t ≳ 5–10), so "inaccurate" there means
"more than 10° from Young after t = 2", which also catches a drop that relaxes too slowly or
the wrong way. Runs longer than MAX_STEPS steps (the heavy drops, whose light ambient has a
sound speed √(ρ ratio) times higher) stop at MAX_STEPS steps; their ``t_end`` says so.

Every run records its parameters, class, cause, wall time, load average, min pressure and max
density error over the run, the criteria dt_limits and dt/dt_limit for each. Writes
experiments/results/stability_map.json and stability_map.png.

    python experiments/stability_map.py                 # the map: 41 runs, 7–11 min on 2 cores shared at load 11–17
    python experiments/stability_map.py --quick         # a smoke test: t_end ÷ 10, results to the temp dir
    python experiments/stability_map.py --full          # adds the points left out below (slower)
"""
from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)  # the scenes are float64 (sphjax leaves the choice to the program)

import argparse
import functools
import json
import math
import os
import pathlib
import sys
import tempfile
import time
import types

import h5py
import numpy as np

import sphjax
from sphjax import failures, io, observables
from sphjax.scales import INTERFACE_DIP
from sphjax.scenes import periodic_drop, sessile_drop

from _machine import machine_info
from stability_map_plot import plot

RESULTS = pathlib.Path(__file__).parent / "results"

# ----------------------------------------------------------------------------- definitions

DENSITY_BOUND = 0.1   # max|ρ/ρ0 − 1| of fluid particles (10 δ, the simulate default made explicit)
LAPLACE_BOUND = 0.10  # relative Laplace-jump error
ANGLE_BOUND = 10.0    # degrees from Young's law
MAX_STEPS = 10000     # step cap per run (see the module docstring)
# Steps per jitted chunk: the same for every run of a scene (SCENES[...]["steps_per_chunk"]), so
# one compiled chunk serves the whole sweep at one Δx; a run ends less than one chunk past t_end.

SWEEPS = {
    "dt_factor": [0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0],
    "chi_multiple": [0.0, 0.5, 1.0, 2.0, 4.0],
    "density_ratio": [1.0, 10.0, 100.0, 1000.0],
    "viscosity_ratio": [1.0, 10.0, 100.0],
    "dx": [1 / 10, 1 / 15, 1 / 20],
}

# Which values each scene sweeps by default (``--full``: all of SWEEPS for every sweep listed).
# The sessile drop costs ~4x the periodic drop per step and runs twice as long, so its two most
# expensive and least informative points are left to --full: dt_factor 0.25 (4x the default's
# steps; 0.5 already shows whether a smaller step changes the angle) and, for the original
# method, dt below 1 and χ above 1 × the dip (its viscosity and Δx sweeps are not run at all).
SCENES = {
    "sessile_image": dict(builder="sessile_drop", base=dict(dx=1 / 15, box_width=2.0, box_height=1.0,
                                                             sigma_1w=1.0, sigma_2w=0.5, contact_line="image"),
                          t_end=2.0, steps_per_chunk=25,
                          sweeps={"dt_factor": [0.5, 1.0, 2.0, 4.0, 8.0, 16.0], "chi_multiple": SWEEPS["chi_multiple"],
                                  "viscosity_ratio": SWEEPS["viscosity_ratio"], "dx": SWEEPS["dx"]}),
    "sessile_none": dict(builder="sessile_drop", base=dict(dx=1 / 15, box_width=2.0, box_height=1.0,
                                                            sigma_1w=1.0, sigma_2w=0.5, contact_line="original"),
                         t_end=2.0, steps_per_chunk=25,
                         sweeps={"dt_factor": [1.0, 2.0, 4.0, 8.0], "chi_multiple": [0.0, 0.5, 1.0]}),
    "periodic": dict(builder="periodic_drop", base=dict(dx=1 / 20), t_end=1.0, steps_per_chunk=50,
                     sweeps={k: SWEEPS[k] for k in ("dt_factor", "chi_multiple", "density_ratio",
                                                    "viscosity_ratio", "dx")}),
}
DEFAULTS = {"dt_factor": 1.0, "chi_multiple": None, "density_ratio": 1.0, "viscosity_ratio": 1.0}
ETA = 0.1  # the scenes' default viscosity


def scene_kwargs(scene_key: str, param: str | None, value) -> dict:
    """Builder keywords of one run: the scene's base, with ``param`` set to ``value``."""
    kw = dict(SCENES[scene_key]["base"])
    if param is None:
        return kw
    if param == "dt_factor":
        kw["dt_factor"] = value
        if value > 1:
            kw["allow_unstable_dt"] = True
    elif param == "chi_multiple":
        kw["chi"] = value * INTERFACE_DIP * 1.0 / kw["dx"]  # σ¹² = 1 in every scene here
    elif param == "density_ratio":
        kw["rho_drop"], kw["rho_ambient"] = value, 1.0
    elif param == "viscosity_ratio":
        kw["eta_drop"], kw["eta_ambient"] = ETA, ETA / value
    elif param == "dx":
        kw["dx"] = value
    else:
        raise ValueError(f"unknown swept parameter {param!r}")
    return kw


def plan(scene_keys, full: bool = False) -> list[dict]:
    """The runs: each scene's default point once, then each sweep's other values."""
    runs = []
    for key in scene_keys:
        spec = SCENES[key]
        runs.append({"scene": key, "param": None, "value": None})
        base_dx = spec["base"]["dx"]
        for param, values in spec["sweeps"].items():
            for value in (SWEEPS[param] if full else values):
                default = base_dx if param == "dx" else DEFAULTS[param]
                if default is not None and math.isclose(value, default):
                    continue  # that is the default point
                runs.append({"scene": key, "param": param, "value": value})
    return runs


# ----------------------------------------------------------------------------- measurements


@functools.lru_cache(maxsize=16)
def _laplace_fn(model):
    """Jitted Laplace jump for all scenes of one Model (particles, incl. masses, passed in)."""
    def f(state, particles):
        return observables.laplace_jump(state, types.SimpleNamespace(model=model, particles=particles))
    return jax.jit(f)


_ANGLE_FNS: dict = {}


def _angle_fn(scene):
    """Jitted contact angle, one per particle layout (the sweeps at one Δx share it)."""
    key = (scene.model, np.asarray(scene.particles.phase).tobytes(), np.asarray(scene.particles.is_wall).tobytes())
    if key not in _ANGLE_FNS:
        _ANGLE_FNS[key] = jax.jit(functools.partial(observables.contact_angle, scene=scene))
    return _ANGLE_FNS[key]


def _late_states(path, t_from: float):
    """Snapshots of ``path`` at t >= ``t_from`` (the last quarter), as States."""
    with h5py.File(path, "r") as f:
        n = len(f["snapshots"])
    out = []
    for i in range(n):
        state, attrs = io.read_snapshot(path, i)
        if attrs.get("record", 0) >= 0 and attrs["time"] >= t_from - 1e-12:
            out.append(state)
    return out


def measure(scene, states) -> dict:
    """The accuracy measure of a finished run, averaged over ``states``."""
    if scene.name == "periodic_drop":
        expected = 1.0 / float(scene.info["radius_discrete"])  # σ/R, σ = 1
        fn = _laplace_fn(scene.model)
        values = [float(fn(s, scene.particles)) for s in states]
        mean = float(np.mean(values))
        return {"measure": "laplace_jump", "measured": mean, "expected": expected,
                "error": mean / expected - 1.0, "error_std": float(np.std(values) / expected),
                "relative_error": abs(mean / expected - 1.0) / LAPLACE_BOUND}
    fn = _angle_fn(scene)
    values = [float(fn(s)) for s in states]
    mean, young = float(np.mean(values)), float(scene.info["young_angle"])
    return {"measure": "contact_angle", "measured": mean, "expected": young, "error": mean - young,
            "error_std": float(np.std(values)), "relative_error": abs(mean - young) / ANGLE_BOUND}


def classify(failed: bool, rel_error: float | None, max_density_error: float = 0.0) -> str:
    """unstable (a SimulationError: NaN, left the domain, inside a wall, density error above
    DENSITY_BOUND, kinetic-energy blow-up; the density bound is checked here again on the
    recorded history) / inaccurate (error above its bound) / stable."""
    if failed or not max_density_error <= DENSITY_BOUND:
        return "unstable"
    return "inaccurate" if rel_error is not None and not rel_error <= 1.0 else "stable"


# ----------------------------------------------------------------------------- one run


def _worst(err, scene) -> list[dict]:
    """The failing step's worst particles (`SimulationError.worst`): index, phase (1-based: 1
    drop, 2 ambient), and the last good position."""
    x = np.asarray(err.result.state.position, dtype=float)
    phase = np.asarray(scene.particles.phase)
    out = []
    for item in err.worst[:1]:
        for index, value in item["worst"]:
            entry = {"index": int(index), "phase": int(phase[index]) + 1, "x": float(x[index, 0]),
                     "y": float(x[index, 1]), "value": str(value)}
            if str(value).startswith("depth "):  # wall_penetration: the depth φ at the failing step
                entry["depth_fail"] = float(str(value).split()[1])
            out.append(entry)
    return out


WALL_MARGIN_RERUN = 0.25  # dx: re-run wall-penetration failures with this tolerance


def graze_check(scene, t_end: float, span: float) -> dict:
    """Re-run a wall-penetration failure with a tolerance of WALL_MARGIN_RERUN dx: does the
    particle only graze the wall surface (the re-run finishes) or go on into the wall?"""
    fluid = ~np.asarray(scene.particles.is_wall)
    limits = failures.Limits(max_density_error=DENSITY_BOUND, wall_margin=WALL_MARGIN_RERUN)
    try:
        r = sphjax.simulate(scene, t_end, record_every=span, progress=False, limits=limits)
        phi = np.asarray(scene.walls.signed_distance(r.state.position), dtype=float)[fluid]
        return {"wall_margin_dx": WALL_MARGIN_RERUN, "cls": "finished", "t_reached": float(r.state.time),
                "min_pressure": float(np.min(r.history["min_pressure"])),
                "final_min_wall_distance_dx": float(np.min(-phi)) / scene.model.dx}
    except sphjax.SimulationError as e:
        return {"wall_margin_dx": WALL_MARGIN_RERUN, "cls": "failed", "cause": e.cause, "fail_time": float(e.time)}


def run_one(spec: dict, t_scale: float = 1.0, max_steps: int = MAX_STEPS) -> dict:
    key, param, value = spec["scene"], spec["param"], spec["value"]
    kw = scene_kwargs(key, param, value)
    builder = {"sessile_drop": sessile_drop, "periodic_drop": periodic_drop}[SCENES[key]["builder"]]
    rec = {"scene": key, "param": param, "value": value, "kwargs": {k: v for k, v in kw.items()},
           "load_average_start": list(os.getloadavg())}
    try:
        scene = builder(**kw)
    except ValueError as e:
        rec.update(cls="rejected", cause="invalid input", message=str(e), wall_time_s=0.0)
        return rec
    # the observables of the wetting scenes are measured from snapshots afterwards (one jit per
    # particle layout instead of one per run)
    scene = scene.replace(observables=())
    dt = float(scene.params.dt)
    limits = {k: float(v) for k, v in scene.scales.dt_limits.items()}
    per_chunk = SCENES[key]["steps_per_chunk"]
    span = per_chunk * dt
    t_nominal = SCENES[key]["t_end"] * t_scale
    n_chunks = max(1, math.ceil(t_nominal / span - 1e-9))
    n_chunks = min(n_chunks, max(1, max_steps // per_chunk))
    t_end = n_chunks * span
    chi, dx = float(scene.params.chi), float(scene.model.dx)
    rec.update(dt=dt, dt_stable=float(scene.scales.dt_stable), dt_limits=limits,
               dt_over_limit={k: dt / v for k, v in limits.items() if math.isfinite(v)},
               chi=chi, chi_multiple=chi / (INTERFACE_DIP / dx), p0=float(scene.params.p0),
               sound_speed=float(scene.scales.sound_speed), n_particles=int(scene.particles.n),
               t_nominal=t_nominal, t_end=t_end, truncated=t_end < t_nominal - 1e-9, steps_planned=n_chunks * per_chunk)
    every = max(1, n_chunks // 20)
    started = time.time()
    with tempfile.TemporaryDirectory(prefix="stability_map_") as tmp:
        path = pathlib.Path(tmp) / "run.h5"
        failed = None
        try:
            result = sphjax.simulate(scene, t_end, record_every=span, progress=False, out=path,
                                     snapshot_every=every, checkpoint_every=10**9,
                                     limits=failures.Limits(max_density_error=DENSITY_BOUND))
        except sphjax.SimulationError as e:
            result, failed = e.result, e
        h = result.history
        rec.update(steps=int(result.stats["steps"]), t_reached=float(result.state.time),
                   min_pressure=float(np.min(h["min_pressure"])),
                   max_density_error=float(np.max(h["density_error"])),
                   max_speed=float(np.max(h["max_speed"])),
                   final_kinetic_energy=float(np.sum(h["kinetic_energy"][-1])))
        if failed is not None:
            rec.update(cls="unstable", cause=failed.cause, causes=list(failed.causes), fail_time=float(failed.time),
                       fail_step=int(failed.step), message=str(failed).splitlines()[1].strip())
            rec["worst_particles"] = _worst(failed, scene)
            if failed.cause == "wall_penetration":  # how far beyond the surface at the failing step, in dx
                rec["penetration_dx"] = max(w["depth_fail"] for w in rec["worst_particles"]) / dx
        else:
            states = _late_states(path, t_end * 0.75)
            rec.update(measure(scene, states), n_measured=len(states))
            rec["cls"] = classify(False, rec["relative_error"], rec["max_density_error"])
            rec["cause"] = None if rec["cls"] == "stable" else (
                "laplace_error" if rec["measure"] == "laplace_jump" else "angle_error")
    rec["wall_time_s"] = time.time() - started
    if rec.get("cause") == "wall_penetration":
        t0 = time.time()
        rec["graze_check"] = graze_check(scene, t_end, span)
        rec["graze_check"]["wall_time_s"] = time.time() - t0
    return rec


# ----------------------------------------------------------------------------- main


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", nargs="+", default=list(SCENES), choices=list(SCENES))
    ap.add_argument("--quick", action="store_true", help="smoke test: t_end / 10, results to /tmp")
    ap.add_argument("--max-steps", type=int, default=MAX_STEPS)
    ap.add_argument("--out", default=None, help="output stem (default experiments/results/stability_map)")
    ap.add_argument("--full", action="store_true", help="every value of SWEEPS for every scene's sweeps")
    ap.add_argument("--plan", action="store_true", help="list the runs and exit")
    args = ap.parse_args(argv)
    runs = plan(args.scenes, full=args.full)
    if args.plan:
        for r in runs:
            print(r)
        print(len(runs), "runs")
        return 0
    stem = pathlib.Path(args.out) if args.out else (
        pathlib.Path(tempfile.gettempdir()) / "stability_map_quick" if args.quick else RESULTS / "stability_map")
    stem.parent.mkdir(parents=True, exist_ok=True)
    machine = machine_info()
    started = time.time()
    records = []
    for i, spec in enumerate(runs):
        rec = run_one(spec, t_scale=0.1 if args.quick else 1.0, max_steps=args.max_steps)
        records.append(rec)
        err = f"{rec['error']:+.3g}" if "error" in rec else "-"
        print(f"[{i + 1}/{len(runs)}] {rec['scene']:14s} {str(rec['param']):16s} {str(rec['value']):8.8s} "
              f"{rec['cls']:10s} {str(rec.get('cause')):16s} err {err:>8s}  min p {rec.get('min_pressure', math.nan):9.3g}  "
              f"ρ err {rec.get('max_density_error', math.nan):7.3g}  t {rec.get('t_reached', 0):.3g}  "
              f"{rec['wall_time_s']:.1f} s", flush=True)
    machine["load_average_end"] = list(os.getloadavg())
    for key in args.scenes:  # the parameter's effect: error minus the default run's error
        base = next((r for r in records if r["scene"] == key and r["param"] is None and "error" in r), None)
        for r in records:
            if base is not None and r["scene"] == key and "error" in r:
                r["error_vs_default"] = r["error"] - base["error"]
    data = {"description": __doc__.split("\n\n")[0], "machine": machine, "total_wall_time_s": time.time() - started,
            "bounds": {"density": DENSITY_BOUND, "laplace_relative": LAPLACE_BOUND, "angle_deg": ANGLE_BOUND,
                       "max_steps": args.max_steps},
            "scenes": {k: {"builder": v["builder"], "base": v["base"], "t_end": v["t_end"],
                           "steps_per_chunk": v["steps_per_chunk"], "sweeps": v["sweeps"]}
                       for k, v in SCENES.items() if k in args.scenes},
            "sweeps": SWEEPS, "quick": bool(args.quick), "full": bool(args.full), "runs": records}
    stem.with_suffix(".json").write_text(json.dumps(data, indent=1, default=float))
    plot(records, stem.with_suffix(".png"), SWEEPS, {k: v["sweeps"] for k, v in SCENES.items()})
    print(f"wrote {stem.with_suffix('.json')} and {stem.with_suffix('.png')} in {data['total_wall_time_s']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
