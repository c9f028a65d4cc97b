"""Pure, differentiable, vmappable rollouts: K steps as one function of the initial state.

    roll = make_rollout(model, n_steps=2000)               # jit / jvp / grad / vmap it
    state, nbrs, aux = roll(state, nbrs, particles, params)
    state, nbrs, aux = run(scene, n_steps, params, state)         # host: allocation, overflow

`make_rollout` is `scan.chunked_scan` of the (optionally damped) Verlet step with checkpointed
chunks and no failure guard: no host callbacks, so `jax.jvp`, `jax.grad`, `jax.vmap` and
`jax.jit` all apply. `run` runs it on the host with room for the neighbour list
(`neighbour_lists.with_room`).
"""
from __future__ import annotations

import functools
from typing import Callable

import jax
import jax.numpy as jnp

from ..integrate import jitted_initial_state
from ..model import Params, Scene, State
from .neighbour_lists import allocate, with_room
from .scan import chunked_scan
from .steps import make_step


def make_rollout(model, n_steps: int, chunk: int | None = None, damping: float = 0.0,
                 observe: Callable | None = None, checkpoint: bool = True) -> Callable:
    """``roll(state, nbrs, particles, params) -> (state, nbrs, aux)``: ``n_steps`` Verlet steps.

    chunk       steps per chunk (default ≈ √n_steps); a shorter last chunk takes the rest.
    damping     velocity damping rate λ (1/time), `steps.make_step`; 0: plain dynamics.
    observe     ``observe(state) -> pytree`` evaluated after every chunk; stacked in
                ``aux["observed"]`` (leading axis: chunks, the last one included), with the
                chunk end times in ``aux["t"]``. Use it for window averages.
    checkpoint  `jax.checkpoint` around chunks and steps (reverse-mode memory ~ chunks + chunk
                length carries instead of all steps' residuals). No effect on values.

    ``aux``: ``overflow`` (the list overflowed: discard the result and redo with more room),
    ``rebuilds`` and the rest of `scan.chunked_scan`'s aux. Pure and jittable.
    """
    observe_all = None if observe is None else (lambda state, particles, params: observe(state))
    run = chunked_scan(make_step(model, damping), n_steps, chunk=chunk, observe=observe_all, checkpoint=checkpoint)
    return lambda state, nbrs, particles, params: run(state, nbrs, particles, params)


@functools.lru_cache(maxsize=64)
def _jitted(model, n_steps, chunk, damping, observe, checkpoint):
    return jax.jit(make_rollout(model, n_steps, chunk, damping, observe, checkpoint))


def run(scene: Scene, n_steps: int, params: Params | None = None, state: State | None = None, *,
        chunk: int | None = None, damping: float = 0.0, observe: Callable | None = None,
        nbrs=None, extra_capacity: int = 0):
    """Run ``n_steps`` from ``state`` (default: the scene's initial state with its accelerations
    computed) with ``params`` (default the scene's): ``(state, nbrs, aux)``.

    Allocates the neighbour list (or uses ``nbrs``), runs the jitted rollout, and on overflow
    re-allocates from the starting state and runs again (the result is that of a list that
    never overflowed). Raises FloatingPointError if the final state is not finite. ``observe``
    must be hashable (a module-level function or a cached object): it keys the compiled code.
    """
    params = scene.params if params is None else params
    if state is None:
        state = jitted_initial_state(scene.model)(scene.state, allocate(scene.model, scene.state.position),
                                                  scene.particles, params)
    if nbrs is None:
        nbrs = allocate(scene.model, state.position, extra_capacity)
    roll = _jitted(scene.model, int(n_steps), chunk, float(damping), observe, False)
    (out_state, out_nbrs, aux), _, _ = with_room(
        lambda nb: roll(state, nb, scene.particles, params), nbrs,
        lambda extra: allocate(scene.model, state.position, extra), overflowed=lambda out, k: bool(out[2]["overflow"]))
    if not bool(jnp.all(jnp.isfinite(out_state.position))):
        raise FloatingPointError(f"the rollout of {n_steps} steps from t = {float(state.time):.4g} produced "
                                 f"non-finite positions (unstable parameters or time step?)")
    return out_state, out_nbrs, aux
