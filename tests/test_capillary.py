"""The capillary-rise scene (sphjax.scenes.capillary) and the slot's observables (sphjax.meniscus):
the builder's particles, theory and validation; the observables on particles under a known
meniscus; one coarse run whose raised area keeps the sign and the size of 2σ cos θ/(Δρ g)."""
import functools
import math
import types

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import sphjax
from sphjax import meniscus, theory
from sphjax.geometry import lattice
from sphjax.model import Domain, State
from sphjax.scenes.capillary import capillary_rise

# ----------------------------------------------------------------------------- builder

SMALL = dict(dx=1 / 20, gap=0.5, bond=1.0, box_width=3.0, box_height=2.0, level=1.0, immersion=0.7, top_gap=0.3)


def _counts(scene):
    phase, wall = np.asarray(scene.particles.phase), np.asarray(scene.particles.is_wall)
    return int(np.sum((phase == 0) & ~wall)), int(np.sum((phase == 1) & ~wall))


def test_builder_particles_and_theory():
    scene = capillary_rise(**SMALL)
    dx, slot, kw = SMALL["dx"], scene.info["slot"], SMALL
    t = slot["thickness"]
    assert t == pytest.approx(0.3) and slot["right"] - slot["left"] == pytest.approx(kw["gap"])
    liquid, ambient = _counts(scene)
    # flat start: the liquid fills y < level less the plates' immersed parts, the ambient the rest
    assert liquid * dx**2 == pytest.approx(kw["box_width"] * kw["level"] - 2 * t * kw["immersion"], abs=1e-9)
    plates = 2 * t * (slot["top"] - slot["bottom"])
    assert (liquid + ambient) * dx**2 == pytest.approx(kw["box_width"] * kw["box_height"] - plates, abs=1e-9)
    # gravity from the Bond number, Bo = d² Δρ g/σ with Δρ = 1 − 0.1
    g = kw["bond"] * 1.0 / (0.9 * kw["gap"] ** 2)
    assert float(-scene.params.gravity[1]) == pytest.approx(g, rel=1e-12)
    assert scene.info["young_angle"] == pytest.approx(60.0, abs=1e-9)
    assert scene.info["theory"]["area"] == pytest.approx(2 * 0.5 / (0.9 * g), rel=1e-12)
    assert scene.info["theory"]["mean_height"] == pytest.approx(scene.info["theory"]["area"] / kw["gap"], rel=1e-12)
    assert scene.info["kwargs"]["bond"] == kw["bond"]


@pytest.mark.parametrize("theta, sigmas", [(60.0, (0.5, 1.0)), (120.0, (1.0, 0.5))])
def test_meniscus_start_holds_the_theory_area(theta, sigmas):
    scene = capillary_rise(**SMALL, start="meniscus", sigma_1w=sigmas[0], sigma_2w=sigmas[1])
    area = theory.capillary_rise_area(1.0, theta, 0.9, float(-scene.params.gravity[1]))
    # the lattice's cells under the meniscus: within one row of the slot's width
    assert float(meniscus.raised_area(scene.state, scene)) == pytest.approx(area, abs=SMALL["dx"] * SMALL["gap"])
    assert float(meniscus.reservoir_level(scene.state, scene)) == pytest.approx(SMALL["level"], abs=1e-9)


@pytest.mark.parametrize("bad, match", [
    (dict(gap=0.52), "gap"), (dict(gap=0.35), "gap"), (dict(bond=0.0), "bond"), (dict(rho_ambient=1.0), "rho_liquid"),
    (dict(start="tall"), "start"), (dict(immersion=0.85), "level - immersion"),
    (dict(sigma_1w=1.0, sigma_2w=0.5, immersion=0.4, level=0.7), "immersion"),
    (dict(top_gap=0.1), "top_gap"), (dict(box_height=1.6, top_gap=0.3), "plates' top"),
    (dict(plate_thickness=0.2), "plate_thickness"), (dict(sigma_2w=2.5), "sigma"),
])
def test_builder_rejects(bad, match):
    with pytest.raises(ValueError, match=match):
        capillary_rise(**{**SMALL, **bad})


def test_builder_unknown_keyword():
    with pytest.raises(TypeError, match="did you mean 'bond'"):
        capillary_rise(bondd=0.5)


# ----------------------------------------------------------------------------- observables, synthetic


