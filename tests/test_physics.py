"""Unit tests of the core physics (METHOD.md §2 density, §4 momentum, §5 colour gradient and
surface stress, §8 time step, §9 integration) on small periodic two-phase lattices.

All scenes go through the real pipeline: `sphjax.scenes.base.assemble` builds them, the
neighbour list is `sphjax.neighbours.NeighbourSearch`, the forces are
`sphjax.integrate.initial_state` / `sphjax.physics.forces.acceleration`, and runs are
`lax.scan` loops of `sphjax.integrate.verlet_step` (the step `sphjax.simulate` scans; the host
loop around it is not what is tested here). Force evaluations are jitted: evaluated eagerly,
`sphjax.simulate.prepare` costs ~10 s of op-by-op compilation per scene size on two cores.

Geometry: a periodic 10 × 40 lattice (Δx = h = 0.05, box 0.5 × 2.0) with planar interfaces at
y = 0.5 and y = 1.5 (phase 1 in between, phase 2 outside). The box is narrower than three
neighbour-list cells, so jax-md uses its all-pairs candidate list (400 particles).
"""
import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import sphjax
from sphjax import kernels
from sphjax.integrate import initial_state, verlet_step
from sphjax.model import Domain
from sphjax.neighbours import NeighbourSearch, pair_geometry
from sphjax.physics import contact_line, density, forces, surface, walls
from sphjax.scenes.base import assemble, lattice, sigma_matrix

DX = 0.05
NX, NY = 10, 40
BOX = (NX * DX, NY * DX)
Y_INTERFACES = (0.25 * BOX[1], 0.75 * BOX[1])
GAMMA = 7.0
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
    """What `sphjax.simulate.prepare` does, with the force evaluation jitted: ``(state, nbrs)``."""
    nbrs = search_for(scene.model).allocate(scene.state.position)
    state = _initial_state(scene.state, nbrs, scene.particles, scene.params, model=scene.model)
    return state, nbrs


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


# ----------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def rest_single():
    """One fluid at rest (both phases ρ = 1, η = 0.1, no surface tension)."""
    scene = planar_scene(sigma=0.0, rho=(1.0, 1.0), eta=(0.1, 0.1))
    state, nbrs = prepare(scene)
    return scene, state, nbrs


@pytest.fixture(scope="module")
def rest_jump():
    """Density jump ρ = 1 | 10 at rest, no surface tension."""
    scene = planar_scene(sigma=0.0)
    state, nbrs = prepare(scene)
    return scene, state, nbrs


@pytest.fixture(scope="module")
def rest_sigma():
    """Density jump ρ = 1 | 10 at rest with σ¹² = 1."""
    scene = planar_scene(sigma=1.0)
    state, nbrs = prepare(scene)
    return scene, state, nbrs


@pytest.fixture(scope="module")
def surface_at_rest(rest_sigma):
    scene, state, nbrs = rest_sigma
    out = surface_parts(state.position, nbrs, scene.particles, scene.params, model=scene.model)
    return tuple(np.asarray(o) for o in out)


@pytest.fixture(scope="module")
def disordered():
    """Jittered lattice, random velocities, ρ = 1 | 10, η = 0.1 | 0.3, σ¹² = 1 (float64)."""
    pos, vel = jittered(seed=7)
    scene = with_state(planar_scene(sigma=1.0), pos, vel)
    state, nbrs = prepare(scene)
    return scene, state, nbrs


N_RUN = 50


@pytest.fixture(scope="module")
def disordered_run(disordered):
    scene, state, nbrs = disordered
    return stepper(scene.model, N_RUN)(state, nbrs, scene.particles, scene.params)


# ----------------------------------------------------------------------------- §2 density, rest


def test_uniform_lattice_density_and_zero_acceleration(rest_single):
    scene, state, _ = rest_single
    assert not scene.model.surface_tension
    rho = np.asarray(state.density)
    # ρ_i = m_i Σ_j W_ij with m = ρ0 Δx²: ρ/ρ0 is the lattice sum of the kernel, 1 + 6.3e-5.
    np.testing.assert_allclose(rho / 1.0, lattice_sum_2d(), rtol=1e-12)
    np.testing.assert_allclose(rho, 1.000063, atol=2e-6)
    p = np.asarray(state.pressure)
    # δp = γ p0 δρ/ρ: density round-off (~eps) is amplified by γ p0 / p.
    np.testing.assert_allclose(p, p[0], rtol=0, atol=100 * EPS64 * GAMMA * float(scene.params.p0))
    assert p[0] > 0
    acc = np.asarray(state.acceleration)
    assert np.max(np.abs(acc)) <= 1e-13 * force_scale(scene)


