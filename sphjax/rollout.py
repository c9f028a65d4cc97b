"""Pure, differentiable, vmappable rollouts: K steps of `integrate.verlet_step` as one function.

    roll = rollout.make_rollout(model, n_steps=2000)          # jit / jvp / grad / vmap it
    state, nbrs, aux = roll(state, nbrs, particles, params)
    state, nbrs, aux = rollout.run(scene, n_steps, params, state)   # host driver: allocation, overflow

`make_rollout` returns a pure function of ``(state, nbrs, particles, params)``: no host
callbacks, no Python control flow on traced values, so `jax.jvp`, `jax.grad`, `jax.vmap` and
`jax.jit` all apply. The steps are grouped in chunks; with ``checkpoint=True`` every chunk and
every step inside it is wrapped in `jax.checkpoint`, so reverse mode stores one carry per chunk
boundary plus one per step of the chunk being replayed (memory ~ (K/c + c) carries, c the chunk
length; default c ≈ √K), not the residuals of all K steps.

Neighbour lists. The list is an input, allocated on the host (`allocate`; capacities are
Python ints). Inside the rollout jax-md's skin update runs every step (rebuild once a particle
moved more than skin/2). Its indices are integers and carry no tangent; the pair geometry masks
padded slots (`neighbours.pair_geometry`), so gradients see only real pairs. A rebuild changes
which pairs are listed but not the forces (pairs beyond the cutoff have zero weight), so the
rollout is differentiable across rebuilds. Overflow is not an error inside the function: it is
returned in ``aux["overflow"]`` and the host driver (`run`) re-allocates with more room and
redoes the rollout from its start. Under `vmap` jax-md's ``lax.cond`` becomes a select that
computes the rebuild every step; `sphjax.batch` therefore decides rebuilds for the whole batch
outside the vmapped body (`batched_step`).

Damping. ``damping=λ`` multiplies the velocity by exp(−λ Δt) after every step (a linear
friction, operator-split). A static equilibrium (v = 0, forces balanced) is unchanged by it,
which is what `sphjax.sensitivity` uses: the measured window relaxes towards the equilibrium of
the perturbed parameters faster and its tangent does not grow.
"""
from __future__ import annotations

import dataclasses
import functools
import math
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from .integrate import jitted_initial_state, verlet_step
from .model import Model, Params, Particles, Scene, State
from .neighbours import NeighbourSearch

__all__ = ["make_rollout", "make_step", "run", "allocate", "search", "default_chunk", "plan_chunks",
           "FrozenList", "batched_step", "needs_rebuild"]


@functools.lru_cache(maxsize=32)
def search(model: Model) -> NeighbourSearch:
    """The (cached) `NeighbourSearch` of a model: one per model, so compiled code is shared."""
    return NeighbourSearch(model)


def allocate(model: Model, position, extra_capacity: int = 0):
    """A neighbour list for ``position`` (host; not jittable)."""
    return search(model).allocate(position, extra_capacity=extra_capacity)


@dataclasses.dataclass(frozen=True)
class FrozenList:
    """A `NeighbourSearch` stand-in whose ``update`` returns the list unchanged.

    `integrate.verlet_step(FrozenList(model))` is the Verlet step with the neighbour list
    updated by the caller (before the step, at the drifted positions): what a batch needs,
    where the rebuild is decided for all members at once."""

    model: Model

    def update(self, position, nbrs):  # noqa: ARG002 - the caller has updated the list already
        return nbrs


def make_step(model: Model, damping: float = 0.0, frozen_list: bool = False) -> Callable:
    """``step(state, nbrs, particles, params) -> (state, nbrs)``: one `integrate.verlet_step`,
    then the velocity damped by exp(−damping Δt) (no damping: exactly `verlet_step`)."""
    base = verlet_step(FrozenList(model) if frozen_list else search(model))
    if not damping:
        return base

    def step(state, nbrs, particles, params):
        state, nbrs = base(state, nbrs, particles, params)
        factor = jnp.exp(-damping * params.dt).astype(state.velocity.dtype)
        return state.replace(velocity=state.velocity * factor), nbrs

    return step


def default_chunk(n_steps: int) -> int:
    """Chunk length ≈ √K (memory-optimal two-level checkpointing)."""
    return max(1, int(math.ceil(math.sqrt(max(1, n_steps)))))


