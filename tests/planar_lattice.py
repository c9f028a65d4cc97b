"""The small periodic two-phase lattice of the physics unit tests (test_physics.py,
test_surface.py) and the helpers that build, prepare and step it.

All scenes go through the real pipeline: `sphjax.scenes.base.assemble` builds them, the
neighbour list is `sphjax.neighbours.NeighbourSearch`, the forces are
`sphjax.integrate.initial_state` / `sphjax.physics.forces.acceleration`, and runs are
`lax.scan` loops of `sphjax.integrate.verlet_step` (the step `sphjax.simulate` scans; the host
loop around it is not what is tested here). Force evaluations are jitted: evaluated eagerly,
`sphjax.engine.prepare` costs ~10 s of op-by-op compilation per scene size on two cores.

Geometry: a periodic 10 × 40 lattice (Δx = h = 0.05, box 0.5 × 2.0) with planar interfaces at
y = 0.5 and y = 1.5 (phase 1 in between, phase 2 outside). The box is narrower than three
neighbour-list cells, so jax-md uses its all-pairs candidate list (400 particles).
"""
import functools

import jax
import jax.numpy as jnp
import numpy as np

from sphjax import kernels
from sphjax.integrate import initial_state, verlet_step
from sphjax.model import TAIT_GAMMA, Domain
from sphjax.neighbours import NeighbourSearch, pair_geometry
from sphjax.physics import contact_line, density, forces, surface, walls
from sphjax.geometry import lattice
from sphjax.scenes.base import assemble, sigma_matrix

DX = 0.05
NX, NY = 10, 40
BOX = (NX * DX, NY * DX)
Y_INTERFACES = (0.25 * BOX[1], 0.75 * BOX[1])
GAMMA = TAIT_GAMMA
EPS64 = np.finfo(np.float64).eps
EPS32 = float(np.finfo(np.float32).eps)

LATTICE = lattice((0.0, 0.0), BOX, DX)
Y = LATTICE[:, 1]
PHASE = np.where((Y > Y_INTERFACES[0]) & (Y < Y_INTERFACES[1]), 0, 1)
# Distance of each lattice particle from the nearest interface, in units of Δx (= h):
# 0.5, 1.5, 2.5, ... for the particle rows on either side.
DIST = np.min(np.abs(Y[:, None] - np.asarray(Y_INTERFACES)[None, :]), axis=1) / DX


def planar_scene(sigma=1.0, rho=(1.0, 10.0), eta=(0.1, 0.3), dtype="float64"):
    """Two planar interfaces in a periodic box; c = 10 for the densest phase, χ = 1."""
    sig = sigma_matrix(2, False, sigma_12=sigma) if sigma > 0 else np.zeros((3, 3))
    return assemble(name="planar", kwargs={}, position=LATTICE, phase=PHASE,
                    is_wall=np.zeros(len(LATTICE), bool), domain=Domain((0.0, 0.0), BOX, (True, True)),
                    dx=DX, h_factor=1.0, rho0=list(rho), eta=list(eta), sigma=sig, gravity=(0.0, 0.0),
                    length=0.5, u_max=0.1, chi=1.0, sound_speed=10.0, dtype=dtype)


def with_state(scene, position=None, velocity=None):
    f = scene.model.float_dtype
    kw = {}
    if position is not None:
        kw["position"] = jnp.asarray(position, f)
    if velocity is not None:
        kw["velocity"] = jnp.asarray(velocity, f)
    return scene.replace(state=scene.state.replace(**kw))


_initial_state = jax.jit(initial_state, static_argnames="model")


@functools.lru_cache(maxsize=None)
def search_for(model):
    return NeighbourSearch(model)


def prepare(scene):
    """What `sphjax.engine.prepare` does, with the force evaluation jitted: ``(state, nbrs)``."""
    nbrs = search_for(scene.model).allocate(scene.state.position)
    state = _initial_state(scene.state, nbrs, scene.particles, scene.params, model=scene.model)
    return state, nbrs


def prepared(scene):
    """``(scene, state, nbrs)``: what the tests' module fixtures hold, from `prepare`."""
    return (scene, *prepare(scene))


@functools.lru_cache(maxsize=None)
def stepper(model, n_steps):
    """Jitted ``run(state, nbrs, particles, params) -> (state, nbrs, overflowed)``: ``n_steps``
    velocity-Verlet steps with neighbour-list updates."""
    step = verlet_step(search_for(model))

    def run(state, nbrs, particles, params):
        def body(carry, _):
            s, nb, overflow = carry
            s, nb = step(s, nb, particles, params)
            return (s, nb, overflow | (nb.did_buffer_overflow != 0)), None

        (state, nbrs, overflow), _ = jax.lax.scan(body, (state, nbrs, jnp.zeros((), bool)), None, length=n_steps)
        return state, nbrs, overflow

    return jax.jit(run)


def _surface_parts(position, nbrs, particles, params, model):
    """Colour gradients, Π and the surface-stress force density ∇·Π (per unit mass), from the
    library's own building blocks, as `forces.acceleration` assembles them."""
    pairs = pair_geometry(position, nbrs, model)
    volume = density.particle_volume(density.number_density(pairs, model), particles, model)
    wall = walls.wall_neighbours(pairs, particles, model) if model.walls else None
    image = contact_line.image_colour(pairs, particles, model, position.dtype, wall)
    colour = contact_line.colour_channels(particles, image, model)
    grads = surface.colour_gradient(pairs, volume, colour)
    coefficients = contact_line.stress_coefficients(particles, image, params, model)
    pi = surface.surface_stress(grads, coefficients, eps=1e-8 / model.h)
    f_surface = pairs.sum(forces.stress_pair_force(pairs, pi, volume)) / particles.mass[:, None]
    return grads, pi, f_surface, volume


surface_parts = jax.jit(_surface_parts, static_argnames="model")


def force_scale(scene):
    """Size of one pressure pair term, (γ p0 + χ)/(ρ_min h): round-off in the pressure is
    ~eps·γ p0 (δp = γ p0 δρ/ρ), and every acceleration is a sum of ~30 such terms."""
    p = scene.params
    return (GAMMA * float(p.p0) + float(p.chi)) / (float(np.min(p.rho0)) * scene.model.h)


def jittered(seed=0, amplitude=0.1, speed=0.1):
    """Lattice positions moved by up to ±amplitude·Δx and random velocities (std ``speed``),
    both rounded to float32 so that float32 and float64 runs start from identical data."""
    rng = np.random.default_rng(seed)
    pos = LATTICE + rng.uniform(-amplitude, amplitude, LATTICE.shape) * DX
    vel = rng.normal(scale=speed, size=LATTICE.shape)
    return pos.astype(np.float32).astype(np.float64), vel.astype(np.float32).astype(np.float64)


def lattice_sum_2d(h_factor=1.0):
    """Δx² Σ_j W_ij on the infinite square lattice (numpy, from the kernel)."""
    n = 5
    ij = np.stack(np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1)), -1).reshape(-1, 2)
    r = np.linalg.norm(ij * DX, axis=1)
    return float(np.sum(np.asarray(kernels.quintic_w(r, h_factor * DX, 2)))) * DX**2