def _synthetic(theta, bond, dx, gap=0.5, level=1.0, width=2.0, height=2.2, thickness=0.1):
    """Liquid particles (Δx² each, density 1) under the theory's meniscus in a slot centred at
    x = 1, flat at ``level`` elsewhere, ambient above; plates as holes; a scene-like namespace."""
    g = bond / gap**2
    m = theory.slot_meniscus(gap, theta, 1.0, 1.0, g, n=2001)
    left, right = 1.0 - gap / 2, 1.0 + gap / 2
    x = lattice((0.0, 0.0), (width, height), dx)
    bottom, top = 0.3, 2.0
    plate = ((x[:, 0] > left - thickness) & (x[:, 0] < left) | (x[:, 0] > right) & (x[:, 0] < right + thickness)) & (
        x[:, 1] > bottom) & (x[:, 1] < top)
    x = x[~plate]
    in_slot = (x[:, 0] > left) & (x[:, 0] < right)
    surface = level + np.where(in_slot, np.interp(x[:, 0] - 1.0, m["x"], m["y"]), 0.0)
    phase = np.where(x[:, 1] < surface, 0, 1)
    slot = {"left": left, "right": right, "centre": 1.0, "bottom": bottom, "top": top, "reference": bottom + 0.15,
            "far": 0.0, "far_width": 0.6}
    scene = types.SimpleNamespace(
        info={"name": "synthetic", "slot": slot},
        particles=types.SimpleNamespace(phase=jnp.asarray(phase), is_wall=jnp.zeros(len(x), bool),
                                        mass=jnp.full(len(x), dx**2)),
        model=types.SimpleNamespace(dx=dx, domain=Domain((0.0, 0.0), (width, height), (True, False))))
    zeros = jnp.zeros_like(jnp.asarray(x))
    state = State(position=jnp.asarray(x), velocity=zeros, acceleration=zeros, density=jnp.ones(len(x)),
                  pressure=jnp.zeros(len(x)), time=jnp.zeros(()))
    return state, scene, m


@pytest.mark.parametrize("theta, bond", [(60.0, 0.5), (120.0, 2.0), (30.0, 1.0)])
def test_observables_of_a_known_meniscus(theta, bond):
    dx, level = 1 / 200, 1.0
    state, scene, m = _synthetic(theta, bond, dx, level=level)
    assert float(meniscus.reservoir_level(state, scene)) == pytest.approx(level, abs=1e-9)
    # cells of the lattice under the curve: the area within half a row of the slot's width
    area = theory.capillary_rise_area(1.0, theta, 1.0, bond / 0.5**2)
    assert float(meniscus.raised_area(state, scene)) == pytest.approx(area, abs=0.5 * dx * 0.5)
    assert float(meniscus.rise_height(state, scene)) == pytest.approx(m["centre_height"], abs=dx)
    angles = np.asarray(jax.jit(functools.partial(meniscus.meniscus_angles, scene=scene))(state))
    assert np.allclose(angles, theta, atol=3.0), angles  # a circle fitted to a meniscus of Bo <= 2


def test_angles_tell_rise_from_depression_and_flat():
    dx = 1 / 100
    rise, dip = (_synthetic(t, 2.0, dx) for t in (45.0, 135.0))
    a_rise = np.asarray(meniscus.meniscus_angles(*rise[:2]))
    a_dip = np.asarray(meniscus.meniscus_angles(*dip[:2]))
    assert np.all(a_rise < 60.0) and np.all(a_dip > 120.0)
    assert np.allclose(a_rise + a_dip, 180.0, atol=1.0)  # a mirror image y -> -y


# ----------------------------------------------------------------------------- one coarse run


@pytest.mark.slow
@pytest.mark.validation
@pytest.mark.parametrize("theta, sigmas", [(60.0, (0.5, 1.0)), (120.0, (1.0, 0.5))])
def test_coarse_run_keeps_the_raised_area(theta, sigmas):
    # Δx = 1/20, the slot 10 particles wide, from the theory's meniscus; t = 0.5 (the column's
    # settling time from a flat start, info["t_end"], is ~ 4 and too long for a test)
    scene = capillary_rise(**SMALL, start="meniscus", sigma_1w=sigmas[0], sigma_2w=sigmas[1], rho_ambient=0.5,
                           eta_ambient=0.05, sound_speed=30.0)
    g = float(-scene.params.gravity[1])
    expected = 2 * 1.0 * math.cos(math.radians(theta)) / (0.5 * g)  # 2σ cos θ/(Δρ g)
    # the plates' square ends: a particle grazing a corner may dip a fraction of Δx into it
    result = sphjax.simulate(scene, t_end=0.5, n_records=5, observables=meniscus.OBSERVABLES, progress=False,
                             limits=sphjax.failures.Limits(wall_margin=0.5))
    area = np.asarray(result.history["raised_area"])[-3:]
    assert np.all(np.sign(area) == np.sign(math.cos(math.radians(theta))))
    # within 30%: a lost cos θ (a factor 2 at these angles) or a flipped sign fails
    assert np.all(np.abs(area - expected) < 0.3 * abs(expected)), (area, expected)
