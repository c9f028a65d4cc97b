"""Drop-shape observables (`sphjax.drop_shape`) on synthetic lattice caps: the contact angle
(outline fit and the paper's simple estimate), height and base width against the exact circular
cap, their convergence with Δx, differentiability and periodic wrap-around. No simulation."""
import functools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from rotated_scene import rotated
from sphjax import drop_shape, theory
from sphjax.scenes.wetting import sessile_drop

# ----------------------------------------------------------------------------- synthetic caps


def _cap_scene(theta, dx, area=0.5, box_width=2.0, box_height=1.0):
    """Lattice points inside the exact circular cap of area ``area`` and angle θ are the drop."""
    base = sessile_drop(box_width=box_width, box_height=box_height, dx=dx)
    cap = theory.circular_cap(area, theta)
    x = np.asarray(base.state.position)
    wall = np.asarray(base.particles.is_wall)
    centre = np.array([box_width / 2, -cap["R"] * math.cos(math.radians(theta))])
    inside = (np.sum((x - centre) ** 2, axis=1) < cap["R"] ** 2) & (x[:, 1] > 0)
    phase = np.where(wall, 2, np.where(inside, 0, 1))
    particles = base.particles.replace(phase=jnp.asarray(phase))
    return base.replace(particles=particles), cap


def _measure(scene, state=None):
    def all_shapes(state):
        return {name: getattr(drop_shape, name)(state, scene)
                for name in ("contact_angle", "contact_angle_simple", "drop_height", "base_width", "wetted_length")}
    out = jax.jit(all_shapes)(scene.state if state is None else state)
    return {k: float(v) for k, v in out.items()}


@functools.lru_cache(maxsize=None)
def _cap_measurements(theta, inv_dx):
    scene, cap = _cap_scene(theta, 1.0 / inv_dx)
    return _measure(scene), cap


@pytest.mark.parametrize("theta", [60.0, 90.0, 120.0])
@pytest.mark.parametrize("inv_dx", [30, pytest.param(60, marks=pytest.mark.slow)])
def test_cap_shape_observables(theta, inv_dx):
    got, cap = _cap_measurements(theta, inv_dx)
    dx = 1.0 / inv_dx
    tol = 2.0 if inv_dx == 60 else 3.0
    assert got["contact_angle"] == pytest.approx(theta, abs=tol)
    assert got["drop_height"] == pytest.approx(cap["height"], abs=dx)
    assert got["base_width"] == pytest.approx(cap["base"], abs=dx)
    assert got["wetted_length"] == pytest.approx(cap["base"], abs=dx)  # the contact points' distance


@pytest.mark.slow
def test_contact_angle_error_shrinks_with_dx():
    err = {n: max(abs(_cap_measurements(t, n)[0]["contact_angle"] - t) for t in (60.0, 90.0, 120.0))
           for n in (30, 60)}
    assert err[60] < err[30]


@pytest.mark.slow
def test_contact_angle_simple_on_lattice_caps_has_the_right_side_of_90():
    # On a lattice the outermost x of two rows differ by whole dx: a crude estimate.
    assert _cap_measurements(60.0, 60)[0]["contact_angle_simple"] < 90.0
    assert _cap_measurements(120.0, 60)[0]["contact_angle_simple"] > 90.0
    assert _cap_measurements(90.0, 60)[0]["contact_angle_simple"] == pytest.approx(90.0, abs=1e-6)


@pytest.mark.parametrize("theta", [45.0, 60.0, 120.0])
def test_contact_angle_simple_on_sheared_rows(theta):
    """Shear the 1 x 0.5 block so that its sides make exactly θ with the wall."""
    s = sessile_drop(dx=1 / 20, box_width=2.0, box_height=1.0)
    x = np.asarray(s.state.position).copy()
    drop = (np.asarray(s.particles.phase) == 0) & ~np.asarray(s.particles.is_wall)
    c = x[drop, 0].mean()
    x[drop, 0] -= x[drop, 1] / math.tan(math.radians(theta)) * np.sign(x[drop, 0] - c)
    state = s.state.replace(position=jnp.asarray(x))
    assert _measure(s, state)["contact_angle_simple"] == pytest.approx(theta, abs=1e-6)


