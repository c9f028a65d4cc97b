"""Validation of the core engine against analytical results on periodic two-phase problems."""
import numpy as np
import pytest

import sphjax
from sphjax import observables, theory


def _late_mean(values):
    """Mean over the second half of the records (acoustic oscillations average out)."""
    values = np.asarray(values)
    return float(values[len(values) // 2:].mean())


@pytest.mark.slow
@pytest.mark.parametrize("rho_drop, rho_ambient", [(1.0, 1.0), (10.0, 1.0)])
def test_laplace_jump_periodic_drop(rho_drop, rho_ambient):
    """Δp = σ/R within 3 % (R = 0.25 in a periodic 0.75 box, Δx = 1/40, h = 1.3Δx), for density
    ratios 1 and 10: measured +1.4 % and +0.25 % (the 1 × 1 box gives +1.5 % at ratio 1 with
    1.8× the particles: the jump is local, the images' interfaces are 0.25 apart, beyond two
    kernel supports).

    This pins the CSS normalisation α = σ/|∇C|: a missing factor 2 or 1/d shows at once.
    """
    scene = sphjax.scenes.periodic_drop(radius=0.25, box=0.75, dx=1 / 40, h_factor=1.3,
                                        rho_drop=rho_drop, rho_ambient=rho_ambient)
    result = sphjax.simulate(scene, t_end=1.0, n_records=20, observables={"dp": observables.laplace_jump})
    expected = theory.laplace_jump(1.0, scene.info["radius_discrete"])
    measured = _late_mean(result.history["dp"])
    assert measured == pytest.approx(expected, rel=0.03)
    assert np.all(result.history["min_pressure"] > 0)


@pytest.mark.validation
@pytest.mark.slow
def test_square_drop_relaxes_to_circle():
    """A square patch becomes a circle of the same area and its kinetic energy decays."""
    scene = sphjax.scenes.square_drop(side=0.5, dx=1 / 40, h_factor=1.3)
    result = sphjax.simulate(scene, t_end=1.5, n_records=30)
    ke = result.history["kinetic_energy"].sum(axis=1)
    assert ke[-1] < 0.05 * ke.max()

    drop = np.asarray(scene.particles.phase) == 0
    x = np.asarray(result.state.position)[drop] - np.asarray(observables.drop_centroid(result.state, scene))
    r2 = np.sum(x**2, axis=1)
    # mean r² of the particles of a disc / square of the drop's present area A (the Laplace
    # pressure compresses it by ~0.4 %); dx²/6 is the second moment of each particle's own cell
    area = float(np.sum(np.asarray(scene.particles.mass)[drop] / np.asarray(result.state.density)[drop]))
    dx = scene.model.dx
    circle, square = area / (2 * np.pi) - dx**2 / 6, area / 6 - dx**2 / 6
    assert abs(r2.mean() - circle) < 0.1 * abs(square - circle)
    # fourfold symmetry of the square is gone: <cos 4φ> weighted by r² is near zero
    phi = np.arctan2(x[:, 1], x[:, 0])
    x0 = np.asarray(scene.state.position)[drop] - 0.5
    phi0 = np.arctan2(x0[:, 1], x0[:, 0])
    c4 = np.mean(r2 * np.cos(4 * phi)) / r2.mean()
    c4_initial = np.mean(np.sum(x0**2, 1) * np.cos(4 * phi0)) / np.mean(np.sum(x0**2, 1))
    assert abs(c4) < 0.1 * abs(c4_initial)
    assert observables.spurious_current(result.state, scene) < 1e-2
