"""The contact-line condition on short, coarse sessile-drop runs (Δx = 1/15, a 2 × 1 channel).

Measured with the default wall-stress variant B (experiments/README.md has the long runs):
at t = 4 the drop's kinetic energy with the image method is ~160× below the original method's,
and the wetting / non-wetting drops sit on the right side of 90° at the right distance.
"""
import numpy as np
import pytest

import sphjax
from sphjax import theory

COARSE = dict(dx=1 / 15, box_width=2.0, box_height=1.0)


def _late(result, key):
    h = result.history
    late = h["t"] >= 0.75 * h["t"][-1]
    return np.asarray(h[key])[late]


@pytest.fixture(scope="module")
def ninety_degree_runs():
    runs = {}
    for method in ("none", "image"):
        scene = sphjax.scenes.sessile_drop(contact_line=method, **COARSE)
        runs[method] = sphjax.simulate(scene, t_end=4.0, n_records=20)
    return runs


def test_image_phase_removes_the_contact_line_currents(ninety_degree_runs):
    """Paper Fig. 5: the image method's drop kinetic energy is orders of magnitude lower.

    The paper reports ~10³ after long runs; this short coarse run gives ~160×; a drop in the
    original method keeps its spurious vortices, so a ratio below 30 means the condition is off.
    """
    ke = {m: _late(r, "kinetic_energy")[:, 0].mean() for m, r in ninety_degree_runs.items()}
    assert ke["none"] / ke["image"] > 30


def test_neutral_wall_keeps_ninety_degrees(ninety_degree_runs):
    """σ¹ʷ = σ²ʷ = 0: the image method holds the contact angle at 90° (within 4° on this grid)."""
    angle = _late(ninety_degree_runs["image"], "contact_angle").mean()
    assert angle == pytest.approx(90.0, abs=4.0)


@pytest.mark.parametrize("sigma_1w, sigma_2w", [(1.0, 0.5), (0.5, 1.0)])
def test_wetting_and_non_wetting_angles(sigma_1w, sigma_2w):
    """Young: 120° for (σ¹ʷ, σ²ʷ) = (1, 0.5), 60° for (0.5, 1). The tolerance, 10°, catches a
    swapped sign (120 ↔ 60) and a wall tension at half strength (104.5° / 75.5°)."""
    scene = sphjax.scenes.sessile_drop(sigma_1w=sigma_1w, sigma_2w=sigma_2w, **COARSE)
    young = theory.young_angle(1.0, sigma_1w, sigma_2w)
    result = sphjax.simulate(scene, t_end=8.0, n_records=20)  # the 60° drop still spreads at t = 4
    angle = _late(result, "contact_angle").mean()
    assert angle == pytest.approx(young, abs=10.0)
