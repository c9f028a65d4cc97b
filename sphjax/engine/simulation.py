"""Run a scene: `simulate` to a time, `resume` a stored run.

    simulate(scene, t_end) -> Result
    simulate(scene, t_end, out="drop.h5")       # written chunk by chunk, resumable
    resume("drop.h5")                           # continue a killed run, bit for bit

Both check their input, plan the run (steps per chunk, records) and hand it to `host.HostLoop`:
guarded chunks of steps (`host.compiled_chunk`), re-allocation, recording and file output
between chunks.

Exact restarts. A checkpoint holds the state after the chunk (position, velocity, acceleration,
density, pressure, time), the neighbour list as it is (indices, reference positions,
capacities) and the loop counters; `resume` rebuilds the scene from the file, restores all of
it and runs the same compiled chunk (same dt, same steps per chunk), so the resumed run
computes exactly what the uninterrupted run computes, bit for bit on the same machine.
(Re-building the list at the restart instead would list the same pairs in a different order,
and the pair sums would change in the last bits.)
"""
from __future__ import annotations

import dataclasses
import functools
import math
from pathlib import Path

import jax
import numpy as np

from .. import failures, validation
from ..integrate import jitted_initial_state
from ..model import Scene, State
from ..observables import SHAPE_OBSERVABLES, run_observables
from .host import HostLoop
from .neighbour_lists import allocate, restore
from .result import Result, stack_rows


def prepare(scene: Scene, extra_capacity: int = 0, state: State | None = None):
    """Neighbour list and initial accelerations for ``scene`` (or ``state``): ``(state, nbrs)``.

    With ``state`` given, its acceleration, density and pressure are kept as they are (a state
    from a run carries those of its own step); otherwise they are computed from the positions.
    """
    if state is not None:
        return state, allocate(scene.model, state.position, extra_capacity)
    nbrs = allocate(scene.model, scene.state.position, extra_capacity)
    return jitted_initial_state(scene.model)(scene.state, nbrs, scene.particles, scene.params), nbrs


def plan_run(t_start: float, t_end: float, dt: float, record_every: float | None, n_records: int) -> tuple[int, int]:
    """``(steps_per_chunk, n_chunks)``: one record per chunk, ``n_records`` records (or one per
    ``record_every``), whole steps; the run ends less than one chunk past ``t_end``."""
    span = t_end - t_start
    total_steps = max(1, math.ceil(span / dt - 1e-9))
    if record_every is not None:
        n_records = max(1, math.ceil(span / record_every - 1e-9))
    n_chunks = min(n_records, total_steps)
    steps_per_chunk = math.ceil(total_steps / n_chunks)
    return steps_per_chunk, math.ceil(total_steps / steps_per_chunk)


def recorded_observables(scene: Scene, observables: dict | None) -> dict:
    """``{name: fn(state, scene)}`` a run records besides the built-in ones: the scene's shape
    observables (``scene.observables``, names in `observables.SHAPE_OBSERVABLES`), then the
    caller's ``observables`` dict (which may replace one of them)."""
    if observables is not None and not isinstance(observables, dict):
        raise TypeError(f"observables must be a dict {{name: fn(state, scene)}}, got {type(observables).__name__}")
    unknown = [n for n in scene.observables if n not in SHAPE_OBSERVABLES]
    if unknown:
        raise ValueError(f"scene.observables: {unknown} are not shape observables; allowed: {sorted(SHAPE_OBSERVABLES)}")
    merged = dict({n: SHAPE_OBSERVABLES[n] for n in scene.observables}, **(observables or {}))
    for name, fn in merged.items():
        if not callable(fn):
            raise TypeError(f"observables[{name!r}] must be a function fn(state, scene), got {type(fn).__name__}")
    return merged


def jitted_observables(scene: Scene, observables: dict) -> dict:
    """Each ``fn(state, scene)`` jitted as ``f(state)`` with the scene closed over."""
    return {name: jax.jit(functools.partial(fn, scene=scene)) for name, fn in observables.items()}


