"""Batches of runs that differ only in their physical coefficients: one vmapped rollout.

    result = sphjax.sweep(scene, t_end, sigma_1w=jnp.linspace(0.0, 0.8, 8))
    result.history["contact_angle"]          # [8, n_records]
    result.state.position                    # [8, N, d]

`sweep` vmaps the Verlet step over a batch of `Params` (any named σ entry, e.g. ``sigma_1w``,
or a Params field: ``rho0``, ``eta``, ``p0``, ``chi``, ``gravity``, ``sigma``; several at once,
all with the same leading length B). Every member starts from the scene's initial positions
and follows exactly the steps, time step and record schedule of ``sphjax.simulate(scene with
that member's params, t_end, ...)`` (`engine.plan_run`), so each member equals its single
run to round-off (tested).

Neighbour lists. One list capacity for the batch (allocated on the host from the common
initial positions, with jax-md's headroom). Rebuilds are decided for the whole batch outside
the vmapped body (`engine.steps.batched_step`): a real ``lax.cond`` runs the vmapped jax-md update
only on steps where some member moved beyond its skin, and inside it each member rebuilds
exactly when its own skin test says so (as in its single run). An overflow of any member
re-allocates for all members (capacity of the member with most neighbours, plus headroom) and
redoes the chunk from its start.

Devices. The batch axis is sharded over all local devices (`jax.sharding.NamedSharding` on a
1-D mesh; with `jax.distributed` initialised, over all hosts' devices too): members are
independent, so each device runs its share and only the rebuild decision (one boolean) is
reduced across devices. A batch that does not divide the device count is padded with copies of
its last member, which are dropped from the result.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import sys
import time as _time

import jax
import jax.numpy as jnp
import numpy as np

from .. import validation
from ..engine import Result, SimulationError, allocate_batch, plan_run
from ..engine.host import builtin_observables, progress_line
from ..engine.neighbour_lists import NeighbourOverflow, with_room
from ..engine.result import stack_rows
from ..engine.scan import chunked_scan
from ..engine.simulation import check_dt, check_schedule, recorded_observables
from ..engine.steps import batched_step
from ..integrate import initial_state, time_step_limits
from ..model import Model, Params, Scene
from .window import check_sigma_name

__all__ = ["sweep", "batch_params", "member_dt_limits"]

_FIELDS = ("sigma", "rho0", "eta", "p0", "chi", "gravity")


# ----------------------------------------------------------------------------- parameters


def batch_params(params: Params, **batched) -> tuple[Params, int]:
    """Params with a leading batch axis: every leaf broadcast to B, then the batched entries set.

    Named σ entries (``sigma_1w=[...]``) take B values; fields take arrays whose leading axis is
    B (``eta=[[0.1, 0.1], [0.2, 0.1]]``, ``p0=[...]``). Returns ``(params_b, B)``.
    """
    if not batched:
        raise ValueError("sweep: give at least one batched parameter, e.g. sigma_1w=jnp.linspace(0, 1, 8)")
    P = params.n_phases
    values, sizes = {}, {}
    for name, v in batched.items():
        if name == "dt":
            raise ValueError("sweep: dt cannot be batched (all members share the scene's time step and record "
                             "schedule); build scenes with different dt_factor and run them separately")
        if name.startswith("sigma_"):
            check_sigma_name(name, P, "sweep")
        elif name not in _FIELDS:
            raise ValueError(f"sweep: unknown parameter '{name}'; batch a named surface tension (sigma_12, "
                             f"sigma_1w, ...) or one of {', '.join(_FIELDS)}")
        try:
            arr = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(f"sweep: {name} must be an array of numbers, got {v!r}") from None
        if arr.ndim == 0:
            raise ValueError(f"sweep: {name} must have a leading batch axis (got a scalar {float(arr)}); "
                             f"pass e.g. {name}=[{float(arr)}] for a batch of one")
        expected = () if name.startswith("sigma_") else np.shape(getattr(params, name))
        if arr.shape[1:] != expected:
            raise ValueError(f"sweep: {name} must have shape [B{''.join(', ' + str(s) for s in expected)}], "
                             f"got {list(arr.shape)}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"sweep: {name} has non-finite values: {arr}")
        values[name], sizes[name] = arr, arr.shape[0]
    if len(set(sizes.values())) != 1:
        raise ValueError(f"sweep: all batched parameters must have the same length, got "
                         f"{', '.join(f'{k}: {n}' for k, n in sizes.items())}")
    B = next(iter(sizes.values()))
    if B < 1:
        raise ValueError("sweep: the batch is empty")
    dtype = params.sigma.dtype
    pb = jax.tree.map(lambda a: jnp.broadcast_to(a, (B,) + a.shape), params)
    fields = {k: jnp.asarray(v, dtype) for k, v in values.items() if not k.startswith("sigma_")}
    if fields:
        pb = dataclasses.replace(pb, **fields)
    named = {k: jnp.asarray(v, dtype) for k, v in values.items() if k.startswith("sigma_")}
    if named:
        pb = pb.replace(**named)
    for name, arr in values.items():
        if name.startswith("sigma") and np.any(arr < 0):
            raise ValueError(f"sweep: {name} must be >= 0, got {arr}")
    return pb, B


def member(params_b: Params, i: int) -> Params:
    """The i-th member of batched params."""
    return jax.tree.map(lambda a: a[i], params_b)


def member_dt_limits(scene: Scene, params: Params) -> dict:
    """The four time-step criteria (`integrate.time_step_limits`) of one member's coefficients.

    Sound speed (γ p0/ρ_min)^(1/2); the velocity scale is the scene's (``scales.velocity_scale``);
    σ_max over the whole σ matrix, as when the scene was built."""
    m = scene.model
    rho0, eta = np.asarray(params.rho0, float), np.asarray(params.eta, float)
    c = math.sqrt(m.gamma * float(params.p0) / float(rho0.min()))
    u = float(scene.scales.velocity_scale) if scene.scales is not None else 0.0
    g = float(np.linalg.norm(np.asarray(params.gravity, float)))
    return time_step_limits(m.h, c, u, float(np.max(eta / rho0)), g, float(np.max(np.asarray(params.sigma))),
                            float(rho0.min()))


def _check_members_dt(scene: Scene, params_b: Params, B: int, batched: dict, allow_unstable_dt: bool | None):
    scene_allows = scene.scales is not None and scene.scales.allow_unstable_dt
    allow = scene_allows if allow_unstable_dt is None else allow_unstable_dt
    if allow:
        return
    dt = float(scene.params.dt)
    for i in range(B):
        limits = member_dt_limits(scene, member(params_b, i))
        stable = min(limits.values())
        if dt > stable * (1.0 + 1e-9):
            which = min(limits, key=limits.get)
            values = ", ".join(f"{k}={np.asarray(v)[i].tolist()}" for k, v in batched.items())
            raise ValueError(
                f"sweep: member {i} ({values}) needs dt <= {stable:.4g} by the {which} criterion, but the "
                f"scene's dt = {dt:.4g} is kept for every member; build the scene with a dt_factor "
                f"{stable / dt:.3g} times as large (or smaller) or pass allow_unstable_dt=True")




# ----------------------------------------------------------------------------- the jitted chunk


class _Observe:
    """Hashable holder of the recorded observables (scene closed over), identity-hashed:
    ``observe(state, particles, params)`` gives the built-in ones and ``fns``."""

    def __init__(self, scene: Scene, fns: dict):
        self.scene, self.fns = scene, fns
        self.builtin = builtin_observables(scene.model)

    def __call__(self, state, particles, params):
        return dict(self.builtin(state, particles, params), **{n: fn(state, self.scene) for n, fn in self.fns.items()})


@functools.lru_cache(maxsize=16)
def _chunk_fn(model: Model, n_steps: int, observe: _Observe):
    """One record's chunk of the batch: `chunked_scan` of `batched_step`, observed at its end."""
    run = chunked_scan(batched_step(model), n_steps, chunk=n_steps, observe=observe, batched=True)

    def chunk(states, nbrs, particles, params):
        states, nbrs, aux = run(states, nbrs, particles, params)
        finite = jax.vmap(lambda s: jnp.all(jnp.isfinite(s.position)) & jnp.all(jnp.isfinite(s.velocity)))(states)
        return states, nbrs, dict(aux, observed=jax.tree.map(lambda a: a[0], aux["observed"]), finite=finite)

    return jax.jit(chunk)


