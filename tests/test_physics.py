"""Unit tests of the core physics (docs/method.md §2 density, §4 momentum, §8 time step, §9
integration) on the small periodic two-phase lattice of `planar_lattice`; the §5 colour
gradient and surface stress are in test_surface.py.
"""
import math

import jax.numpy as jnp
import numpy as np
import pytest

import sphjax
from planar_lattice import (BOX, DIST, EPS32, EPS64, GAMMA, LATTICE, PHASE, Y, force_scale, jittered, lattice_sum_2d,
                            planar_scene, prepare, prepared, stepper, with_state)


# ----------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def rest_single():
    """One fluid at rest (both phases ρ = 1, η = 0.1, no surface tension)."""
    return prepared(planar_scene(sigma=0.0, rho=(1.0, 1.0), eta=(0.1, 0.1)))


@pytest.fixture(scope="module")
def rest_jump():
    """Density jump ρ = 1 | 10 at rest, no surface tension."""
    return prepared(planar_scene(sigma=0.0))


@pytest.fixture(scope="module")
def disordered():
    """Jittered lattice, random velocities, ρ = 1 | 10, η = 0.1 | 0.3, σ¹² = 1 (float64)."""
    pos, vel = jittered(seed=7)
    return prepared(with_state(planar_scene(sigma=1.0), pos, vel))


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


# ----------------------------------------------------------------------------- §4 momentum


def test_force_evaluation_conserves_momentum(disordered):
    """Σ_i m_i a_i = 0 (pair terms antisymmetric) with jitter, ρ 1 | 10, η 0.1 | 0.3, σ > 0."""
    scene, state, _ = disordered
    m = np.asarray(scene.particles.mass)[:, None]
    ma = m * np.asarray(state.acceleration)
    assert np.all(np.abs(ma.sum(0)) <= 1e-12 * np.abs(ma).sum(0))
    assert np.abs(ma).sum() > 10.0  # a real, disordered force field


def _direct_acceleration(pos, vel, phase, mass, rho0, eta, sigma, p0, chi, h, box):
    """docs/method.md §1–§5 written out with dense numpy arrays (no neighbour list)."""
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
    assert scene.scales.dt_limits["viscous"] == pytest.approx(0.125 * h**2 / nu_max, rel=1e-12)
    assert float(scene.params.dt) <= 0.125 * h**2 / nu_max * (1 + 1e-12)


# ----------------------------------------------------------------------------- float32


@pytest.fixture(scope="module")
def disordered32():
    pos, vel = jittered(seed=7)
    return prepared(with_state(planar_scene(sigma=1.0, dtype="float32"), pos, vel))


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
