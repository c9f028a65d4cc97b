"""Neighbour lists of a run: the one cached search per model, allocation, growth on overflow.

A list's capacity (neighbours per particle, cell occupancy) is a Python int fixed at
allocation on the host; inside a jitted scan jax-md updates the list and flags an overflow when
a particle gathers more neighbours than the capacity. The host then re-allocates with more room
and redoes the work from its start (`with_room`), so a result is always that of a list that
never overflowed. Growth rule (`extra_capacity`): the k-th re-allocation of a run adds

    extra = max(8, K // 4) · k        (K the capacity of the list that overflowed)

slots to jax-md's own headroom, at most `MAX_REALLOCATIONS` times in a row.
"""
from __future__ import annotations

import dataclasses
import functools
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

from ..model import Model
from ..neighbours import NeighbourSearch, displacement_fn

MAX_REALLOCATIONS = 6


@functools.lru_cache(maxsize=32)
def search(model: Model) -> NeighbourSearch:
    """The `NeighbourSearch` of a model: one per model, so every driver shares compiled code."""
    return NeighbourSearch(model)


def allocate(model: Model, position, extra_capacity: int = 0):
    """A neighbour list for ``position`` (host; not jittable)."""
    return search(model).allocate(position, extra_capacity=extra_capacity)


def extra_capacity(nbrs, reallocations: int) -> int:
    """The growth rule: extra slots of the ``reallocations``-th re-allocation of a run (counted
    from 1), from the capacity of the list ``nbrs`` that overflowed (batched or not)."""
    return max(8, nbrs.idx.shape[-1] // 4) * reallocations


class NeighbourOverflow(RuntimeError):
    """The list overflowed again after `MAX_REALLOCATIONS` re-allocations in a row; ``nbrs`` is
    the last list tried."""

    def __init__(self, message: str, nbrs):
        super().__init__(message)
        self.nbrs = nbrs


def with_room(attempt: Callable, nbrs, reallocate: Callable, *, overflowed: Callable, reallocations: int = 0):
    """The one re-allocation loop: ``out = attempt(nbrs)``; while ``overflowed(out, k)`` (k: the
    re-allocations made so far for this piece of work), ``nbrs = reallocate(extra)`` with
    ``extra = extra_capacity(nbrs, reallocations + k + 1)`` and attempt again from the start.

    ``reallocations``: those the run made before (the growth multiplier counts them).
    Returns ``(out, nbrs, k)``; raises `NeighbourOverflow` after `MAX_REALLOCATIONS` in a row.
    """
    k = 0
    while True:
        out = attempt(nbrs)
        if not overflowed(out, k):
            return out, nbrs, k
        k += 1
        if k > MAX_REALLOCATIONS:
            raise NeighbourOverflow(f"the neighbour list overflowed {MAX_REALLOCATIONS + 1} times in a row after "
                                    f"re-allocations (capacity {int(nbrs.idx.shape[-1])}): particles are piling up",
                                    nbrs)
        nbrs = reallocate(extra_capacity(nbrs, reallocations + k))


def restore(model: Model, stored: dict):
    """A jax-md list equal to a checkpointed one (``stored``: idx, reference_position,
    max_occupancy, cell_list_capacity), so that the next updates and rebuilds are those of the
    original run (a list re-built instead would order the pairs differently)."""
    from jax_md.partition import PartitionError
    lo = jnp.asarray(model.domain.lo, stored["reference_position"].dtype)
    template = allocate(model, stored["reference_position"] + lo)
    return dataclasses.replace(template, idx=stored["idx"], reference_position=stored["reference_position"],
                               max_occupancy=stored["max_occupancy"], cell_list_capacity=stored["cell_list_capacity"],
                               error=PartitionError(jnp.zeros((), jnp.uint8)))


def needs_rebuild(model: Model, position, reference):
    """True if any particle (of any batch member: all leading axes are reduced) moved more than
    skin/2 from the list's reference position (local coordinates, as the list stores them).

    The same expression as jax-md's own skin test (squared displacement against
    (dr_threshold / float32(2))²), so the batch-level decision is true exactly when some
    member's own test is."""
    dr_threshold = jax.lax.stop_gradient(model.skin * model.dx)
    threshold_sq = (dr_threshold / np.float32(2)) ** 2
    moved_sq = jnp.sum(displacement_fn(model.domain)(position, reference) ** 2, axis=-1)
    return jnp.any(moved_sq > threshold_sq)


def broadcast(tree, size: int):
    """Every leaf of ``tree`` repeated along a new leading axis of length ``size``."""
    return jax.tree.map(lambda a: jnp.broadcast_to(a, (size,) + jnp.shape(a)), tree)


@functools.lru_cache(maxsize=32)
def _forced_rebuild(model: Model):
    """Rebuild every member's list at its positions with the template's capacities (jitted)."""
    nsearch = search(model)
    half_box = 0.5 * np.asarray(model.domain.length)

    def rebuild(positions, template_b):
        local = positions - jnp.asarray(model.domain.lo, positions.dtype)
        far = dataclasses.replace(template_b, reference_position=local + jnp.asarray(half_box, positions.dtype))
        return jax.vmap(nsearch.update)(positions, far)

    return jax.jit(rebuild)


def allocate_batch(model: Model, positions, extra: int = 0):
    """One list per batch member (``positions[B, N, d]``), all with the same capacities.

    Identical positions: one allocation, broadcast. Otherwise every member is allocated, the one
    with most neighbours gives the template (its capacity plus ``extra``) and every member's
    list is rebuilt with it; a member that still overflows grows the room by the growth rule."""
    positions = jnp.asarray(positions)
    size = positions.shape[0]
    if bool(jnp.all(positions == positions[:1])):
        return broadcast(allocate(model, positions[0], extra), size)

    def build(room):
        lists = [allocate(model, positions[i], room) for i in range(size)]
        worst = max(range(size), key=lambda i: (lists[i].max_occupancy, lists[i].cell_list_capacity or 0))
        return _forced_rebuild(model)(positions, broadcast(lists[worst], size))

    nbrs, _, _ = with_room(lambda built: built, build(extra), build,
                           overflowed=lambda built, k: bool(jnp.any(built.did_buffer_overflow != 0)))
    return nbrs
