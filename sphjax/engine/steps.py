"""The steps the scan driver repeats: the Verlet step (`integrate.verlet_step`), optionally
damped, and its batched form with the neighbour rebuild decided for the whole batch.

Damping. ``damping=λ`` multiplies the velocity by exp(−λ Δt) after every step (a linear
friction, operator-split). A static equilibrium (v = 0, forces balanced) is unchanged by it:
a measured window (`sphjax.derivatives.window`) may use it to relax towards the equilibrium of
perturbed parameters faster.

Batches. Under `jax.vmap` jax-md's ``lax.cond`` on the skin test becomes a select that computes
the rebuild on every step. `batched_step` therefore decides outside the vmapped body: if any
member moved beyond skin/2, a real ``lax.cond`` runs jax-md's update vmapped over the members
(each then rebuilds exactly when its own skin test says so, as in its single run); otherwise
the lists are kept without computing anything. Then the vmapped Verlet step runs with the list
frozen (`FrozenList`). So every member follows the neighbour lists of its single run.
"""
from __future__ import annotations

import dataclasses
from typing import Callable

import jax
import jax.numpy as jnp

from ..integrate import verlet_step
from ..model import Model
from ..neighbours import shift_fn
from .neighbour_lists import needs_rebuild, search


@dataclasses.dataclass(frozen=True)
class FrozenList:
    """A `NeighbourSearch` stand-in whose ``update`` returns the list unchanged: with it,
    `integrate.verlet_step` is the step with the list updated by the caller."""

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


def batched_step(model: Model, damping: float = 0.0) -> Callable:
    """``step(states, nbrs, particles, params) -> (states, nbrs)`` for a batch (leading axis on
    states, nbrs and params; particles shared), the rebuild decided for the batch (module
    docstring): drift x^{n+1} of all members (the expression `verlet_step` uses), the batch-level
    skin test, the vmapped update under a real ``lax.cond``, the vmapped step on frozen lists."""
    shift = shift_fn(model.domain)
    nsearch = search(model)
    step = make_step(model, damping, frozen_list=True)

    def drift(state, params):
        v_half = state.velocity + 0.5 * params.dt * state.acceleration
        return shift(state.position, params.dt * v_half)

    def bstep(states, nbrs, particles, params):
        x_new = jax.vmap(drift)(states, params)
        local = x_new - jnp.asarray(model.domain.lo, x_new.dtype)  # lists hold local coordinates
        need = needs_rebuild(model, local, nbrs.reference_position)
        nbrs = jax.lax.cond(need, lambda n: jax.vmap(nsearch.update)(x_new, n), lambda n: n, nbrs)
        return jax.vmap(step, in_axes=(0, 0, None, 0))(states, nbrs, particles, params)

    return bstep
