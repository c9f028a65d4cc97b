"""The rollout: jitted chunks of `lax.scan` steps, failure checks every step, host work between chunks.

    simulate(scene, t_end) -> Result
    simulate(scene, t_end, out="drop.h5")       # written chunk by chunk, resumable
    resume("drop.h5")                           # continue a killed run, bit for bit

Inside a chunk, every step's new state is checked by `sphjax.failures.step_flags` (NaN / Inf,
particles outside the domain or inside a wall, density deviation, kinetic-energy blow-up: a few
O(N) reductions, no host sync). At the first failing step the chunk freezes: the remaining steps
of the scan are skipped (`lax.cond`) and the chunk returns the last good state, the first bad
one and the number of good steps, so the failing step is known exactly without a replay.

Between chunks, on the host: neighbour-list overflow -> re-allocate with more room and redo the
chunk from its start (no step lost, none applied twice); a failure -> `SimulationError` naming
the time, the step, the cause and the worst particles, with the last good state in ``.result``
(and in the output file); then the chunk's observables are recorded, the output file extended
(history rows, a snapshot every ``snapshot_every`` records and at the end, a checkpoint) and
the progress line advanced.

Exact restarts. A checkpoint holds the state after the chunk (position, velocity, acceleration,
density, pressure, time), the neighbour list as it is (indices, reference positions,
capacities) and the loop counters; `resume` rebuilds the scene from the file, restores all of
it and runs the same compiled chunk (same dt, same steps per chunk), so the resumed run
computes exactly what the uninterrupted run computes — bit for bit on the same machine, not
just to round-off. (Re-building the list at the restart instead would list the same pairs in a
different order, and the pair sums would change in the last bits.)
"""
from __future__ import annotations

import dataclasses
import functools
import math
import sys
import time as _time
from pathlib import Path
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from . import failures, validation
from .integrate import jitted_initial_state, verlet_step
from .model import Model, Scene, State
from .neighbours import NeighbourSearch
from .observables import run_observables

MAX_REALLOCATIONS_PER_CHUNK = 6


class SimulationError(RuntimeError):
    """A run failed; ``result`` holds everything computed up to the last good state.

    ``cause``  the first failure cause by priority (`sphjax.failures.CAUSES`: "nan",
               "left_domain", "wall_penetration", "density", "kinetic_energy"; or
               "neighbour_overflow"); ``causes`` all causes raised at that step;
    ``step``   the number of the failing step (the last good state is after step − 1);
    ``time``   the time the failing step reached; ``worst`` `failures.diagnose` entries
               (cause, text, worst particles); ``path`` the output file, if any.
    """

    def __init__(self, message: str, result: "Result", cause: str | None = None, step: int | None = None,
                 time: float | None = None, causes: tuple = (), worst: list | None = None, path=None):
        super().__init__(message)
        self.result = result
        self.cause = cause
        self.causes = tuple(causes) or ((cause,) if cause else ())
        self.step = step
        self.time = time
        self.worst = worst or []
        self.path = path


@dataclasses.dataclass
class Result:
    """Final `State`, the history of recorded observables (numpy arrays, one row per record),
    the scene, and run statistics (steps, neighbour rebuilds and re-allocations, wall time)."""

    state: State
    history: dict
    scene: Scene
    stats: dict


@functools.lru_cache(maxsize=32)
def _search(model: Model) -> NeighbourSearch:
    return NeighbourSearch(model)