def test_density_jump_at_rest_has_zero_acceleration(rest_jump):
    """The number density Σ_j W_ij does not see the phases, so on a lattice every particle has
    ρ_i/ρ0_k = 1 + 6.3e-5 and, with one p0 and χ, the same pressure: there is no spurious
    force at the 1:10 density jump. (So the acceleration vanishes everywhere, a fortiori
    farther than 3h from the interfaces.)"""
    scene, state, _ = rest_jump
    rho = np.asarray(state.density)
    rho0 = np.asarray(scene.params.rho0)[PHASE]
    np.testing.assert_allclose(rho / rho0, lattice_sum_2d(), rtol=1e-12)
    assert rho[PHASE == 1].mean() / rho[PHASE == 0].mean() == pytest.approx(10.0, rel=1e-12)
    p = np.asarray(state.pressure)
    # δp = γ p0 δρ/ρ: density round-off (~eps) is amplified by γ p0 / p.
    np.testing.assert_allclose(p, p[0], rtol=0, atol=100 * EPS64 * GAMMA * float(scene.params.p0))
    acc = np.asarray(state.acceleration)
    tol = 1e-13 * force_scale(scene)
    assert np.max(np.abs(acc[DIST > 3.0])) <= tol
    assert np.max(np.abs(acc)) <= tol


# ----------------------------------------------------------------------------- §5 planar interface


def test_planar_colour_gradient(surface_at_rest):
    """Σ over one side's particle rows of |∇C| Δx = 0.5004 (rows: 0.4629, 0.0375, 0).

    METHOD quotes these for V = Δx²; with V = 1/σ_i = Δx²/1.000063 (library) the rows are
    0.462833 and 0.037533, inside the 1e-4 tolerance, which still catches a missing V or Δx.
    """
    grads, _, _, _ = surface_at_rest
    other = 1 - PHASE
    g = grads[np.arange(len(PHASE)), other]  # ∇C towards the other phase, [N, 2]
    mag = np.linalg.norm(g, axis=-1) * DX
    for phase in (0, 1):
        for y_int in Y_INTERFACES:
            side = (PHASE == phase) & (np.abs(Y - y_int) < 5 * DX)
            rows = {d: mag[side & np.isclose(DIST, d)] for d in (0.5, 1.5, 2.5, 3.5)}
            assert all(len(v) == NX for v in rows.values())
            np.testing.assert_allclose(rows[0.5], 0.4629, atol=1e-4)
            np.testing.assert_allclose(rows[1.5], 0.0375, atol=1e-4)
            np.testing.assert_allclose(rows[2.5], 0.0, atol=1e-12)
            assert np.all(rows[3.5] == 0.0)
            assert rows[0.5].mean() + rows[1.5].mean() == pytest.approx(0.5004, abs=1e-4)
            # ∇C points from i into the other phase, normal to the interface.
            gy = g[side & (DIST < 2), 1]
            sign = np.sign(y_int - Y[side & (DIST < 2)])
            assert np.all(gy * sign > 0)
            assert np.max(np.abs(g[side, 0])) <= 1e-12 / DX


def test_planar_stress_is_traceless_css(surface_at_rest):
    """Π = σ|g|(I/d − n n): traceless, symmetric; on a flat interface (n = ±y) in 2-D,
    Π_xx = +σ|g|/2 (tension along the interface) and Π_yy = −σ|g|/2."""
    grads, pi, _, _ = surface_at_rest
    g = np.linalg.norm(grads[np.arange(len(PHASE)), 1 - PHASE], axis=-1)
    sigma = 1.0
    scale = sigma / DX
    np.testing.assert_allclose(np.trace(pi, axis1=1, axis2=2), 0.0, atol=1e-12 * scale)
    np.testing.assert_allclose(pi, np.swapaxes(pi, 1, 2), atol=1e-12 * scale)
    np.testing.assert_allclose(pi[:, 0, 0], 0.5 * sigma * g, rtol=1e-12, atol=1e-12 * scale)
    np.testing.assert_allclose(pi[:, 1, 1], -0.5 * sigma * g, rtol=1e-12, atol=1e-12 * scale)
    np.testing.assert_allclose(pi[:, 0, 1], 0.0, atol=1e-12 * scale)
    assert np.all(pi[:, 0, 0][DIST < 2] > 0)