@functools.lru_cache(maxsize=16)
def _initial_fn(model: Model, observe: _Observe):
    def init(state, nbrs, particles, params_b):
        states = jax.vmap(lambda n, p: initial_state(state, n, particles, p, model))(nbrs, params_b)
        return states, jax.vmap(observe, in_axes=(0, None, 0))(states, particles, params_b)

    return jax.jit(init)


# ----------------------------------------------------------------------------- sharding


def _mesh(devices):
    from jax.sharding import AxisType
    return jax.make_mesh((len(devices),), ("batch",), axis_types=(AxisType.Auto,), devices=devices)


def _resolve_devices(devices):
    if devices is None or devices == "all":
        return list(jax.devices())
    if isinstance(devices, int):
        if not 1 <= devices <= len(jax.devices()):
            raise ValueError(f"sweep: devices={devices} but {len(jax.devices())} device(s) are available")
        return list(jax.devices())[:devices]
    return list(devices)


# ----------------------------------------------------------------------------- sweep


def sweep(scene: Scene, t_end: float, record_every: float | None = None, n_records: int = 50,
          observables: dict | None = None, progress: bool | None = None, *, devices=None,
          allow_unstable_dt: bool | None = None, **batched) -> Result:
    """Run ``scene`` for a batch of coefficients in one vmapped rollout; return a batched `Result`.

        sweep(scene, t_end, sigma_1w=jnp.linspace(0, 1, 8))
        sweep(scene, t_end, sigma_1w=[0.2, 0.4], sigma_2w=[0.4, 0.2])      # pairs, B = 2

    batched       named σ entries (``sigma_1w=[...]``, B values) or Params fields (``eta=[B, P]``,
                  ``p0=[B]``, ...); all with the same length B. ``dt`` cannot be batched.
    t_end, record_every, n_records, observables, progress   as in `sphjax.simulate` (same step
                  count, same record schedule: one record per chunk of steps, plus t = 0).
    devices       None / "all": shard the batch over all devices (`jax.devices()`, i.e. all hosts
                  once `jax.distributed` is initialised); an int: the first n; or a list.
                  One device: no sharding.
    allow_unstable_dt  accept members whose coefficients need a smaller dt than the scene's
                  (default: the scene's choice; otherwise ValueError naming the member).

    Returns `sphjax.Result` with a leading batch axis B on every array: ``state``
    (positions ``[B, N, d]``, time ``[B]``, ...), ``history`` (numpy, ``[B, n_records, ...]``),
    ``scene`` (with the batched params), ``stats`` (steps, dt, steps_per_record, rebuilds per
    member, rebuild_steps (steps on which the batch ran the update), reallocations, capacity,
    wall_time, batch_size, devices, batched: {name: values}).

    A member that goes non-finite raises `SimulationError` (``.result`` holds the batch up to
    the last chunk in which all members were finite).
    """

    validation.check_scene(scene)
    t0 = float(scene.state.time)
    check_schedule(t0, t_end, record_every, n_records)
    check_dt(scene, allow_unstable_dt)
    params_b, B = batch_params(scene.params, **batched)
    _check_members_dt(scene, params_b, B, batched, allow_unstable_dt)
    observe = _Observe(scene, recorded_observables(scene, observables))

    devs = _resolve_devices(devices)
    n_dev = len(devs)
    Bp = int(math.ceil(B / n_dev) * n_dev)
    if Bp > B:  # pad with copies of the last member (dropped from the result)
        params_b = jax.tree.map(lambda a: jnp.concatenate([a, jnp.broadcast_to(a[-1:], (Bp - B,) + a.shape[1:])]),
                                params_b)
    put_b = put_r = lambda x: x  # noqa: E731
    if n_dev > 1:
        from jax.sharding import NamedSharding, PartitionSpec
        mesh = _mesh(devs)
        put_b = functools.partial(jax.device_put, device=NamedSharding(mesh, PartitionSpec("batch")))
        put_r = functools.partial(jax.device_put, device=NamedSharding(mesh, PartitionSpec()))

    model, particles = scene.model, put_r(scene.particles)
    dt = float(scene.params.dt)
    steps_per_chunk, n_chunks = plan_run(t0, float(t_end), dt, record_every, n_records)
    show = n_chunks > 20 if progress is None else bool(progress)
    started = _time.time()

    nbrs = put_b(allocate_batch(model, jnp.broadcast_to(scene.state.position, (Bp,) + scene.state.position.shape)))
    params_b = put_b(params_b)
    # the initial accelerations of each member (its own coefficients), as simulate's `prepare`
    states, obs = _initial_fn(model, observe)(put_r(scene.state), nbrs, particles, params_b)
    rows = [jax.device_get(obs)]
    chunk = _chunk_fn(model, steps_per_chunk, observe)
    stats = {"steps": 0, "dt": dt, "steps_per_record": steps_per_chunk, "reallocations": 0,
             "rebuilds": np.zeros(Bp, int), "rebuild_steps": 0, "batch_size": B, "devices": [str(d) for d in devs],
             "batched": {k: np.asarray(v).tolist() for k, v in batched.items()}}

    def result(states, rows, nbrs):
        st = dict(stats, rebuilds=stats["rebuilds"][:B].tolist(), capacity=int(nbrs.idx.shape[-1]),
                  wall_time=_time.time() - started)
        return Result(jax.tree.map(lambda a: a[:B], states), {k: v[:B] for k, v in stack_rows(rows, axis=1).items()},
                      scene.replace(params=jax.tree.map(lambda a: a[:B], params_b)), st)

    for done in range(1, n_chunks + 1):
        try:
            (new_states, new_nbrs, aux), nbrs, k = with_room(
                lambda nb: chunk(states, nb, particles, params_b), nbrs,
                lambda extra: put_b(allocate_batch(model, states.position, extra)),
                overflowed=lambda out, k: bool(out[2]["overflow"]), reallocations=stats["reallocations"])
        except NeighbourOverflow as err:
            raise SimulationError(f"sweep: {err}", result(states, rows, err.nbrs), cause="neighbour_overflow") from None
        stats["reallocations"] += k
        finite = np.asarray(jax.device_get(aux["finite"]))[:B]
        if not finite.all():
            bad = np.flatnonzero(~finite).tolist()
            values = ", ".join(f"{k}={np.asarray(v)[bad].tolist()}" for k, v in batched.items())
            raise SimulationError(f"sweep: member(s) {bad} ({values}) became non-finite between t = "
                                  f"{float(np.asarray(states.time)[0]):.6g} and {float(np.asarray(new_states.time)[0]):.6g}; "
                                  f".result holds the batch up to the last finite record",
                                  result(states, rows, nbrs), cause="nan")
        states, nbrs = new_states, new_nbrs
        stats["rebuilds"] = stats["rebuilds"] + np.asarray(jax.device_get(aux["rebuilds"]))
        stats["rebuild_steps"] += int(aux["rebuild_steps"])
        stats["steps"] += steps_per_chunk
        rows.append(jax.device_get(aux["observed"]))
        if show:
            progress_line(f"sweep of {B}: ", done, n_chunks, float(np.asarray(states.time)[0]), started)
    if show:
        sys.stderr.write("\n")
    return result(states, rows, nbrs)
