"""The host loop of a run: jitted chunks of steps with failure checks, host work between chunks.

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

`simulate` and `resume` (sphjax.simulate) set up a run plan and counters and hand them to
`HostLoop`.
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

from . import failures
from .integrate import verlet_step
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
def search_for(model: Model) -> NeighbourSearch:
    return NeighbourSearch(model)


@functools.lru_cache(maxsize=32)
def compiled_chunk(model: Model, n_steps: int) -> Callable:
    """``chunk(state, nbrs, particles, params, bounds) -> dict`` with keys state (the last good
    state), nbrs, overflow, overflow_at (the in-chunk index of the first overflowing step, −1
    if none), rebuilds, failed, done (good steps), flags, bad_state (the first
    failing state, if failed), ke_max (largest kinetic energy of the good steps), observables
    (`run_observables` of ``state``). ``bounds`` come from `failures.bounds` plus "enabled"."""
    search = search_for(model)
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


def _progress(done: int, total: int, t: float, started: float):
    elapsed = _time.time() - started
    eta = elapsed / done * (total - done) if done else math.nan
    sys.stderr.write(f"\r  t = {t:.4g}  [{done}/{total} chunks]  {elapsed:.0f} s elapsed, ~{eta:.0f} s left ")
    sys.stderr.flush()


class HostLoop:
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
            self.writer.append_rows(stack_rows(rows))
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
                    nbrs = search_for(scene.model).allocate(state.position, extra_capacity=extra_capacity)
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
            return Result(state, stack_rows(rows), scene, stats)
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
        result = Result(good, stack_rows(rows), scene, stats)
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


def stack_rows(rows: list[dict]) -> dict:
    return {k: np.stack([np.asarray(r[k]) for r in rows]) for k in rows[0]} if rows else {}