def test_surface_stress_and_force_are_local(surface_at_rest, rest_sigma):
    """Π_i needs a neighbour of the other phase, so Π = 0 exactly farther than r_c = 3h from
    the interface; ∇·Π at i also sees the Π_j of its neighbours, so the surface force is
    exactly zero only farther than 2 r_c = 6h (on this lattice it is already zero beyond 4h;
    the row at 3.5h still feels the stress of the row at 1.5h: |a| ≈ 0.28 against ≈ 43 on the
    interface rows)."""
    _, pi, f_surf, _ = surface_at_rest
    assert np.all(pi[DIST > 3.0] == 0.0)
    assert np.all(f_surf[DIST > 6.0] == 0.0)
    assert np.max(np.abs(f_surf[DIST > 4.0])) <= 1e-12 * 1.0 / (1.0 * DX**2)
    assert np.max(np.abs(f_surf[DIST < 2])) > 1.0  # the test is not vacuous
    scene, state, _ = rest_sigma
    # Far from the interfaces the total acceleration is the at-rest one: zero.
    assert np.max(np.abs(np.asarray(state.acceleration)[DIST > 6.0])) <= 1e-13 * force_scale(scene)


def test_flat_interface_forces(surface_at_rest, rest_sigma):
    """No tangential force on any particle of a flat periodic interface; the normal surface
    force pulls each side away from the interface (it is balanced by the pressure dip of the
    interface layer, METHOD §3) and the two sides cancel."""
    scene, state, _ = rest_sigma
    acc = np.asarray(state.acceleration)
    assert np.max(np.abs(acc[:, 0])) <= 1e-13 * force_scale(scene)
    _, _, f_surf, _ = surface_at_rest
    assert np.max(np.abs(f_surf[:, 0])) <= 1e-12 / DX**2
    m = np.asarray(scene.particles.mass)
    force_y = m * f_surf[:, 1]
    sigma = 1.0
    for y_int in Y_INTERFACES:
        near = np.abs(Y - y_int) < 8 * DX
        below, above = near & (Y < y_int), near & (Y > y_int)
        per_column_below = force_y[below].sum() / NX
        per_column_above = force_y[above].sum() / NX
        # Continuum: ∂_y Π_yy = −(σ/2) δ'(y) integrates to ∓(σ/2) δ(0) Δx per column and side,
        # δ(0) Δx ≈ 0.46–0.5; the discrete value is 0.2156 σ. A sign error or a factor 2 fails.
        assert -0.26 * sigma < per_column_below < -0.18 * sigma
        assert per_column_above == pytest.approx(-per_column_below, rel=1e-10)
    assert abs(force_y.sum()) <= 1e-12 * np.abs(force_y).sum()


# ----------------------------------------------------------------------------- §4 momentum


def test_force_evaluation_conserves_momentum(disordered):
    """Σ_i m_i a_i = 0 (pair terms antisymmetric) with jitter, ρ 1 | 10, η 0.1 | 0.3, σ > 0."""
    scene, state, _ = disordered
    m = np.asarray(scene.particles.mass)[:, None]
    ma = m * np.asarray(state.acceleration)
    assert np.all(np.abs(ma.sum(0)) <= 1e-12 * np.abs(ma).sum(0))
    assert np.abs(ma).sum() > 10.0  # a real, disordered force field