@functools.lru_cache(maxsize=32)
def compiled_chunk(model: Model, n_steps: int) -> Callable:
    """``chunk(state, nbrs, particles, params, bounds) -> dict`` with keys state (the last good
    state), nbrs, overflow, overflow_at (the in-chunk index of the first overflowing step, −1
    if none), rebuilds, failed, done (good steps), flags, bad_state (the first
    failing state, if failed), ke_max (largest kinetic energy of the good steps), observables
    (`run_observables` of ``state``). ``bounds`` come from `failures.bounds` plus "enabled"."""
    search = _search(model)
    step = verlet_step(search)

    def chunk(state, nbrs, particles, params, bounds):
        def advance(c):
            new_state, new_nbrs = step(c["state"], c["nbrs"], particles, params)
            flags, ke = failures.step_flags(new_state, particles, params, model, bounds)
            bad = jnp.any(flags) & bounds["enabled"]
            rebuilt = jnp.any(new_nbrs.reference_position != c["nbrs"].reference_position)
            overflowed = new_nbrs.did_buffer_overflow != 0
            return dict(
                state=jax.tree.map(lambda old, new: jnp.where(bad, old, new), c["state"], new_state),
                nbrs=new_nbrs, overflow=c["overflow"] | overflowed,
                overflow_at=jnp.where(overflowed & (c["overflow_at"] < 0), c["done"], c["overflow_at"]),
                rebuilds=c["rebuilds"] + rebuilt.astype(jnp.int32), failed=bad, flags=flags,
                bad_state=new_state, ke_max=jnp.where(bad, c["ke_max"], jnp.maximum(c["ke_max"], ke)),
                done=c["done"] + (~bad).astype(jnp.int32))

        def body(c, _):
            return jax.lax.cond(c["failed"], lambda c: c, advance, c), None

        carry = dict(state=state, nbrs=nbrs, overflow=jnp.zeros((), bool), overflow_at=-jnp.ones((), jnp.int32),
                     rebuilds=jnp.zeros((), jnp.int32),
                     failed=jnp.zeros((), bool), flags=jnp.zeros(len(failures.CAUSES), bool), bad_state=state,
                     ke_max=jnp.zeros((), state.velocity.dtype), done=jnp.zeros((), jnp.int32))
        c, _ = jax.lax.scan(body, carry, None, length=n_steps)
        c["observables"] = run_observables(c["state"], particles, params, model)
        return c

    return jax.jit(chunk)


@functools.lru_cache(maxsize=32)
def _flags_fn(model: Model) -> Callable:
    return jax.jit(lambda state, particles, params, b: failures.step_flags(state, particles, params, model, b))


@functools.lru_cache(maxsize=32)
def _observe_fn(model: Model) -> Callable:
    return jax.jit(lambda state, particles, params: run_observables(state, particles, params, model))


def prepare(scene: Scene, extra_capacity: int = 0, state: State | None = None):
    """Neighbour list and initial accelerations for ``scene`` (or ``state``): ``(state, nbrs)``.

    With ``state`` given, its acceleration, density and pressure are kept as they are (a state
    from a run carries those of its own step); otherwise they are computed from the positions.
    """
    search = _search(scene.model)
    if state is not None:
        return state, search.allocate(state.position, extra_capacity=extra_capacity)
    nbrs = search.allocate(scene.state.position, extra_capacity=extra_capacity)
    return jitted_initial_state(scene.model)(scene.state, nbrs, scene.particles, scene.params), nbrs


def _restore_nbrs(model: Model, stored: dict):
    """A jax-md neighbour list equal to the stored one (same indices, reference positions and
    capacities), so that the next updates and rebuilds are those of the original run."""
    from jax_md.partition import PartitionError
    template = _search(model).allocate(stored["reference_position"] + jnp.asarray(model.domain.lo,
                                                                                   stored["reference_position"].dtype))
    return dataclasses.replace(template, idx=stored["idx"], reference_position=stored["reference_position"],
                               max_occupancy=stored["max_occupancy"], cell_list_capacity=stored["cell_list_capacity"],
                               error=PartitionError(jnp.zeros((), jnp.uint8)))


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


def _progress(done: int, total: int, t: float, started: float):
    elapsed = _time.time() - started
    eta = elapsed / done * (total - done) if done else math.nan
    sys.stderr.write(f"\r  t = {t:.4g}  [{done}/{total} chunks]  {elapsed:.0f} s elapsed, ~{eta:.0f} s left ")
    sys.stderr.flush()


def _extra_observables(scene: Scene, observables: dict | None) -> dict:
    if observables is not None and not isinstance(observables, dict):
        raise TypeError(f"observables must be a dict {{name: fn(state, scene)}}, got {type(observables).__name__}")
    merged = dict(scene.info.get("observables", {}), **(observables or {}))
    for name, fn in merged.items():
        if not callable(fn):
            raise TypeError(f"observables[{name!r}] must be a function fn(state, scene), got {type(fn).__name__}")
    return {name: jax.jit(functools.partial(fn, scene=scene)) for name, fn in merged.items()}


def _check_dt(scene: Scene, allow_unstable_dt: bool | None):
    allow = scene.info.get("allow_unstable_dt", False) if allow_unstable_dt is None else allow_unstable_dt
    dt, stable = float(scene.params.dt), scene.info.get("dt_stable")
    if stable is not None:  # compare at the precision dt is stored in (a float32 dt rounds up)
        stable = float(np.asarray(stable, dtype=scene.params.dt.dtype))
    if stable is not None and dt > stable * (1.0 + 1e-9) and not allow:
        raise ValueError(f"params.dt = {dt:.4g} exceeds the stable time step info['dt_stable'] = {float(stable):.4g} "
                         f"(allowed: dt <= {float(stable):.4g}); build the scene with allow_unstable_dt=True or pass "
                         f"simulate(..., allow_unstable_dt=True) to run with it anyway")


