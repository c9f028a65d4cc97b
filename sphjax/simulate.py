"""The rollout: jitted chunks of `lax.scan` steps, host checks between chunks.

    simulate(scene, t_end) -> Result

Between chunks, on the host: neighbour-list overflow -> re-allocate with more room and redo the
chunk from its start (no step lost, none applied twice); NaN / Inf -> `SimulationError` with the
last good state; then the chunk's observables are recorded and the progress line advanced.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import sys
import time as _time
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from .integrate import initial_state, verlet_step
from .model import Model, Scene, State
from .neighbours import NeighbourSearch
from .observables import run_observables


class SimulationError(RuntimeError):
    """A run failed; ``result`` holds everything computed up to the last good state."""

    def __init__(self, message: str, result: "Result"):
        super().__init__(message)
        self.result = result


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
    """``chunk(state, nbrs, particles, params) -> (state, nbrs, overflow, rebuilds, observables)``."""
    search = _search(model)
    step = verlet_step(search)

    def body(carry, _):
        state, nbrs, overflow, rebuilds, particles, params = carry
        new_state, new_nbrs = step(state, nbrs, particles, params)
        rebuilt = jnp.any(new_nbrs.reference_position != nbrs.reference_position)
        carry = (new_state, new_nbrs, overflow | (new_nbrs.did_buffer_overflow != 0),
                 rebuilds + rebuilt.astype(jnp.int32), particles, params)
        return carry, None

    def chunk(state, nbrs, particles, params):
        carry = (state, nbrs, jnp.zeros((), bool), jnp.zeros((), jnp.int32), particles, params)
        (state, nbrs, overflow, rebuilds, _, _), _ = jax.lax.scan(body, carry, None, length=n_steps)
        return state, nbrs, overflow, rebuilds, run_observables(state, particles, params, model)

    return jax.jit(chunk)


def prepare(scene: Scene, extra_capacity: int = 0):
    """Neighbour list and initial accelerations for ``scene``: ``(state, nbrs)``."""
    search = _search(scene.model)
    nbrs = search.allocate(scene.state.position, extra_capacity=extra_capacity)
    state = initial_state(scene.state, nbrs, scene.particles, scene.params, scene.model)
    return state, nbrs


def _progress(done: int, total: int, t: float, started: float):
    elapsed = _time.time() - started
    eta = elapsed / done * (total - done) if done else math.nan
    sys.stderr.write(f"\r  t = {t:.4g}  [{done}/{total} chunks]  {elapsed:.0f} s elapsed, ~{eta:.0f} s left ")
    sys.stderr.flush()


def simulate(scene: Scene, t_end: float, record_every: float | None = None, n_records: int = 50,
             observables: dict | None = None, progress: bool | None = None) -> Result:
    """Run ``scene`` to ``t_end`` and return a `Result`.

    record_every  time between records (default t_end / n_records). Records fall on whole
                  steps, so the run ends at most one step per record past t_end.
    observables   extra ``{name: fn(state, scene) -> array}`` recorded with the built-in ones.
    progress      print a progress line (default: when the run has more than 20 records).
    """
    if not t_end > 0:
        raise ValueError(f"t_end must be > 0, got {t_end}")
    dt = float(scene.params.dt)
    total_steps = max(1, math.ceil(t_end / dt - 1e-9))
    if record_every is not None:
        n_records = max(1, math.ceil(t_end / record_every - 1e-9))
    n_chunks = min(n_records, total_steps)
    steps_per_chunk = math.ceil(total_steps / n_chunks)  # overshoots t_end by < n_chunks steps
    progress = n_chunks > 20 if progress is None else progress
    observables = dict(scene.info.get("observables", {}), **(observables or {}))
    extra = {name: jax.jit(functools.partial(fn, scene=scene)) for name, fn in observables.items()}

    state, nbrs = prepare(scene)
    rows: list[dict] = []
    stats = {"steps": 0, "dt": dt, "steps_per_record": steps_per_chunk, "rebuilds": 0,
             "reallocations": 0, "capacity": int(nbrs.idx.shape[1])}
    started = _time.time()

    def record(s: State, obs: dict):
        row = {k: np.asarray(v) for k, v in obs.items()}
        row.update({name: np.asarray(fn(s)) for name, fn in extra.items()})
        rows.append(row)

    record(state, run_observables(state, scene.particles, scene.params, scene.model))
    chunk = compiled_chunk(scene.model, steps_per_chunk)
    done = 0
    while done < n_chunks:
        new_state, new_nbrs, overflow, rebuilds, obs = chunk(state, nbrs, scene.particles, scene.params)
        if bool(overflow):
            stats["reallocations"] += 1
            extra_capacity = max(8, nbrs.idx.shape[1] // 4) * stats["reallocations"]
            nbrs = _search(scene.model).allocate(state.position, extra_capacity=extra_capacity)
            stats["capacity"] = int(nbrs.idx.shape[1])
            continue  # redo this chunk from its start with the larger list
        if not (np.isfinite(np.asarray(new_state.position)).all() and np.isfinite(np.asarray(new_state.velocity)).all()):
            result = Result(state, _stack(rows), scene, dict(stats, wall_time=_time.time() - started))
            raise SimulationError(
                f"non-finite positions or velocities between t = {float(state.time):.6g} and "
                f"t = {float(state.time) + steps_per_chunk * dt:.6g} (steps {stats['steps']}–"
                f"{stats['steps'] + steps_per_chunk}); the last good state is kept in .result", result)
        state, nbrs = new_state, new_nbrs
        stats["steps"] += steps_per_chunk
        stats["rebuilds"] += int(rebuilds)
        record(state, obs)
        done += 1
        if progress:
            _progress(done, n_chunks, float(state.time), started)
    if progress:
        sys.stderr.write("\n")
    stats["wall_time"] = _time.time() - started
    return Result(state, _stack(rows), scene, stats)


def _stack(rows: list[dict]) -> dict:
    return {k: np.stack([r[k] for r in rows]) for k in rows[0]} if rows else {}
