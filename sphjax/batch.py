"""Batches of runs that differ only in their physical coefficients: one vmapped rollout.

    result = sphjax.sweep(scene, t_end, sigma_1w=jnp.linspace(0.0, 0.8, 8))
    result.history["contact_angle"]          # [8, n_records]
    result.state.position                    # [8, N, d]

`sweep` vmaps the Verlet step over a batch of `Params` (any named σ entry, e.g. ``sigma_1w``,
or a Params field: ``rho0``, ``eta``, ``p0``, ``chi``, ``gravity``, ``sigma``; several at once,
all with the same leading length B). Every member starts from the scene's initial positions
and follows exactly the steps, time step and record schedule of ``sphjax.simulate(scene with
that member's params, t_end, ...)`` (`simulate.plan_run`), so each member equals its single
run to round-off (tested).

Neighbour lists. One list capacity for the batch (allocated on the host from the common
initial positions, with jax-md's headroom). Rebuilds are decided for the whole batch outside
the vmapped body (`rollout.batched_step`): a real ``lax.cond`` runs the vmapped jax-md update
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

from . import rollout
from .integrate import initial_state, time_step_limits
from .model import Model, Params, Scene
from .observables import run_observables
from .simulate import Result, SimulationError, plan_run

__all__ = ["sweep", "batch_params", "member_dt_limits"]

_FIELDS = ("sigma", "rho0", "eta", "p0", "chi", "gravity")
MAX_REALLOCATIONS_PER_CHUNK = 6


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
            _check_sigma_name(name, P, "sweep")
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


def _check_sigma_name(name: str, n_phases: int, who: str):
    from .model import sigma_indices
    try:
        sigma_indices(name, n_phases)
    except ValueError as err:
        raise ValueError(f"{who}: '{name}' is not a surface tension of this scene (phases 1..{n_phases} and w, "
                         f"e.g. sigma_12, sigma_1w): {err}") from None


def member(params_b: Params, i: int) -> Params:
    """The i-th member of batched params."""
    return jax.tree.map(lambda a: a[i], params_b)


def member_dt_limits(scene: Scene, params: Params) -> dict:
    """The four time-step criteria (`integrate.time_step_limits`) of one member's coefficients.

    Sound speed (γ p0/ρ_min)^(1/2); the velocity scale is the scene's (``info["velocity_scale"]``);
    σ_max over the whole σ matrix, as when the scene was built."""
    m = scene.model
    rho0, eta = np.asarray(params.rho0, float), np.asarray(params.eta, float)
    c = math.sqrt(m.gamma * float(params.p0) / float(rho0.min()))
    u = float(scene.info.get("velocity_scale", 0.0))
    g = float(np.linalg.norm(np.asarray(params.gravity, float)))
    return time_step_limits(m.h, c, u, float(np.max(eta / rho0)), g, float(np.max(np.asarray(params.sigma))),
                            float(rho0.min()))


def _check_members_dt(scene: Scene, params_b: Params, B: int, batched: dict, allow_unstable_dt: bool | None):
    allow = scene.info.get("allow_unstable_dt", False) if allow_unstable_dt is None else allow_unstable_dt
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
                f"scene's dt = {dt:.4g} is kept for every member; build the scene with a smaller dt_factor "
                f"(dt_factor <= {stable / dt * float(scene.info.get('dt_factor', _dt_factor(scene))):.3g}) or "
                f"pass allow_unstable_dt=True")


def _dt_factor(scene: Scene) -> float:
    kw = scene.info.get("kwargs", {})
    return float(kw.get("dt_factor", 1.0)) if kw.get("dt") is None else 1.0


# ----------------------------------------------------------------------------- neighbour lists


def _stack(trees):
    return jax.tree.map(lambda *a: jnp.stack(a), *trees)


def _broadcast(tree, B):
    return jax.tree.map(lambda a: jnp.broadcast_to(a, (B,) + jnp.shape(a)), tree)


@functools.lru_cache(maxsize=32)
def _forced_rebuild(model: Model):
    """Rebuild every member's list at its positions with the template's capacities (jitted)."""
    nsearch = rollout.search(model)
    half_box = 0.5 * np.asarray(model.domain.length)

    def rebuild(positions, template_b):
        local = positions - jnp.asarray(model.domain.lo, positions.dtype)
        far = dataclasses.replace(template_b, reference_position=local + jnp.asarray(half_box, positions.dtype))
        return jax.vmap(nsearch.update)(positions, far)

    return jax.jit(rebuild)


def allocate_batch(model: Model, positions, extra_capacity: int = 0):
    """One neighbour list per member, all with the same capacities (a batched NeighborList).

    Identical positions (a fresh sweep): one allocation, broadcast. Otherwise each member is
    allocated on the host, the one with most neighbours gives the template (its capacity plus
    ``extra_capacity``), and every member's list is rebuilt with that template; if a member still
    overflows (a larger cell occupancy), the headroom grows and it is tried again.
    """
    positions = jnp.asarray(positions)
    B = positions.shape[0]
    if bool(jnp.all(positions == positions[:1])):
        return _broadcast(rollout.allocate(model, positions[0], extra_capacity), B)
    for attempt in range(MAX_REALLOCATIONS_PER_CHUNK):
        lists = [rollout.allocate(model, positions[i], extra_capacity) for i in range(B)]
        worst = max(range(B), key=lambda i: (lists[i].max_occupancy, lists[i].cell_list_capacity or 0))
        nbrs = _forced_rebuild(model)(positions, _broadcast(lists[worst], B))
        if not bool(jnp.any(nbrs.did_buffer_overflow != 0)):
            return nbrs
        extra_capacity = max(8, lists[worst].idx.shape[1] // 4) * (attempt + 2)
    raise RuntimeError("sweep: could not allocate a common neighbour list for the batch")


# ----------------------------------------------------------------------------- the jitted chunk


class _Observe:
    """Hashable holder of the extra observables (scene closed over), identity-hashed."""

    def __init__(self, scene: Scene, fns: dict):
        self.scene, self.fns = scene, fns

    def __call__(self, state):
        return {name: fn(state, self.scene) for name, fn in self.fns.items()}


@functools.lru_cache(maxsize=16)
def _chunk_fn(model: Model, n_steps: int, observe: _Observe):
    bstep = rollout.batched_step(model)

    def chunk(states, nbrs, particles, params):
        def body(c, _):
            states, nbrs, rebuilds, updates = c
            states, nbrs, rebuilt, updated = bstep(states, nbrs, particles, params)
            return (states, nbrs, rebuilds + rebuilt.astype(jnp.int32), updates + updated.astype(jnp.int32)), None

        zero = jnp.zeros(states.time.shape, jnp.int32)
        carry = (states, nbrs, zero, jnp.zeros((), jnp.int32))
        (states, nbrs, rebuilds, updates), _ = jax.lax.scan(body, carry, None, length=n_steps)
        obs = _observations(states, particles, params, model, observe)
        return states, nbrs, (rebuilds, updates), obs

    return jax.jit(chunk)


def _observations(states, particles, params, model, observe):
    obs = jax.vmap(lambda s, p: run_observables(s, particles, p, model))(states, params)
    obs.update(jax.vmap(observe)(states))
    return obs


@functools.lru_cache(maxsize=16)
def _initial_fn(model: Model, observe: _Observe):
    def init(state, nbrs, particles, params_b):
        states = jax.vmap(lambda n, p: initial_state(state, n, particles, p, model))(nbrs, params_b)
        return states, _observations(states, particles, params_b, model, observe)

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

    Returns `sphjax.simulate.Result` with a leading batch axis B on every array: ``state``
    (positions ``[B, N, d]``, time ``[B]``, ...), ``history`` (numpy, ``[B, n_records, ...]``),
    ``scene`` (with the batched params), ``stats`` (steps, dt, steps_per_record, rebuilds per
    member, rebuild_steps (steps on which the batch ran the update), reallocations, capacity,
    wall_time, batch_size, devices, batched: {name: values}).

    A member that goes non-finite raises `SimulationError` (``.result`` holds the batch up to
    the last chunk in which all members were finite).
    """
    from . import validation
    validation.check_scene(scene)
    t0 = float(scene.state.time)
    validation.require_number("t_end", t_end, lo=t0, lo_open=True)
    if record_every is not None:
        validation.require_number("record_every", record_every, lo=0.0, lo_open=True)
    validation.require_number("n_records", n_records, lo=1, integer=True)
    from .simulate import _check_dt, _extra_observables
    _check_dt(scene, allow_unstable_dt)
    params_b, B = batch_params(scene.params, **batched)
    _check_members_dt(scene, params_b, B, batched, allow_unstable_dt)
    _extra_observables(scene, observables)  # validates the observables
    extra = dict(scene.info.get("observables", {}), **(observables or {}))
    observe = _Observe(scene, extra)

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
    state0 = put_r(scene.state)
    # the initial accelerations of each member (its own coefficients), as simulate's `prepare`
    states, obs = _initial_fn(model, observe)(state0, nbrs, particles, params_b)
    rows = [jax.device_get(obs)]
    chunk = _chunk_fn(model, steps_per_chunk, observe)
    stats = {"steps": 0, "dt": dt, "steps_per_record": steps_per_chunk, "reallocations": 0,
             "rebuilds": np.zeros(Bp, int), "rebuild_steps": 0, "batch_size": B, "devices": [str(d) for d in devs],
             "batched": {k: np.asarray(v).tolist() for k, v in batched.items()}}

    def result(states, rows, nbrs):
        history = {k: np.stack([np.asarray(r[k]) for r in rows], axis=1)[:B] for k in rows[0]}
        st = dict(stats, rebuilds=stats["rebuilds"][:B].tolist(), capacity=int(nbrs.idx.shape[-1]),
                  wall_time=_time.time() - started)
        return Result(jax.tree.map(lambda a: a[:B], states), history,
                      scene.replace(params=jax.tree.map(lambda a: a[:B], params_b)), st)

    done = 0
    realloc_here = 0
    while done < n_chunks:
        new_states, new_nbrs, rebuilds, obs = chunk(states, nbrs, particles, params_b)
        overflow = np.asarray(jax.device_get(new_nbrs.did_buffer_overflow))[:B]
        if overflow.any():
            realloc_here += 1
            stats["reallocations"] += 1
            if realloc_here > MAX_REALLOCATIONS_PER_CHUNK:
                raise SimulationError(f"sweep: the neighbour list kept overflowing (members "
                                      f"{np.flatnonzero(overflow).tolist()}) after re-allocations",
                                      result(states, rows, nbrs), cause="neighbour_overflow")
            extra_capacity = max(8, nbrs.idx.shape[-1] // 4) * stats["reallocations"]
            nbrs = put_b(allocate_batch(model, states.position, extra_capacity))
            continue  # redo the chunk from its start, for all members
        realloc_here = 0
        row = jax.device_get(obs)
        finite = np.asarray(jax.device_get(jax.vmap(lambda p, v: jnp.all(jnp.isfinite(p)) & jnp.all(jnp.isfinite(v)))(
            new_states.position, new_states.velocity)))[:B]
        if not finite.all():
            bad = np.flatnonzero(~finite).tolist()
            values = ", ".join(f"{k}={np.asarray(v)[bad].tolist()}" for k, v in batched.items())
            raise SimulationError(f"sweep: member(s) {bad} ({values}) became non-finite between t = "
                                  f"{float(np.asarray(states.time)[0]):.6g} and {float(np.asarray(new_states.time)[0]):.6g}; "
                                  f".result holds the batch up to the last finite record",
                                  result(states, rows, nbrs), cause="nan")
        states, nbrs = new_states, new_nbrs
        rebuilds, updates = jax.device_get(rebuilds)
        stats["rebuilds"] = stats["rebuilds"] + np.asarray(rebuilds)
        stats["rebuild_steps"] += int(updates)
        stats["steps"] += steps_per_chunk
        rows.append(row)
        done += 1
        if show:
            elapsed = _time.time() - started
            sys.stderr.write(f"\r  sweep of {B}: t = {float(np.asarray(states.time)[0]):.4g}  [{done}/{n_chunks} chunks]"
                             f"  {elapsed:.0f} s elapsed, ~{elapsed / done * (n_chunks - done):.0f} s left ")
            sys.stderr.flush()
    if show:
        sys.stderr.write("\n")
    return result(states, rows, nbrs)