def simulate(scene: Scene, t_end: float, record_every: float | None = None, n_records: int = 50,
             observables: dict | None = None, progress: bool | None = None, *, out=None,
             snapshot_every: int | None = 10, checkpoint_every: int = 1, initial_state: State | None = None,
             max_density_error: float | None = None, limits: failures.Limits | None = None,
             check: bool = True, allow_unstable_dt: bool | None = None) -> Result:
    """Run ``scene`` to ``t_end`` and return a `Result`; raise `SimulationError` if it fails.

    record_every  time between records (default (t_end − t0) / n_records). Records fall on whole
                  steps (one record per jitted chunk), so the run ends less than one chunk past t_end.
    observables   extra ``{name: fn(state, scene) -> array}`` recorded with the built-in ones.
    progress      print a progress line (default: when the run has more than 20 records).
    out           HDF5 file written chunk by chunk (`sphjax.io` layout): history rows after every
                  chunk, a snapshot every ``snapshot_every`` records (None: only the final state)
                  and of the final state, a checkpoint every ``checkpoint_every`` records and at
                  the end (what `resume` continues from). The file is closed between chunks.
    initial_state start from this `State` (its time, and its acceleration as it is: pass a
                  `Result.state`) instead of ``scene.state``; ``t_end`` is absolute.
    max_density_error, limits   failure bounds (`sphjax.failures.Limits`; max_density_error
                  overrides the one in ``limits``; default 10 × the scene's δ, i.e. 0.1).
    check         False: no failure detection (the run goes on through NaN).
    allow_unstable_dt  accept params.dt above ``info["dt_stable"]`` (None: the scene's choice).

    Same scene, same arguments, same machine: bit-identical results (nothing is random).
    """
    validation.check_scene(scene)
    if initial_state is not None:
        validation.check_state(initial_state, scene.particles, scene.model, name="initial_state")
    start = scene.state if initial_state is None else initial_state
    t0 = float(start.time)
    validation.require_number("t_end", t_end, lo=t0, lo_open=True)
    if record_every is not None:
        validation.require_number("record_every", record_every, lo=0.0, lo_open=True)
    validation.require_number("n_records", n_records, lo=1, integer=True)
    if snapshot_every is not None:
        validation.require_number("snapshot_every", snapshot_every, lo=1, integer=True)
    validation.require_number("checkpoint_every", checkpoint_every, lo=1, integer=True)
    if out is not None and not isinstance(out, (str, Path)):
        raise TypeError(f"out must be a path (str or Path), got {type(out).__name__}")
    _check_dt(scene, allow_unstable_dt)
    limits = limits if limits is not None else failures.Limits()
    if not isinstance(limits, failures.Limits):
        raise TypeError(f"limits must be a sphjax.failures.Limits, got {type(limits).__name__}")
    if max_density_error is not None:
        limits = dataclasses.replace(limits, max_density_error=max_density_error)
    extra = _extra_observables(scene, observables)

    dt = float(scene.params.dt)
    steps_per_chunk, n_chunks = plan_run(t0, float(t_end), dt, record_every, n_records)
    state, nbrs = prepare(scene, state=initial_state)
    run = {"t_start": t0, "t_end": float(t_end), "dt": dt, "n_records": n_records, "record_every": record_every,
           "steps_per_chunk": steps_per_chunk, "n_chunks": n_chunks, "snapshot_every": snapshot_every,
           "checkpoint_every": checkpoint_every, "check": bool(check),
           "limits": dataclasses.asdict(limits), "max_density_error": limits.density_bound(scene),
           "e_ref": failures.reference_energy(scene, state), "observables": sorted(extra),
           "seed": None}
    counters = {"chunk": 0, "step": 0, "n_rows": 0, "n_snapshots": 0, "reallocations": 0, "rebuilds": 0,
                "ke_seen": 0.0}
    loop = _Loop(scene, run, counters, extra, progress, out=out)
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
    from . import io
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
    extra = _extra_observables(scene, observables)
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
        return Result(state, _stack(rows), scene, stats)
    nbrs = _restore_nbrs(scene.model, ck["nbrs"])
    loop = _Loop(scene, run, counters, extra, progress, out=path, reopen=True)
    return loop.run(state, nbrs, rows=rows)


