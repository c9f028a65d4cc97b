"""The one chunked-scan driver: K steps as one pure function, observed once per chunk.

    run = chunked_scan(step, n_steps, chunk=c, observe=obs, guard=g, checkpoint=True, batched=False)
    state, nbrs, aux = run(state, nbrs, particles, params, bounds)

The K steps are grouped in chunks of ``chunk`` steps (a shorter last chunk takes the rest); the
observation ``observe(state, particles, params)`` is evaluated after every chunk and stacked
in ``aux["observed"]`` (leading axis: chunks), the chunk end times in ``aux["t"]``. The
function is pure (no host callbacks, no Python control flow on traced values): `jax.jit`,
`jax.jvp`, `jax.grad` and `jax.vmap` all apply. Every host driver is this function with other
arguments: `simulate`'s guarded chunk (one chunk, a failure guard), the differentiable rollout
(checkpointed chunks), a sweep's chunk (batched), a measured window (batched or
differentiated).

Failure guard. ``guard(state, particles, params, bounds) -> (flags, ke, bad)`` is evaluated on
every new state (`sphjax.failures.step_flags`: a few O(N) reductions, no host sync). At the
first bad step the scan freezes: the remaining steps are skipped (``lax.cond``) and the carry
keeps the last good state, so ``aux`` holds the first bad state (``bad_state``), the number of
good steps (``done``), the flags and the largest kinetic energy of the good steps
(``ke_max``): the failing step is known exactly without a replay.

Checkpointing (``checkpoint=True``). Every chunk and every step inside it is wrapped in
`jax.checkpoint`: reverse mode stores one carry per chunk boundary plus one per step of the
chunk being replayed, memory ~ (K/c + c) carries instead of the residuals of all K steps
(c ≈ √K minimises it, `default_chunk`). It changes no value.

Neighbour lists. The list is an input (allocated on the host); the step updates it. An
overflow is not an error inside: ``aux["overflow"]`` (and ``overflow_at``, the first
overflowing step, −1 if none) tell the host to re-allocate and redo the work
(`neighbour_lists.with_room`). Indices are integers and carry no tangent, and padded slots are
masked in the pair geometry, so derivatives see only real pairs and flow across rebuilds.
``aux["rebuilds"]`` counts the steps that rebuilt the list (per member when batched) and
``aux["rebuild_steps"]`` those on which any member did.

Batched (``batched=True``): states, lists and params carry a leading batch axis, particles are
shared; ``step`` is a batched step (`steps.batched_step`) and ``observe`` is vmapped over the
members. The guard is for single runs.
"""
from __future__ import annotations

import math
from typing import Callable

import jax
import jax.numpy as jnp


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


def chunked_scan(step: Callable, n_steps: int, *, chunk: int | None = None, observe: Callable | None = None,
                 guard: Callable | None = None, checkpoint: bool = False, batched: bool = False) -> Callable:
    """``run(state, nbrs, particles, params, bounds=None) -> (state, nbrs, aux)``: ``n_steps``
    of ``step(state, nbrs, particles, params) -> (state, nbrs)`` (module docstring).

    chunk       steps per chunk (default ≈ √n_steps); the observation is taken after each.
    observe     ``observe(state, particles, params) -> pytree``, stacked in ``aux["observed"]``.
    guard       ``guard(state, particles, params, bounds) -> (flags, ke, bad)``; freezes the
                scan at the first bad state. ``bounds`` is the guard's argument.
    checkpoint  `jax.checkpoint` around chunks and steps (reverse-mode memory); no effect on values.
    batched     a leading batch axis on states, lists and params (``step`` must be batched).

    ``aux``: overflow, overflow_at, rebuilds, rebuild_steps, observed / t (with ``observe``),
    and with ``guard``: failed, done, flags, bad_state, ke_max.
    """
    chunk, n_full, rest = plan_chunks(n_steps, chunk)
    if observe is not None and batched:
        observe = jax.vmap(observe, in_axes=(0, None, 0))

    def run(state, nbrs, particles, params, bounds=None):
        def advance(c):
            new_state, new_nbrs = step(c["state"], c["nbrs"], particles, params)
            rebuilt = jnp.any(new_nbrs.reference_position != c["nbrs"].reference_position, axis=(-2, -1))
            overflowed = jnp.any(new_nbrs.did_buffer_overflow != 0)
            new = dict(c, state=new_state, nbrs=new_nbrs, overflow=c["overflow"] | overflowed,
                       overflow_at=jnp.where(overflowed & (c["overflow_at"] < 0), c["done"], c["overflow_at"]),
                       rebuilds=c["rebuilds"] + rebuilt.astype(jnp.int32),
                       rebuild_steps=c["rebuild_steps"] + jnp.any(rebuilt).astype(jnp.int32))
            if guard is None:
                return dict(new, done=c["done"] + 1)
            flags, ke, bad = guard(new_state, particles, params, bounds)
            return dict(new, state=jax.tree.map(lambda old, s: jnp.where(bad, old, s), c["state"], new_state),
                        failed=bad, flags=flags, bad_state=new_state,
                        ke_max=jnp.where(bad, c["ke_max"], jnp.maximum(c["ke_max"], ke)),
                        done=c["done"] + (~bad).astype(jnp.int32))

        def one(c, _):
            if guard is None:
                return advance(c), None
            return jax.lax.cond(c["failed"], lambda c: c, advance, c), None

        def steps(length):
            def body(c):
                return jax.lax.scan(jax.checkpoint(one) if checkpoint else one, c, None, length=length)[0]
            return jax.checkpoint(body) if checkpoint else body

        def observed(c):
            return observe(c["state"], particles, params) if observe is not None else None

        def outer(c, _):
            c = steps(chunk)(c)
            return c, (observed(c), c["state"].time)

        carry = dict(state=state, nbrs=nbrs, overflow=jnp.zeros((), bool), overflow_at=-jnp.ones((), jnp.int32),
                     rebuilds=jnp.zeros(jnp.shape(state.time), jnp.int32), rebuild_steps=jnp.zeros((), jnp.int32),
                     done=jnp.zeros((), jnp.int32))
        if guard is not None:
            flags, ke, _ = jax.eval_shape(guard, state, particles, params, bounds)
            carry.update(failed=jnp.zeros((), bool), flags=jnp.zeros(flags.shape, flags.dtype), bad_state=state,
                         ke_max=jnp.zeros(ke.shape, ke.dtype))
        samples, times = [], []
        if n_full:
            carry, (obs, t) = jax.lax.scan(outer, carry, None, length=n_full)
            samples.append(obs)
            times.append(t)
        if rest:
            carry = steps(rest)(carry)
            samples.append(jax.tree.map(lambda a: a[None], observed(carry)))
            times.append(carry["state"].time[None])
        state, nbrs = carry.pop("state"), carry.pop("nbrs")
        aux = dict(carry, t=jnp.concatenate(times))
        if observe is not None:
            aux["observed"] = jax.tree.map(lambda *a: jnp.concatenate(a), *samples)
        return state, nbrs, aux

    return run