@pytest.mark.slow
def test_contact_angle_is_differentiable():
    scene, _ = _cap_scene(60.0, 1 / 30)
    grad = jax.grad(lambda x: drop_shape.contact_angle(scene.state.replace(position=x), scene))(scene.state.position)
    grad = np.asarray(grad)
    assert np.all(np.isfinite(grad)) and np.abs(grad).max() > 0
    assert np.all(grad[np.asarray(scene.particles.is_wall)] == 0)


def test_drop_shape_handles_a_drop_across_the_periodic_boundary():
    scene, cap = _cap_scene(90.0, 1 / 30)
    x = np.asarray(scene.state.position).copy()
    length = scene.model.domain.length[0]
    x[:, 0] = np.mod(x[:, 0] + 0.5 * length, length)  # the drop now straddles x = 0
    got = _measure(scene, scene.state.replace(position=jnp.asarray(x)))
    ref = _cap_measurements(90.0, 30)[0]
    for key in ("contact_angle", "drop_height", "base_width"):
        assert got[key] == pytest.approx(ref[key], abs=1e-9)


@pytest.mark.parametrize("theta", [30.0, 150.0])
def test_contact_angle_far_from_90(theta):
    scene, _ = _cap_scene(theta, 1 / 30, box_width=3.0, box_height=1.0)
    assert _measure(scene)["contact_angle"] == pytest.approx(theta, abs=2.0)


# ----------------------------------------------------------------------------- any wall orientation


@functools.lru_cache(maxsize=None)
def _tilted_drop():
    """A 60° cap (σ¹ʷ = 0.5, σ²ʷ = 1) on the floor of the channel and its measured shape."""
    scene = sessile_drop(start="cap", dx=1 / 20, sigma_1w=0.5, sigma_2w=1.0)
    return scene, _measure(scene)


@pytest.mark.parametrize("alpha", [pytest.param(15.0, marks=pytest.mark.slow), 30.0,
                                   pytest.param(45.0, marks=pytest.mark.slow), 180.0])
def test_shape_observables_do_not_depend_on_the_wall_orientation(alpha):
    scene, flat = _tilted_drop()
    assert flat["contact_angle"] == pytest.approx(60.0, abs=3.0)  # it is a 60° cap
    turned = _measure(rotated(scene, alpha))
    for key in ("contact_angle", "contact_angle_simple", "drop_height", "base_width", "wetted_length"):
        assert turned[key] == pytest.approx(flat[key], abs=1e-9), key


def test_the_drop_sits_on_the_plane_nearest_its_centroid():
    scene, flat = _tilted_drop()
    point, normal, tangent = (np.asarray(v) for v in drop_shape.wall_frame(scene.state, scene))
    np.testing.assert_array_equal(normal, [0.0, 1.0])  # the floor, not the lid
    np.testing.assert_array_equal(tangent, [1.0, 0.0])
    drop = (np.asarray(scene.particles.phase) == 0) & ~np.asarray(scene.particles.is_wall)
    centroid = np.asarray(scene.state.position)[drop].mean(0)
    np.testing.assert_allclose(point, [centroid[0], 0.0], atol=1e-12)  # the base point under the centroid
    # turned by 180° about the channel's middle, the drop hangs from the top plane (the old floor)
    hanging = rotated(scene, 180.0, centre=(1.0, 0.5))
    point, normal, _ = (np.asarray(v) for v in drop_shape.wall_frame(hanging.state, hanging))
    np.testing.assert_allclose(normal, [0.0, -1.0], atol=1e-15)
    np.testing.assert_allclose(point, [2.0 - centroid[0], 1.0], atol=1e-12)
    assert _measure(hanging)["drop_height"] == pytest.approx(flat["drop_height"], abs=1e-9)


def test_drop_shape_needs_walls():
    scene, _ = _tilted_drop()
    with pytest.raises(ValueError, match="has no walls"):
        drop_shape.drop_height(scene.state, scene.replace(walls=None))
