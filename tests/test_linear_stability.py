"""sphjax.derivatives.stability (linear_modes): the linearised dynamics of a particle configuration.

The square lattice of one fluid (two phases of equal density and viscosity, no surface tension)
in a periodic box is an exact equilibrium. Under the background pressure χ the pressure term is
χ ∇_i Σ_k V_k, a soft repulsion, of which the square lattice is a saddle: the lattice is unstable.
At χ = 0 it is neutral. A perturbation along the fastest mode must grow at the predicted
rate in the full nonlinear simulation. The hexagonal lattice with the Wendland C4 kernel is
stable under the same χ.
"""
import jax.numpy as jnp
import numpy as np
import pytest

import sphjax
from sphjax.derivatives.stability import MAX_UNKNOWNS, linear_modes, linearised_dynamics

BOX = 0.6  # 12 × 12 particles at Δx = 1/20: 576 unknowns


def _uniform_lattice(chi=None, **kw):
    scene = sphjax.scenes.periodic_drop(dx=1 / 20, box=BOX, radius=0.12, chi=chi, **kw)
    return scene.replace(model=scene.model.replace(surface_tension=False))


@pytest.fixture(scope="module")
def lattice_modes():
    scene = _uniform_lattice()
    return scene, linear_modes(scene, n_modes=4)


@pytest.mark.slow
def test_uniform_lattice_at_zero_background_pressure_is_neutral(lattice_modes):
    neutral = linear_modes(_uniform_lattice(chi=0.0), n_modes=1).max_growth_rate
    unstable = lattice_modes[1].max_growth_rate
    assert unstable > 0.5  # 1.06 here: e-folds in one time unit
    assert abs(neutral) < 0.01 * unstable


@pytest.mark.slow
def test_the_hexagonal_lattice_is_stable_with_the_wendland_c4_kernel(lattice_modes):
    """Under the default χ: the hexagonal lattice with C4 is neutral to the eigensolver's
    precision (3·10⁻⁶ here), with the quintic spline it grows (0.003 in this box), and the square
    lattice is a saddle with both kernels (C4: 2.06, the quintic 0.81): the lattice and the kernel
    both matter. chi is the square lattice's, so that all four feel the same background pressure."""
    chi = float(lattice_modes[0].params.chi)
    rate = {(lat, k): linear_modes(_uniform_lattice(chi, lattice=lat, kernel=k), n_modes=1).max_growth_rate
            for lat, k in [("hexagonal", "wendland_c4"), ("hexagonal", "quintic"), ("square", "wendland_c4")]}
    square_quintic = lattice_modes[1].max_growth_rate
    assert abs(rate["hexagonal", "wendland_c4"]) < 1e-4 * square_quintic
    assert rate["hexagonal", "quintic"] > 1e-3
    assert rate["square", "wendland_c4"] > square_quintic


@pytest.mark.slow
def test_translation_and_viscous_damping(lattice_modes):
    """K and D annihilate a uniform translation (the forces depend on relative positions and
    velocities only); D is symmetric and negative semi-definite (viscosity only dissipates)."""
    modes = lattice_modes[1]
    shift = np.tile([1.0, 0.0], len(modes.fluid))
    scale = np.abs(modes.stiffness).max()
    assert np.abs(modes.stiffness @ shift).max() < 1e-9 * scale
    assert np.abs(modes.damping @ shift).max() < 1e-9 * np.abs(modes.damping).max()
    assert np.allclose(modes.damping, modes.damping.T, atol=1e-10 * np.abs(modes.damping).max())
    assert np.linalg.eigvalsh(modes.damping).max() < 1e-9 * np.abs(modes.damping).max()


@pytest.mark.slow
def test_the_fastest_mode_grows_at_its_rate_in_the_nonlinear_run(lattice_modes):
    scene, modes = lattice_modes
    rate = modes.rates[0]
    assert abs(rate.imag) < 1e-9 * abs(rate.real)  # a divergence, not an oscillation
    shape = modes.position[0]
    shape = (shape * np.exp(-1j * np.angle(shape.ravel()[np.argmax(np.abs(shape))]))).real
    x0 = np.asarray(scene.state.position)
    eps = 1e-6 * scene.model.dx
    start = scene.state.replace(position=jnp.asarray(x0 + eps * shape), velocity=jnp.asarray(eps * rate.real * shape))

    def amplitude(state, scene):
        d = state.position - x0
        return jnp.sum((d - BOX * jnp.round(d / BOX)) * shape)

    result = sphjax.simulate(scene, 4.0, n_records=40, initial_state=start, observables={"amplitude": amplitude},
                             progress=False)
    t, a = result.history["t"], result.history["amplitude"]
    late = t >= 1.0
    assert a[-1] / a[0] > 30  # it did grow, by e^4
    measured = np.polyfit(t[late], np.log(a[late]), 1)[0]
    assert measured == pytest.approx(rate.real, rel=0.01)


def test_bad_arguments_are_named():
    scene = _uniform_lattice()
    with pytest.raises(ValueError, match="n_modes"):
        linear_modes(scene, n_modes=0)
    with pytest.raises(ValueError, match="batch"):
        linearised_dynamics(scene, batch=0)
    big = sphjax.scenes.periodic_drop(dx=1 / 60, box=1.2, radius=0.3)
    with pytest.raises(ValueError, match="MAX_UNKNOWNS"):
        linearised_dynamics(big)
    assert 2 * 2 * big.particles.n > MAX_UNKNOWNS
