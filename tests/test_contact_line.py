"""The contact-line treatments on short, coarse sessile-drop runs in a 2 × 1 channel.

Fig. 5's quiet contact line: at Δx = 1/15, t = 4 the drop's kinetic energy with the paper's image
phase (contact_line="image") is ~240× below the original method's, with the recommended
treatment (contact_line="smooth_image", the default) ~185×. The angles are those of the
default: 117.6° for Young's 120° and 64.7° for 60° at Δx = 1/15, t = 8 (experiments/README.md
has the long runs).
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
    for method in ("original", "image"):
        runs[method] = sphjax.simulate(sphjax.scenes.sessile_drop(contact_line=method, **COARSE), t_end=4.0,
                                       n_records=20)
    runs["smooth_image"] = sphjax.simulate(sphjax.scenes.sessile_drop(**COARSE), t_end=4.0, n_records=20)
    return runs


@pytest.mark.validation
@pytest.mark.slow
def test_image_phase_removes_the_contact_line_currents(ninety_degree_runs):
    """Paper Fig. 5: the image method's drop kinetic energy is orders of magnitude lower.

    The paper reports ~10³ after long runs (experiments/README.md, "Fig. 3–5"); this short coarse
    run gives ~240× for the paper's image phase. Without the condition the ratio is 1.
    """
    ke = {m: _late(r, "kinetic_energy")[:, 0].mean() for m, r in ninety_degree_runs.items()}
    assert ke["original"] / ke["image"] > 100


@pytest.mark.slow
def test_the_default_keeps_the_contact_line_quiet(ninety_degree_runs):
    """The default treatment, smooth_image: ~185× below the original method on this short
    coarse run."""
    ke = {m: _late(r, "kinetic_energy")[:, 0].mean() for m, r in ninety_degree_runs.items()}
    assert ke["original"] / ke["smooth_image"] > 100


@pytest.mark.slow
@pytest.mark.parametrize("method", ["image", "smooth_image"])
def test_neutral_wall_keeps_ninety_degrees(ninety_degree_runs, method):
    """σ¹ʷ = σ²ʷ = 0: the image treatments hold the contact angle near 90° (89.0° and 91.2° on
    this grid at t = 4; the original method's spurious vortices move it by more)."""
    angle = _late(ninety_degree_runs[method], "contact_angle").mean()
    assert angle == pytest.approx(90.0, abs=4.0)


@pytest.mark.validation
@pytest.mark.slow
def test_on_the_hexagonal_lattice_with_wendland_c4_the_image_method_comes_to_rest():
    """The 90° drop started as its equilibrium semicircle (start="cap") on the hexagonal lattice
    with the C4 kernel, Δx = 1/10: with the default treatment its kinetic energy decays
    exponentially, tenfold per unit time (window means 3.8·10⁻⁸ over t ∈ [2, 3], 2.9·10⁻¹⁰ over
    [4, 5]; 8·10⁻¹⁷ at t = 10, 1·10⁻²⁶ at t = 20, measured with the quintic mirror weights),
    while the original method's stays above 10⁻⁵. A wrong wall colour, a
    missing image phase or an unstable lattice would leave it at the original method's level or
    make it grow. (Single records are no measure here: the decaying acoustic oscillation makes
    the KE of two records 0.01 apart differ by a factor of a few.)"""
    scene = dict(dx=1 / 10, start="cap", lattice="hexagonal", kernel="wendland_c4")
    runs = {"image": sphjax.simulate(sphjax.scenes.sessile_drop(**scene), t_end=5.0, n_records=20).history,
            "original": sphjax.simulate(sphjax.scenes.sessile_drop(contact_line="original", **scene),
                                        t_end=5.0, n_records=20).history}

    def mean_ke(run, lo, hi):
        t, ke = np.asarray(runs[run]["t"]), np.asarray(runs[run]["kinetic_energy"])[:, 0]
        return ke[(t >= lo) & (t <= hi)].mean()

    assert mean_ke("image", 4, 5) < 1e-9
    assert mean_ke("image", 4, 5) < 0.03 * mean_ke("image", 2, 3)  # still decaying (0.008)
    assert mean_ke("original", 4, 5) > 1e-5
    assert np.asarray(runs["image"]["contact_angle"])[-1] == pytest.approx(90.0, abs=1.0)


@pytest.mark.validation
@pytest.mark.slow
@pytest.mark.parametrize("sigma_1w, sigma_2w", [(1.0, 0.5), (0.5, 1.0)])
def test_wetting_and_non_wetting_angles(sigma_1w, sigma_2w):
    """Young: 120° for (σ¹ʷ, σ²ʷ) = (1, 0.5), 60° for (0.5, 1); measured 117.6° and 64.7° at
    Δx = 1/15, t = 8 with the defaults (the long runs at Δx = 1/20 settle at 119.9° and 61.0°). The tolerance, 7.5°, is half the distance to the angles of a wall tension at
    half strength (104.5° / 75.5°), so it catches that and a swapped sign."""
    scene = sphjax.scenes.sessile_drop(sigma_1w=sigma_1w, sigma_2w=sigma_2w, **COARSE)
    young = theory.young_angle(1.0, sigma_1w, sigma_2w)
    result = sphjax.simulate(scene, t_end=8.0, n_records=20)  # the 60° drop still spreads at t = 4
    angle = _late(result, "contact_angle").mean()
    assert angle == pytest.approx(young, abs=7.5)