def check_dt(scene: Scene, allow_unstable_dt: bool | None):
    """Refuse ``params.dt`` above ``scene.scales.dt_stable`` unless allowed (``allow_unstable_dt``;
    None: ``scene.scales.allow_unstable_dt``). No scales: nothing to check."""
    scales = scene.scales
    if scales is None:
        return
    allow = scales.allow_unstable_dt if allow_unstable_dt is None else allow_unstable_dt
    dt = float(scene.params.dt)
    stable = float(np.asarray(scales.dt_stable, dtype=scene.params.dt.dtype))  # a float32 dt rounds up
    if dt > stable * (1.0 + 1e-9) and not allow:
        raise ValueError(f"params.dt = {dt:.4g} exceeds the stable time step scene.scales.dt_stable = {stable:.4g} "
                         f"(allowed: dt <= {stable:.4g}); build the scene with allow_unstable_dt=True or pass "
                         f"simulate(..., allow_unstable_dt=True) to run with it anyway")


def check_schedule(t_start: float, t_end, record_every, n_records):
    """Validate a run's end time and record schedule (names the argument and its range)."""
    validation.require_number("t_end", t_end, lo=t_start, lo_open=True)
    if record_every is not None:
        validation.require_number("record_every", record_every, lo=0.0, lo_open=True)
    validation.require_number("n_records", n_records, lo=1, integer=True)


def simulate(scene: Scene, t_end: float, record_every: float | None = None, n_records: int = 50,
             observables: dict | None = None, progress: bool | None = None, *, out=None,
             snapshot_every: int | None = 10, checkpoint_every: int = 1, initial_state: State | None = None,
             max_density_error: float | None = None, limits: failures.Limits | None = None,
             check: bool = True, allow_unstable_dt: bool | None = None) -> Result:
    """Run ``scene`` to ``t_end`` and return a `Result`; raise `SimulationError` if it fails.

    record_every  time between records (default (t_end − t0) / n_records). Records fall on whole
                  steps (one record per jitted chunk), so the run ends less than one chunk past t_end.
    observables   extra ``{name: fn(state, scene) -> array}`` recorded with the built-in ones and
                  the scene's shape observables (``scene.observables``).
    progress      print a progress line (default: when the run has more than 20 records).
    out           HDF5 file written chunk by chunk (`sphjax.io` layout): history rows after every
                  chunk, a snapshot every ``snapshot_every`` records (None: only the final state)
                  and of the final state, a checkpoint every ``checkpoint_every`` records and at
                  the end (what `resume` continues from). The file is closed between chunks.
    initial_state start from this `State` (its time, and its acceleration as it is: pass a
                  `Result.state`) instead of ``scene.state``; ``t_end`` is absolute.
    max_density_error, limits   failure bounds (`sphjax.failures.Limits`; max_density_error
                  overrides the one in ``limits``; default the start's density error + 10 × the
                  scene's δ).
    check         False: no failure detection (the run goes on through NaN).
    allow_unstable_dt  accept params.dt above ``scene.scales.dt_stable`` (None: the scene's choice).

    Same scene, same arguments, same machine: bit-identical results (nothing is random).
    """
    validation.check_scene(scene)
    if initial_state is not None:
        validation.check_state(initial_state, scene.particles, scene.model, name="initial_state")
    start = scene.state if initial_state is None else initial_state
    t0 = float(start.time)
    check_schedule(t0, t_end, record_every, n_records)
    if snapshot_every is not None:
        validation.require_number("snapshot_every", snapshot_every, lo=1, integer=True)
    validation.require_number("checkpoint_every", checkpoint_every, lo=1, integer=True)
    if out is not None and not isinstance(out, (str, Path)):
        raise TypeError(f"out must be a path (str or Path), got {type(out).__name__}")
    check_dt(scene, allow_unstable_dt)
    limits = limits if limits is not None else failures.Limits()
    if not isinstance(limits, failures.Limits):
        raise TypeError(f"limits must be a sphjax.failures.Limits, got {type(limits).__name__}")
    if max_density_error is not None:
        limits = dataclasses.replace(limits, max_density_error=max_density_error)
    extra = jitted_observables(scene, recorded_observables(scene, observables))

    dt = float(scene.params.dt)
    steps_per_chunk, n_chunks = plan_run(t0, float(t_end), dt, record_every, n_records)
    state, nbrs = prepare(scene, state=initial_state)
    run = {"t_start": t0, "t_end": float(t_end), "dt": dt, "n_records": n_records, "record_every": record_every,
           "steps_per_chunk": steps_per_chunk, "n_chunks": n_chunks, "snapshot_every": snapshot_every,
           "checkpoint_every": checkpoint_every, "check": bool(check),
           "limits": dataclasses.asdict(limits), "max_density_error": limits.density_bound(scene, state),
           "e_ref": failures.reference_energy(scene, state), "observables": sorted(extra),
           "seed": None}
    counters = {"chunk": 0, "step": 0, "n_rows": 0, "n_snapshots": 0, "reallocations": 0, "rebuilds": 0,
                "ke_seen": 0.0}
    loop = HostLoop(scene, run, counters, extra, progress, out=out)
    return loop.run(state, nbrs, rows=[])