def _direct_acceleration(pos, vel, phase, mass, rho0, eta, sigma, p0, chi, h, box):
    """METHOD.md §1–§5 written out with dense numpy arrays (no neighbour list)."""
    d = pos[:, None, :] - pos[None, :, :]
    d -= np.asarray(box) * np.round(d / np.asarray(box))
    r = np.linalg.norm(d, axis=-1)
    q = r / h
    alpha = 7.0 / (478.0 * math.pi * h**2)
    a3, a2, a1 = (np.clip(3 - q, 0, None), np.clip(2 - q, 0, None), np.clip(1 - q, 0, None))
    W = alpha * (a3**5 - 6 * a2**5 + 15 * a1**5)
    dW = alpha / h * (-5 * a3**4 + 30 * a2**4 - 75 * a1**4)
    off = ~np.eye(len(pos), dtype=bool)
    F = np.where(off, dW / np.where(off, r, 1.0), 0.0)
    gradW = F[..., None] * d  # ∇_i W_ij = F_ij x_ij
    sig_n = W.sum(1)  # includes the self term W(0)
    V = 1.0 / sig_n
    rho = mass * sig_n
    p = p0 * ((rho / rho0[phase]) ** 7 - 1.0) + chi
    stress = -p[:, None, None] * np.eye(2)
    for l in range(len(rho0)):
        g = np.einsum("ij,ijd->id", np.where(phase[None, :] == l, V[None, :] ** 2, 0.0), gradW) / V[:, None]
        gn = np.linalg.norm(g, axis=1)
        present = gn > 1e-8 / h  # METHOD §5 guard: S = 0 when |g| < ε_g ~ 1e-8/h
        S = (gn[:, None, None] ** 2 * np.eye(2) / 2 - g[:, :, None] * g[:, None, :]) / np.where(present, gn, 1.0)[:, None, None]
        S = np.where(present[:, None, None], S, 0.0)
        coeff = np.where(phase != l, sigma[phase, l], 0.0)
        stress += coeff[:, None, None] * S
    VS = V[:, None, None] ** 2 * stress
    force = np.einsum("iab,ijb->ia", VS, gradW) + np.einsum("jab,ijb->ia", VS, gradW)
    e = eta[phase]
    eta_bar = 2 * e[:, None] * e[None, :] / (e[:, None] + e[None, :])
    coef = eta_bar * (V[:, None] ** 2 + V[None, :] ** 2) * F
    force += np.einsum("ij,ijd->id", coef, vel[:, None, :] - vel[None, :, :])
    return force / mass[:, None], rho, p


def test_acceleration_matches_direct_evaluation(disordered):
    """The library's acceleration equals a direct dense evaluation of METHOD §1–§5."""
    scene, state, _ = disordered
    pr = scene.params
    acc, rho, p = _direct_acceleration(
        np.asarray(scene.state.position), np.asarray(scene.state.velocity), PHASE,
        np.asarray(scene.particles.mass), np.asarray(pr.rho0), np.asarray(pr.eta),
        np.asarray(pr.sigma), float(pr.p0), float(pr.chi), scene.model.h, BOX)
    np.testing.assert_allclose(np.asarray(state.density), rho, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(state.pressure), p, rtol=1e-10, atol=1e-10 * float(pr.p0))
    a = np.asarray(state.acceleration)
    # Agreement is ~3e-15 of max |a|: the two differ only in summation order.
    np.testing.assert_allclose(a, acc, rtol=0, atol=1e-12 * np.max(np.abs(acc)))


def test_run_conserves_momentum(disordered, disordered_run):
    """Σ m v after 50 velocity-Verlet steps equals its initial value to round-off."""
    scene, state0, _ = disordered
    state, _, overflow = disordered_run
    assert not bool(overflow)
    m = np.asarray(scene.particles.mass)[:, None]
    p_start = (m * np.asarray(scene.state.velocity)).sum(0)
    v = np.asarray(state.velocity)
    assert np.all(np.isfinite(v))
    assert np.max(np.abs(v - np.asarray(scene.state.velocity))) > 1e-3  # something happened
    p_end = (m * v).sum(0)
    assert np.all(np.abs(p_end - p_start) <= 1e-12 * (m * np.abs(v)).sum(0))
    assert float(state.time) == pytest.approx(N_RUN * float(scene.params.dt), rel=1e-12)


# ----------------------------------------------------------------------------- viscosity