def plan_chunks(n_steps: int, chunk: int | None) -> tuple[int, int, int]:
    """``(chunk, n_full, remainder)`` with n_full·chunk + remainder = n_steps."""
    chunk = default_chunk(n_steps) if chunk is None else int(chunk)
    if chunk < 1:
        raise ValueError(f"chunk must be >= 1, got {chunk}")
    chunk = min(chunk, max(1, n_steps))
    return chunk, n_steps // chunk, n_steps % chunk


def make_rollout(model: Model, n_steps: int, chunk: int | None = None, damping: float = 0.0,
                 observe: Callable | None = None, checkpoint: bool = True) -> Callable:
    """``roll(state, nbrs, particles, params) -> (state, nbrs, aux)``: ``n_steps`` Verlet steps.

    chunk       steps per chunk (default ≈ √n_steps); a shorter last chunk takes the rest.
    damping     velocity damping rate λ (1/time), see the module docstring; 0: plain dynamics.
    observe     ``observe(state) -> pytree`` evaluated after every chunk; stacked in
                ``aux["observed"]`` (leading axis: chunks, the last one included), with the
                chunk end times in ``aux["t"]``. Use it for window averages.
    checkpoint  wrap chunks and steps in `jax.checkpoint` (reverse-mode memory ~ chunks + chunk
                length carries instead of all steps' residuals). No effect on values.

    ``aux``: ``overflow`` (bool: the list overflowed at some rebuild — discard the result and
    redo with more capacity), ``rebuilds`` (int), and ``observed``/``t`` when ``observe`` is set.
    Pure and jittable; ``n_steps``, ``chunk``, ``damping`` and ``observe`` are static.
    """
    step = make_step(model, damping)
    chunk, n_full, rest = plan_chunks(n_steps, chunk)

    def roll(state: State, nbrs, particles: Particles, params: Params):
        def one(carry, _):
            state, nbrs, rebuilds = carry
            new_state, new_nbrs = step(state, nbrs, particles, params)
            rebuilt = jnp.any(new_nbrs.reference_position != nbrs.reference_position)
            return (new_state, new_nbrs, rebuilds + rebuilt.astype(jnp.int32)), None

        def chunk_scan(length):
            def body(carry):
                f = jax.checkpoint(one) if checkpoint else one
                return jax.lax.scan(f, carry, None, length=length)[0]
            return jax.checkpoint(body) if checkpoint else body

        carry = (state, nbrs, jnp.zeros((), jnp.int32))
        observed, times = [], []
        full = chunk_scan(chunk)

        def outer(carry, _):
            carry = full(carry)
            obs = observe(carry[0]) if observe is not None else None
            return carry, (obs, carry[0].time)

        if n_full:
            carry, (obs, t) = jax.lax.scan(outer, carry, None, length=n_full)
            observed.append(obs)
            times.append(t)
        if rest:
            carry = chunk_scan(rest)(carry)
            if observe is not None:
                observed.append(jax.tree.map(lambda a: a[None], observe(carry[0])))
            times.append(carry[0].time[None])
        state, nbrs, rebuilds = carry
        aux = {"overflow": nbrs.did_buffer_overflow != 0, "rebuilds": rebuilds}
        if observe is not None:
            aux["observed"] = jax.tree.map(lambda *a: jnp.concatenate(a), *observed)
            aux["t"] = jnp.concatenate(times)
        return state, nbrs, aux

    return roll


@functools.lru_cache(maxsize=64)
def _jitted(model, n_steps, chunk, damping, observe, checkpoint):
    return jax.jit(make_rollout(model, n_steps, chunk, damping, observe, checkpoint))


MAX_REALLOCATIONS = 6


