"""The paper's Fig. 7 case, coarse: a drop on a wall under gravity against the exact 2-D sessile drop.

`spreading_drop` starts a semicircle of radius R0 on the wall; gravity flattens it and the wall
tensions set its contact angle. Its equilibrium is the exact 2-D sessile drop of the same area
and Eötvös number (`theory.sessile_drop_2d`: the Young–Laplace outline with a hydrostatic
pressure, ending at Young's angle). The height and the contact base of that drop depend on both
the gravity (through Eo = Δρ g R0²/σ¹²) and the wall tensions (through Young's angle), so the
run checks the body force, the buoyancy-corrected density difference and the fluid–wall stress
together. The long, fine runs of this case are in experiments/README.md ("Fig. 7").
"""
import numpy as np
import pytest

import sphjax
from sphjax import theory

# R0 = 10 Δx in a 3.5 × 1.5 channel (735 particles). Young's angle 120° (σ¹ʷ = 1, σ²ʷ = 0.5):
# the semicircle start is close to its final shape, so the drop settles by t ≈ 2. A drop twice
# as dense as its ambient (Δρ = 1) keeps the sound speed, set by the lightest phase, and with it
# the step, 3× larger than the paper's ρ_ambient = 0.1.
SCENE = dict(radius=1.0, dx=1 / 10, eotvos=2.0, box_width=3.5, box_height=1.5, rho_drop=2.0,
             rho_ambient=1.0, sigma_1w=1.0, sigma_2w=0.5)
T_END, SETTLED = 3.0, 2.0


@pytest.fixture(scope="module")
def spread():
    scene = sphjax.scenes.spreading_drop(**SCENE)
    result = sphjax.simulate(scene, t_end=T_END, n_records=30, progress=False)
    h = result.history
    late = np.asarray(h["t"]) >= SETTLED
    measured = {key: float(np.mean(np.asarray(h[key])[late])) for key in ("drop_height", "base_width")}
    return scene, result, measured


@pytest.mark.validation
@pytest.mark.slow
def test_heavy_drop_on_a_wall_takes_the_exact_sessile_shape(spread):
    """Height e and contact base 2a of the settled drop (means over t ∈ [2, 3]) against the exact
    2-D sessile drop at Eo = 2, θ = 120°: e = 0.931 R0, 2a = 1.917 R0.

    Measured at this resolution: −1.4 % in height, +1.3 % in base (the same with the walls'
    fields from their mirror points). The tolerances, 4 % on the height and 5 % on the base, are
    about three times that error and inside what a wrong factor changes in the exact drop:
    gravity × 2 (Eo = 4: e −16 %, 2a +20 %), gravity × ½ (Eo = 1: +11 %, −12 %), the wall
    tensions × ½ (θ = 104.5°: −7 %, +15 %) or sign-flipped (θ = 60°: −35 %, +78 %); × 2 leaves
    no equilibrium (cos θ = −1). With those bugs planted the run reads e −10.6 % (gravity × 2,
    still sinking at t = 3), −18 % (wall stress sign-flipped) and +10.5 % (wall stress × 2)."""
    scene, result, measured = spread
    exact = theory.sessile_drop_2d(SCENE["eotvos"], theory.young_angle(1.0, SCENE["sigma_1w"], SCENE["sigma_2w"]),
                                   SCENE["radius"])
    assert exact["height"] == pytest.approx(0.9313, abs=1e-4)  # the reference itself
    assert measured["drop_height"] == pytest.approx(exact["height"], rel=0.04)
    assert measured["base_width"] == pytest.approx(2 * exact["half_width"], rel=0.05)


@pytest.mark.slow
def test_the_spreading_drop_is_at_rest_and_keeps_its_area(spread):
    """Settled means at rest: the kinetic energy of both phases over t ∈ [2, 3] is below a tenth
    of its peak (measured: 1/30; what is left is the square lattice's slow residual current), and
    the drop's area Σ m/ρ stays within 2 % of the start's n_drop Δx² (mass is exact; the
    density is compressed by at most δ = 1 % by design, plus the hydrostatic head)."""
    scene, result, _ = spread
    ke = np.asarray(result.history["kinetic_energy"]).sum(axis=1)
    late = np.asarray(result.history["t"]) >= SETTLED
    assert ke[late].mean() < 0.1 * ke.max()
    drop = np.asarray(scene.particles.phase) == 0
    area = float(np.sum(np.asarray(scene.particles.mass)[drop] / np.asarray(result.state.density)[drop]))
    assert area == pytest.approx(scene.info["area"], rel=0.02)