def test_shear_wave_decays_at_the_viscous_rate():
    """u_x = U sin(k y), no surface tension: E_kin decreases monotonically and decays as
    exp(−2 ν k² t) (a wrong sign makes it grow; a missing factor 2 halves the rate)."""
    nu = 0.1
    scene = planar_scene(sigma=0.0, rho=(1.0, 1.0), eta=(nu, nu))
    k = 2 * math.pi / BOX[1]
    vel = np.zeros_like(LATTICE)
    vel[:, 0] = 0.1 * np.sin(k * Y)
    scene = with_state(scene, velocity=vel)
    state, nbrs = prepare(scene)
    run = stepper(scene.model, 10)
    m = np.asarray(scene.particles.mass)
    t, ke = [0.0], [0.5 * float(np.sum(m * np.sum(vel**2, axis=1)))]
    for _ in range(8):
        state, nbrs, overflow = run(state, nbrs, scene.particles, scene.params)
        assert not bool(overflow)
        t.append(float(state.time))
        ke.append(float(np.sum(sphjax.observables.kinetic_energy(state, scene.particles, scene.model))))
    t, ke = np.array(t), np.array(ke)
    assert np.all(np.diff(ke) < 0)
    rate = -np.polyfit(t, np.log(ke), 1)[0]
    assert rate == pytest.approx(2 * nu * k**2, rel=0.03)


# ----------------------------------------------------------------------------- §8 time step


def test_viscous_time_step_uses_the_largest_kinematic_viscosity():
    """Δt ≤ 0.125 h²/ν for every phase (METHOD §8: 0.125 min_k ρ_k h²/η_k)."""
    scene = sphjax.scenes.periodic_drop(dx=1 / 20, eta_drop=5.0, eta_ambient=0.01)
    h = scene.model.h
    nu_max = max(float(e) / float(r) for e, r in zip(scene.params.eta, scene.params.rho0))
    assert scene.info["dt_limits"]["viscous"] == pytest.approx(0.125 * h**2 / nu_max, rel=1e-12)
    assert float(scene.params.dt) <= 0.125 * h**2 / nu_max * (1 + 1e-12)


# ----------------------------------------------------------------------------- float32


@pytest.fixture(scope="module")
def disordered32():
    pos, vel = jittered(seed=7)
    scene = with_state(planar_scene(sigma=1.0, dtype="float32"), pos, vel)
    state, nbrs = prepare(scene)
    return scene, state, nbrs


def f32_tolerance(scene):
    """Accelerations are differences of pressure pair terms of size ~(γ p0 + χ)/(ρ h); float32
    rounds the density to ~eps32, i.e. the pressure to ~eps32·γ p0, and the pair vectors to
    ~eps32·|x|/h (|x|/h ≤ 40 here); summed over ~30 neighbours this is at most a few tens of
    eps32·(γ p0 + χ)/(ρ_min h) (≈ 1 observed on CPU; 50 allowed, ≈ 1e-4 of max |a| ≈ 1200,
    so a wrong factor or sign in any float32-only code path fails by orders of magnitude)."""
    return 50 * EPS32 * force_scale(scene)


def test_float32_accelerations_match_float64(disordered, disordered32):
    scene, s64, _ = disordered
    _, s32, _ = disordered32
    a64, a32 = np.asarray(s64.acceleration), np.asarray(s32.acceleration, dtype=np.float64)
    tol = f32_tolerance(scene)
    assert tol < 1e-3 * np.max(np.abs(a64))
    np.testing.assert_allclose(a32, a64, rtol=0, atol=tol)
    np.testing.assert_allclose(np.asarray(s32.density, np.float64), np.asarray(s64.density), rtol=20 * EPS32)


def test_float32_path_computes_in_float32(disordered32):
    """dtype="float32" must not be promoted back to float64 anywhere in the force evaluation."""
    scene, state, _ = disordered32
    assert scene.state.position.dtype == jnp.float32
    assert state.density.dtype == jnp.float32
    assert state.pressure.dtype == jnp.float32
    assert state.acceleration.dtype == jnp.float32


def test_float32_run_matches_float64(disordered, disordered_run, disordered32):
    scene32, state32, nbrs32 = disordered32
    s32, _, overflow = stepper(scene32.model, N_RUN)(state32, nbrs32, scene32.particles, scene32.params)
    assert not bool(overflow)
    assert s32.velocity.dtype == jnp.float32
    s64 = disordered_run[0]
    v64 = np.asarray(s64.velocity)
    # Velocity error ≤ Σ_steps Δt |δa| with |δa| ≤ the single-evaluation tolerance.
    tol = N_RUN * float(scene32.params.dt) * f32_tolerance(scene32)
    np.testing.assert_allclose(np.asarray(s32.velocity, np.float64), v64, rtol=0, atol=tol)
