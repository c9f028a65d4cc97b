"""Young's law with nonzero wall tensions: the equilibrium angle and its derivatives.

Young: cos θ = (σ²ʷ − σ¹ʷ)/σ¹², so θ depends on the difference of the wall tensions only, and
    dθ/dσ¹ʷ = +(180/π)/(σ¹² sin θ),   dθ/dσ²ʷ = −(180/π)/(σ¹² sin θ)   (degrees per unit σ),
±57.3 °/σ at 90°. A drop with σ¹ʷ = σ²ʷ = 0.5 must sit at 90° like the neutral wall, and its
simulated angle must respond to each wall tension with Young's sign and size. The tests with
σ¹ʷ = σ²ʷ = 0 cannot see an error in the fluid–wall stress; these can. The 120° and 60° drops
are in test_contact_line.py, the 120° drop under gravity in test_spreading.py.

One coarse drop (Δx = 1/10, the 2 × 1 channel, 320 particles), equilibrated once to t = 3.
"""
import math

import numpy as np
import pytest

import sphjax
from sphjax import theory

SCENE = dict(dx=1 / 10, box_width=2.0, box_height=1.0, sigma_1w=0.5, sigma_2w=0.5)
T_EQ, WINDOW = 3.0, 3.0


@pytest.fixture(scope="module")
def scene():
    return sphjax.scenes.sessile_drop(**SCENE)


@pytest.fixture(scope="module")
def equilibrated(scene):
    return sphjax.simulate(scene, T_EQ, n_records=30, progress=False)


@pytest.mark.slow
def test_equal_wall_tensions_give_ninety_degrees(scene, equilibrated):
    """σ¹ʷ = σ²ʷ = 0.5: Young's angle is 90°, as for a neutral wall. Over t ∈ [2, 3] the angle
    stays within 2° of 90° (measured 89.9°–90.9°; the rectangle start reads 46° and overshoots to
    93.5° by t = 0.6) and the drop is at rest, its kinetic energy below 10⁻³ of the start's peak.
    A fluid–wall stress that acted on one phase only (the ambient's σ²ʷ lost) would give
    cos θ = −σ¹ʷ/σ¹², 120°; one that did not cancel between equal tensions (wall stress "A",
    whose wall tension rises where the phases meet) moves the contact line by several degrees."""
    assert scene.info["young_angle"] == pytest.approx(90.0)
    h = equilibrated.history
    late = np.asarray(h["t"]) >= T_EQ - 1.0
    angle = np.asarray(h["contact_angle"])[late]
    assert np.all(np.abs(angle - 90.0) < 2.0), angle
    ke = np.asarray(h["kinetic_energy"])[:, 0]
    assert ke[late].max() < 1e-3 * ke.max()


@pytest.mark.validation
@pytest.mark.slow
def test_angle_derivatives_have_youngs_sign_and_size(scene, equilibrated):
    """Autodiff through a 3-unit window from the equilibrated 90° drop (`sensitivity`,
    method="window", forward mode, the angle averaged over the window's last quarter, no
    damping) against Young's law, not against the code's own finite
    differences: dθ/dσ¹ʷ = +57.3 and dθ/dσ²ʷ = −57.3 °/σ, each within 25 %.

    Measured here: +51.0 and −51.9 °/σ (−11 %, −9 %). The window derivative is the tangent of
    the drop's response to a change of σ over the window: at this resolution it reads
    40 / 51 / 72 / 125 °/σ for windows of 2 / 3 / 4 / 6 time units (the contact line needs
    ~3 units to move to its new angle; beyond that the square lattice's slowly growing modes
    grow the tangent too). The 25 % band (43–72 °/σ) fails a flipped sign of the fluid–wall
    stress (measured −35 / +37 °/σ), the fluid–wall stress × 2 (+81 / −91 °/σ: Young's slope
    doubles, the 3-unit window sees most of it; the drop is not at rest either) or × ½
    (+23.6 / −23.5 °/σ), and swapped wall tensions (both signs flipped)."""
    young = theory.young_angle_derivatives(1.0, SCENE["sigma_1w"], SCENE["sigma_2w"])
    assert young["sigma_1w"] == pytest.approx(180 / math.pi) and young["sigma_2w"] == pytest.approx(-180 / math.pi)
    state = equilibrated.state
    angle, grads = sphjax.sensitivity(scene, float(state.time) + WINDOW, wrt=("sigma_1w", "sigma_2w"),
                                      method="window", window=WINDOW, average=0.25, damping=0.0, state=state)
    assert angle == pytest.approx(90.0, abs=2.0)
    for name in ("sigma_1w", "sigma_2w"):
        assert grads[name] == pytest.approx(young[name], rel=0.25), grads