class _Loop:
    """The host loop shared by `simulate` and `resume`."""

    def __init__(self, scene: Scene, run: dict, counters: dict, extra: dict, progress, out=None, reopen=False):
        from . import io
        self.scene, self.run_plan, self.c, self.extra = scene, run, counters, extra
        self.n_chunks = run["n_chunks"]
        self.progress = (self.n_chunks - counters["chunk"]) > 20 if progress is None else bool(progress)
        self.path = Path(out) if out is not None else None
        self.writer = None
        if self.path is not None:
            if reopen:
                self.writer = io.ResultWriter.reopen(self.path, scene, counters["n_rows"], counters["n_snapshots"], run)
            else:
                self.writer = io.ResultWriter(self.path, scene, run)
        self.limits = failures.Limits(**run["limits"])
        self.started = _time.time()
        self.resumed_from = counters["step"] if reopen else None

    # -- pieces

    def _bounds(self):
        ke_bound = self.limits.ke_factor * max(self.run_plan["e_ref"], self.c["ke_seen"])
        b = failures.bounds(self.scene, self.limits, ke_bound)
        b["enabled"] = jnp.asarray(bool(self.run_plan["check"]))
        return b

    def _row(self, state: State, obs: dict) -> dict:
        row = {k: np.asarray(v) for k, v in obs.items()}
        row.update({name: np.asarray(fn(state)) for name, fn in self.extra.items()})
        return row

    def _stats(self, nbrs) -> dict:
        s = {"steps": self.c["step"], "dt": self.run_plan["dt"], "steps_per_record": self.run_plan["steps_per_chunk"],
             "rebuilds": self.c["rebuilds"], "reallocations": self.c["reallocations"],
             "capacity": int(nbrs.idx.shape[1]), "wall_time": _time.time() - self.started}
        if self.resumed_from is not None:
            s["resumed_from_step"] = self.resumed_from
        return s

    def _write_rows(self, rows: list[dict]):
        if self.writer is not None and rows:
            self.writer.append_rows(_stack(rows))
            self.c["n_rows"] += len(rows)

    # -- the loop

    def run(self, state: State, nbrs, rows: list[dict]) -> Result:
        scene, sp = self.scene, self.scene.particles
        try:
            if self.c["chunk"] == 0 and not rows:  # a fresh run: record and check the initial state
                obs = _observe_fn(scene.model)(state, sp, scene.params)
                rows.append(self._row(state, obs))
                self._write_rows(rows[-1:])
                if self.writer is not None:
                    self.writer.flush()
                if self.run_plan["check"]:
                    flags, _ = _flags_fn(scene.model)(state, sp, scene.params, self._bounds())
                    if np.asarray(flags).any():
                        self._fail(state, state, nbrs, np.asarray(flags), 0, rows, initial=True)
            chunk = compiled_chunk(scene.model, self.run_plan["steps_per_chunk"])
            realloc_here = 0
            while self.c["chunk"] < self.n_chunks:
                b = self._bounds()
                out = chunk(state, nbrs, sp, scene.params, b)
                overflow, overflow_at, failed, done, flags, rebuilds, ke_max = jax.device_get(
                    (out["overflow"], out["overflow_at"], out["failed"], out["done"], out["flags"],
                     out["rebuilds"], out["ke_max"]))
                # An overflow before the failing step (or without failure) invalidates the steps
                # after it: redo the chunk with a larger list. An overflow that first appears in
                # the failing step itself may be its consequence (a particle thrown out of the
                # box, NaN positions): redo once, and if it recurs report the failure.
                same_step = bool(failed) and int(overflow_at) == int(done)
                if overflow and not (same_step and realloc_here > 0):
                    realloc_here += 1
                    self.c["reallocations"] += 1
                    if realloc_here > MAX_REALLOCATIONS_PER_CHUNK:
                        self._fail(state, state, nbrs, None, 0, rows, overflow=True)
                    extra_capacity = max(8, nbrs.idx.shape[1] // 4) * self.c["reallocations"]
                    nbrs = _search(scene.model).allocate(state.position, extra_capacity=extra_capacity)
                    continue  # redo this chunk from its start with the larger list
                realloc_here = 0
                if failed:
                    self._fail(out["state"], out["bad_state"], out["nbrs"], flags, int(done), rows, bounds=b,
                               overflow_too=bool(overflow))
                state, nbrs = out["state"], out["nbrs"]
                self.c["step"] += self.run_plan["steps_per_chunk"]
                self.c["rebuilds"] += int(rebuilds)
                self.c["ke_seen"] = max(self.c["ke_seen"], float(ke_max))
                self.c["chunk"] += 1
                rows.append(self._row(state, out["observables"]))
                self._after_chunk(state, nbrs, rows)
                if self.progress:
                    _progress(self.c["chunk"], self.n_chunks, float(state.time), self.started)
            if self.progress:
                sys.stderr.write("\n")
            stats = self._stats(nbrs)
            if self.writer is not None:
                self.writer.set_stats(stats)
                self.writer.set_status("finished")
                self.writer.close()
            return Result(state, _stack(rows), scene, stats)
        except SimulationError:
            raise
        except BaseException:  # KeyboardInterrupt, disk full, ...: leave the file marked and closed
            if self.writer is not None:
                try:
                    self.writer.set_status("interrupted")
                    self.writer.flush()
                except Exception:  # noqa: BLE001 - the original exception matters more
                    pass
            raise

    def _after_chunk(self, state: State, nbrs, rows: list[dict]):
        """Append the chunk's row, a snapshot (every snapshot_every records, and the last), and a
        checkpoint (every checkpoint_every records, and the last); the file is closed after."""
        if self.writer is None:
            return
        record, last = self.c["chunk"], self.c["chunk"] == self.n_chunks
        self._write_rows(rows[-1:])
        every = self.run_plan["snapshot_every"]
        if last or (every and record % every == 0):
            self.writer.add_snapshot(state, step=self.c["step"], record=record)
            self.c["n_snapshots"] = self.writer.n_snapshots
        if last or record % self.run_plan["checkpoint_every"] == 0:
            self.writer.set_stats(self._stats(nbrs))
            self.writer.write_checkpoint(state, nbrs, self.c)  # flushes and closes the file
        else:
            self.writer.flush()

    def _fail(self, good: State, bad: State, nbrs, flags, done: int, rows: list[dict], bounds=None,
              initial: bool = False, overflow: bool = False, overflow_too: bool = False):
        """Raise `SimulationError` for a failure found after ``done`` good steps of the current
        chunk; record the last good state (history row, snapshot, status in the file)."""
        scene = self.scene
        step_good = self.c["step"] + done
        t_good, t_bad = float(good.time), float(bad.time)
        if overflow:
            found = [{"cause": "neighbour_overflow", "worst": [],
                      "text": f"the neighbour list overflowed {MAX_REALLOCATIONS_PER_CHUNK + 1} times in one chunk "
                              f"after re-allocations (capacity {int(nbrs.idx.shape[1])}): particles are piling up"}]
            step_bad, t_bad = step_good + 1, t_good + float(scene.params.dt)
        else:
            found = failures.diagnose(bad, scene, bounds if bounds is not None else self._bounds(), flags)
            step_bad = step_good if initial else step_good + 1
            if overflow_too:
                found[-1]["text"] += " (the neighbour list also overflowed in this step)"
        cause = found[0]["cause"]
        if done > 0:  # the last good state lies inside the chunk: record it too
            obs = _observe_fn(scene.model)(good, scene.particles, scene.params)
            rows.append(self._row(good, obs))
        stats = dict(self._stats(nbrs), steps=step_good)
        result = Result(good, _stack(rows), scene, stats)
        where = "the initial state" if initial else f"step {step_bad}"
        kept = (f"the last good state (t = {t_good:.6g}, after step {step_good}) is kept in .result"
                + (f" and written to {self.path}" if self.writer is not None else ""))
        message = (f"run failed at t = {t_bad:.6g} ({where}), cause: {cause}\n  {failures.describe(found)}\n  {kept}")
        if self.writer is not None:
            try:
                if done > 0:
                    self._write_rows(rows[-1:])
                self.writer.add_snapshot(good, step=step_good, record=-1)
                self.writer.set_stats(stats)
                self.writer.set_status("failed", {"cause": cause, "causes": [f["cause"] for f in found],
                                                  "step": step_bad, "time": t_bad, "message": message,
                                                  "last_good_step": step_good, "last_good_time": t_good})
                self.writer.close()
            except Exception as e:  # noqa: BLE001 - still report the failure itself
                message += f"\n  (writing the failure to {self.path} failed: {e})"
        if self.progress:
            sys.stderr.write("\n")
        raise SimulationError(message, result, cause=cause, step=step_bad, time=t_bad,
                              causes=tuple(f["cause"] for f in found), worst=found, path=self.path)


def _stack(rows: list[dict]) -> dict:
    return {k: np.stack([np.asarray(r[k]) for r in rows]) for k in rows[0]} if rows else {}
