"""The host loop of `simulate` and `resume`: guarded chunks, host work between them.

A chunk is `scan.chunked_scan` of the Verlet step with the failure guard
(`sphjax.failures.step_flags` on every new state) and the built-in observables
(`observables.run_observables`) of its last good state (`compiled_chunk`). Between chunks, on
the host: a neighbour-list overflow re-allocates the list and redoes the chunk from its start
(`neighbour_lists.with_room`: no step lost, none applied twice); a failure raises
`SimulationError` naming the time, the step, the cause and the worst particles, with the last
good state in ``.result`` (and in the output file); then the chunk's observables are recorded,
the output file extended (history rows, a snapshot every ``snapshot_every`` records and at the
end, a checkpoint) and the progress line advanced.
"""
from __future__ import annotations

import functools
import math
import sys
import time as _time
from pathlib import Path
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from .. import failures
from ..model import Model, Scene, State
from ..observables import run_observables
from .neighbour_lists import MAX_REALLOCATIONS, NeighbourOverflow, allocate, with_room
from .result import Result, SimulationError, stack_rows
from .scan import chunked_scan
from .steps import make_step


@functools.lru_cache(maxsize=32)
def failure_guard(model: Model, walls=None) -> Callable:
    """``guard(state, particles, params, bounds) -> (flags, ke, bad)``: `failures.step_flags`,
    bad when any flag is raised and ``bounds["enabled"]``. ``walls``: the scene's solid (a
    hashable `geometry.Shape`, closed over: the penetration check; None: not checked)."""
    def guard(state, particles, params, bounds):
        flags, ke = failures.step_flags(state, particles, params, model, bounds, walls)
        return flags, ke, jnp.any(flags) & bounds["enabled"]

    return guard


@functools.lru_cache(maxsize=32)
def builtin_observables(model: Model) -> Callable:
    """``observe(state, particles, params)``: `observables.run_observables` of ``model``."""
    return lambda state, particles, params: run_observables(state, particles, params, model)


@functools.lru_cache(maxsize=32)
def compiled_chunk(model: Model, n_steps: int, walls=None) -> Callable:
    """``chunk(state, nbrs, particles, params, bounds) -> dict``: ``n_steps`` guarded steps as one
    chunk. Keys: state (the last good state), nbrs, overflow, overflow_at (the in-chunk index of
    the first overflowing step, −1 if none), rebuilds, failed, done (good steps), flags,
    bad_state (the first failing state, if failed), ke_max (largest kinetic energy of the good
    steps), observables (`run_observables` of ``state``). ``bounds`` come from
    `failures.bounds` plus "enabled"; ``walls``: the scene's solid (``scene.walls``, static),
    whose signed distance the guard's penetration check reads (None: no check)."""
    run = chunked_scan(make_step(model), n_steps, chunk=n_steps, observe=builtin_observables(model),
                       guard=failure_guard(model, walls))

    def chunk(state, nbrs, particles, params, bounds):
        state, nbrs, aux = run(state, nbrs, particles, params, bounds)
        observed = jax.tree.map(lambda a: a[0], aux.pop("observed"))
        return dict(aux, state=state, nbrs=nbrs, observables=observed)

    return jax.jit(chunk)


@functools.lru_cache(maxsize=32)
def _flags_fn(model: Model, walls=None) -> Callable:
    return jax.jit(lambda state, particles, params, b: failures.step_flags(state, particles, params, model, b, walls))


@functools.lru_cache(maxsize=32)
def observe_fn(model: Model) -> Callable:
    """`run_observables` of ``model`` jitted: ``f(state, particles, params) -> dict``."""
    return jax.jit(builtin_observables(model))


def progress_line(what: str, done: int, total: int, t: float, started: float):
    """Rewrite the progress line on stderr: time, chunks done, elapsed and remaining seconds."""
    elapsed = _time.time() - started
    eta = elapsed / done * (total - done) if done else math.nan
    sys.stderr.write(f"\r  {what}t = {t:.4g}  [{done}/{total} chunks]  {elapsed:.0f} s elapsed, ~{eta:.0f} s left ")
    sys.stderr.flush()


