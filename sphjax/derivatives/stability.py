"""Linear stability of a particle configuration: the growth rates of small perturbations.

A drop at rest in SPH is a set of particle positions x⁰ at which the accelerations nearly
vanish. Perturb the fluid particles by (δx, δv); to first order (walls held, the neighbour list
of x⁰ kept, the walls' lagged pressure frozen)

    d/dt [δx]   [ 0  I ] [δx]          K = ∂a/∂x (the stiffness per unit mass),
         [δv] = [ K  D ] [δv] ,        D = ∂a/∂v (the viscous damping),

both evaluated at (x⁰, v⁰) by forward-mode derivatives of `physics.forces.acceleration`, one
tangent per degree of freedom (``jax.vmap`` over batches of unit tangents). A perturbation
along an eigenvector of this matrix grows as e^{s t}: ``Re s > 0`` is a mode that grows from
round-off, ``Re s`` its growth rate. `linear_modes` returns the rightmost eigenvalues and their
eigenvectors, so that a run's growth "from nothing" can be named (which particles, which
symmetry) without running it to t = 40.

The eigenproblem is dense: 2·d·n_fluid unknowns, O((2 d n)³) work and O((2 d n)²) memory,
`MAX_UNKNOWNS` at most; the Jacobian costs 2·d·n tangents of one force evaluation. The base
state should be at rest or nearly so (a relaxed drop); about a moving state the rates describe
only times short against its change. The rates of the square lattice and of the relaxed drops,
and how they compare with the growth measured in long runs: experiments/README.md, "Linear
stability".
"""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from ..engine import allocate
from ..model import Scene, State
from ..physics.forces import acceleration

MAX_UNKNOWNS = 16_000  # 2·d·n_fluid: the dense system (float64) and its eigenvectors (complex128) in memory


@dataclasses.dataclass(frozen=True)
class LinearModes:
    """The rightmost eigenvalues of the linearised dynamics and their modes.

    rates       ``[k]`` complex eigenvalues s, by decreasing real part (growth rate Re s,
                angular frequency Im s).
    position    ``[k, n_fluid, d]`` complex displacement δx of each mode, unit norm over all
                fluid particles; its velocity is s·δx.
    fluid       ``[n_fluid]`` indices of the fluid particles the modes are over.
    stiffness, damping   K and D, ``[d n_fluid, d n_fluid]`` (row i·d + a: particle i, axis a).
    """

    rates: np.ndarray
    position: np.ndarray
    fluid: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray

    @property
    def max_growth_rate(self) -> float:
        return float(self.rates[0].real)


def linearised_dynamics(scene: Scene, state: State | None = None, batch: int = 128):
    """K = ∂a/∂x and D = ∂a/∂v of the fluid particles at ``state`` (default ``scene.state``),
    ``[d n, d n]`` numpy arrays, and the fluid indices ``[n]``; `linear_modes` for the equations."""
    if not (isinstance(batch, (int, np.integer)) and batch >= 1):
        raise ValueError(f"batch must be an integer >= 1 (tangents per evaluation), got {batch!r}")
    state = scene.state if state is None else state
    model, particles, params = scene.model, scene.particles, scene.params
    fluid = np.flatnonzero(~np.asarray(particles.is_wall))
    n, d = len(fluid), model.dim
    if 2 * d * n > MAX_UNKNOWNS:
        raise ValueError(f"linear stability: 2·d·n_fluid = {2 * d * n} unknowns; allowed at most "
                         f"MAX_UNKNOWNS = {MAX_UNKNOWNS} (the eigenproblem is dense): use a coarser dx or a smaller box")
    nbrs = allocate(model, state.position)
    x0, v0 = state.position, state.velocity

    def fluid_acceleration(xf, vf):
        x, v = x0.at[fluid].set(xf), v0.at[fluid].set(vf)
        return acceleration(x, v, nbrs, particles, params, model, state.pressure)[0][fluid]

    base = (x0[fluid], v0[fluid])
    tangent = jax.jit(jax.vmap(lambda tx, tv: jax.jvp(fluid_acceleration, base, (tx, tv))[1]))
    unknowns = n * d

    def jacobian(wrt_position: bool) -> np.ndarray:
        columns = []
        for start in range(0, unknowns, batch):
            k = np.arange(start, min(start + batch, unknowns))
            unit = jnp.zeros((len(k), n, d), x0.dtype).at[np.arange(len(k)), k // d, k % d].set(1.0)
            zero = jnp.zeros_like(unit)
            columns.append(np.asarray(tangent(unit, zero) if wrt_position else tangent(zero, unit)).reshape(len(k), -1))
        return np.concatenate(columns).T  # column k: ∂a/∂q_k

    return jacobian(True), jacobian(False), fluid


def linear_modes(scene: Scene, state: State | None = None, n_modes: int = 8, batch: int = 128) -> LinearModes:
    """The ``n_modes`` rightmost eigenvalues s of [[0, I], [K, D]] at ``state`` (default the
    scene's) and their displacements; ``batch`` tangents are evaluated at a time."""
    if not (isinstance(n_modes, (int, np.integer)) and n_modes >= 1):
        raise ValueError(f"n_modes must be an integer >= 1, got {n_modes!r}")
    stiffness, damping, fluid = linearised_dynamics(scene, state, batch)
    m = stiffness.shape[0]
    system = np.block([[np.zeros((m, m)), np.eye(m)], [stiffness, damping]])
    s, vectors = np.linalg.eig(system)
    order = np.argsort(-s.real)[:n_modes]
    position = vectors[:m, order].T.reshape(len(order), len(fluid), scene.model.dim)
    position = position / np.linalg.norm(position.reshape(len(order), -1), axis=1)[:, None, None]
    return LinearModes(rates=s[order], position=position, fluid=fluid, stiffness=stiffness, damping=damping)