def resume(path, t_end: float | None = None, *, observables: dict | None = None,
           progress: bool | None = None) -> Result:
    """Continue the run stored in ``path`` (written by ``simulate(..., out=path)``) from its last
    checkpoint to its planned ``t_end`` (or to a new ``t_end``), appending to the same file.

    The scene is rebuilt from the file (`io.scene_from_file`); the state, the neighbour list and
    the loop counters come from the checkpoint; history rows and snapshots written after the
    checkpoint are dropped and computed again. The run continues with the same dt and steps per
    chunk, so it reproduces the uninterrupted run exactly. Extra observables the file records
    that the scene does not define must be passed again in ``observables``.
    """
    from .. import io
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"path: no such file: {path}")
    meta = io.read_result_meta(path)
    run = meta.get("run")
    if run is None:
        raise ValueError(f"{path} was not written by simulate(..., out=...): it has no run plan to resume")
    ck = io.read_checkpoint(path)
    if ck is None:
        raise ValueError(f"{path} has no checkpoint (the run stopped before its first chunk was written); "
                         f"start it again with simulate")
    scene = io.scene_from_file(path)
    if float(scene.params.dt) != run["dt"]:
        raise ValueError(f"the rebuilt scene has dt = {float(scene.params.dt)!r}, the file's run dt = {run['dt']!r}: "
                         f"cannot continue the run exactly")
    extra = jitted_observables(scene, recorded_observables(scene, observables))
    counters = dict(ck["meta"])
    state = ck["state"]
    history = io.read_history(path, counters["n_rows"])
    builtin = set(run_observables(scene.state, scene.particles, scene.params, scene.model))
    missing = sorted(set(history) - builtin - set(extra))
    if missing:
        raise ValueError(f"observables: the file records {missing}, which the scene does not define; pass "
                         f"resume(..., observables={{name: fn}}) for them")
    unexpected = sorted(set(extra) - set(history))
    if unexpected and history:
        raise ValueError(f"observables: {unexpected} are not recorded in {path}; a resumed run must record the same ones")
    run = dict(run)
    if t_end is not None and float(t_end) != run["t_end"]:
        validation.require_number("t_end", t_end, lo=float(state.time), lo_open=True)
        span = run["steps_per_chunk"] * run["dt"]
        run["t_end"] = float(t_end)
        run["n_chunks"] = counters["chunk"] + max(1, math.ceil((float(t_end) - float(state.time)) / span - 1e-9))
    rows = [{k: v[i] for k, v in history.items()} for i in range(counters["n_rows"])]
    if counters["chunk"] >= run["n_chunks"]:  # nothing left to do
        stats = {"steps": counters["step"], "dt": run["dt"], "steps_per_record": run["steps_per_chunk"],
                 "rebuilds": counters["rebuilds"], "reallocations": counters["reallocations"],
                 "capacity": int(ck["nbrs"]["max_occupancy"]), "wall_time": 0.0, "resumed_from_step": counters["step"]}
        return Result(state, stack_rows(rows), scene, stats)
    nbrs = restore(scene.model, ck["nbrs"])
    loop = HostLoop(scene, run, counters, extra, progress, out=path, reopen=True)
    return loop.run(state, nbrs, rows=rows)