class HostLoop:
    """The host loop shared by `simulate` and `resume` (module docstring)."""

    def __init__(self, scene: Scene, run: dict, counters: dict, extra: dict, progress, out=None, reopen=False):
        from .. import io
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

    def _chunk(self, chunk, state, nbrs, bounds):
        """One chunk with room: redo it from its start with a larger list while it overflowed.
        An overflow that first appears in the failing step itself may be its consequence (a
        particle thrown out of the box, NaN positions): redo once, and if it recurs report the
        failure."""
        sp, params = self.scene.particles, self.scene.params

        def attempt(nb):
            out = chunk(state, nb, sp, params, bounds)
            return out, jax.device_get({k: out[k] for k in ("overflow", "overflow_at", "failed", "done", "flags",
                                                             "rebuilds", "ke_max")})

        def overflowed(out, k):
            h = out[1]
            same_step = bool(h["failed"]) and int(h["overflow_at"]) == int(h["done"])
            return bool(h["overflow"]) and not (same_step and k > 0)

        def reallocate(extra):
            return allocate(self.scene.model, state.position, extra)

        try:
            (out, h), nbrs, k = with_room(attempt, nbrs, reallocate, overflowed=overflowed,
                                          reallocations=self.c["reallocations"])
        except NeighbourOverflow as err:
            self.c["reallocations"] += MAX_REALLOCATIONS + 1
            self._fail(state, state, err.nbrs, None, 0, self._rows, overflow=True)
        self.c["reallocations"] += k
        return out, h

    # -- the loop

    def run(self, state: State, nbrs, rows: list[dict]) -> Result:
        scene, sp = self.scene, self.scene.particles
        self._rows = rows
        try:
            if self.c["chunk"] == 0 and not rows:  # a fresh run: record and check the initial state
                obs = observe_fn(scene.model)(state, sp, scene.params)
                rows.append(self._row(state, obs))
                self._write_rows(rows[-1:])
                if self.writer is not None:
                    self.writer.flush()
                if self.run_plan["check"]:
                    flags, _ = _flags_fn(scene.model, scene.walls)(state, sp, scene.params, self._bounds())
                    if np.asarray(flags).any():
                        self._fail(state, state, nbrs, np.asarray(flags), 0, rows, initial=True)
            chunk = compiled_chunk(scene.model, self.run_plan["steps_per_chunk"], scene.walls)
            while self.c["chunk"] < self.n_chunks:
                b = self._bounds()
                out, h = self._chunk(chunk, state, nbrs, b)
                if h["failed"]:
                    self._fail(out["state"], out["bad_state"], out["nbrs"], h["flags"], int(h["done"]), rows,
                               bounds=b, overflow_too=bool(h["overflow"]))
                state, nbrs = out["state"], out["nbrs"]
                self.c["step"] += self.run_plan["steps_per_chunk"]
                self.c["rebuilds"] += int(h["rebuilds"])
                self.c["ke_seen"] = max(self.c["ke_seen"], float(h["ke_max"]))
                self.c["chunk"] += 1
                rows.append(self._row(state, out["observables"]))
                self._after_chunk(state, nbrs, rows)
                if self.progress:
                    progress_line("", self.c["chunk"], self.n_chunks, float(state.time), self.started)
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
                      "text": f"the neighbour list overflowed {MAX_REALLOCATIONS + 1} times in one chunk "
                              f"after re-allocations (capacity {int(nbrs.idx.shape[1])}): particles are piling up"}]
            step_bad, t_bad = step_good + 1, t_good + float(scene.params.dt)
        else:
            found = failures.diagnose(bad, scene, bounds if bounds is not None else self._bounds(), flags)
            step_bad = step_good if initial else step_good + 1
            if overflow_too:
                found[-1]["text"] += " (the neighbour list also overflowed in this step)"
        cause = found[0]["cause"]
        if done > 0:  # the last good state lies inside the chunk: record it too
            obs = observe_fn(scene.model)(good, scene.particles, scene.params)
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