def run(scene: Scene, n_steps: int, params: Params | None = None, state: State | None = None, *,
        chunk: int | None = None, damping: float = 0.0, observe: Callable | None = None,
        nbrs=None, extra_capacity: int = 0):
    """Host driver: run ``n_steps`` from ``state`` (default: the scene's initial state with its
    accelerations computed) with ``params`` (default the scene's). Returns ``(state, nbrs, aux)``.

    Allocates the neighbour list (or uses ``nbrs``), runs the jitted rollout, and on overflow
    re-allocates from the starting state with more capacity and runs again (so the result is
    that of a list that never overflowed). Raises FloatingPointError if the final state is not
    finite. ``observe`` must be hashable (a module-level function or a cached partial).
    """
    params = scene.params if params is None else params
    if state is None:
        nb0 = allocate(scene.model, scene.state.position)
        state = jitted_initial_state(scene.model)(scene.state, nb0, scene.particles, params)
    if nbrs is None:
        nbrs = allocate(scene.model, state.position, extra_capacity)
    roll = _jitted(scene.model, int(n_steps), chunk, float(damping), observe, False)
    for attempt in range(MAX_REALLOCATIONS + 1):
        out_state, out_nbrs, aux = roll(state, nbrs, scene.particles, params)
        if not bool(aux["overflow"]):
            break
        extra_capacity = max(8, nbrs.idx.shape[1] // 4) * (attempt + 1)
        nbrs = allocate(scene.model, state.position, extra_capacity)
    else:
        raise RuntimeError(f"the neighbour list kept overflowing after {MAX_REALLOCATIONS} re-allocations")
    if not bool(jnp.all(jnp.isfinite(out_state.position))):
        raise FloatingPointError(f"the rollout of {n_steps} steps from t = {float(state.time):.4g} produced "
                                 f"non-finite positions (unstable parameters or time step?)")
    return out_state, out_nbrs, aux


# ----------------------------------------------------------------------------- batches


def _moved_sq(model: Model, position, reference):
    from .neighbours import displacement_fn
    disp = displacement_fn(model.domain)
    return jnp.sum(disp(position, reference) ** 2, axis=-1)


def needs_rebuild(model: Model, position, reference):
    """True if any particle (of any batch member: all leading axes are reduced) moved more than
    skin/2 from the list's reference position (local coordinates, as the list stores them).

    The same expression as jax-md's own skin test (squared displacement against
    (dr_threshold / float32(2))²), so the batch-level decision is true exactly when some
    member's own test is; the members that do not need a rebuild are then left alone by
    jax-md's per-member update (see `batched_step`)."""
    dr_threshold = jax.lax.stop_gradient(model.skin * model.dx)
    threshold_sq = (dr_threshold / np.float32(2)) ** 2
    return jnp.any(_moved_sq(model, position, reference) > threshold_sq)


def batched_step(model: Model, damping: float = 0.0) -> Callable:
    """``step(states, nbrs, particles, params) -> (states, nbrs, rebuilt[B], updated)`` for a
    batch (leading axis on states, nbrs and params; particles shared); ``updated``: the batch
    ran the neighbour update on this step.

    1. drift positions x^{n+1} of all members (the same expression `verlet_step` uses);
    2. batch-level decision: if any member moved beyond skin/2, a ``lax.cond`` (NOT
       under vmap: a real branch) runs jax-md's update vmapped over the members — each member
       then rebuilds exactly when its own skin test says so, as in a single run; otherwise the
       lists are kept without computing anything;
    3. the vmapped Verlet step with the list frozen (`FrozenList`).
    So every member follows the same sequence of neighbour lists as its single run, and the
    rebuild costs only on the steps where some member needs one.
    """
    from .neighbours import shift_fn
    shift = shift_fn(model.domain)
    nsearch = search(model)
    step = make_step(model, damping, frozen_list=True)

    def drift(state, params):
        dt = params.dt
        v_half = state.velocity + 0.5 * dt * state.acceleration
        return shift(state.position, dt * v_half)

    def bstep(states, nbrs, particles, params):
        x_new = jax.vmap(drift)(states, params)
        local = x_new - jnp.asarray(model.domain.lo, x_new.dtype)  # lists hold local coordinates
        need = needs_rebuild(model, local, nbrs.reference_position)
        new_nbrs = jax.lax.cond(need, lambda n: jax.vmap(nsearch.update)(x_new, n), lambda n: n, nbrs)
        rebuilt = jnp.any(new_nbrs.reference_position != nbrs.reference_position, axis=(1, 2))
        states, new_nbrs = jax.vmap(step, in_axes=(0, 0, None, 0))(states, new_nbrs, particles, params)
        return states, new_nbrs, rebuilt, need

    return bstep
