"""Young–Laplace shape fit (2-D ADSA) on lattice drops cut from the exact outline."""
import functools

import jax.numpy as jnp
import numpy as np
import pytest

from rotated_scene import rotated
from sphjax import cli, drop_shape, shape_fit, theory
from sphjax.scenes.wetting import spreading_drop
from sphjax.engine import Result


@functools.lru_cache(maxsize=None)
def _lattice_drop(eotvos, theta, inv_dx):
    """The spreading-drop channel with the lattice points inside the exact outline as the drop."""
    base = spreading_drop(eotvos=eotvos, dx=1.0 / inv_dx)
    x_half, y_half = theory.sessile_drop_2d_profile(eotvos, theta, n=4000)
    x = np.asarray(base.state.position)
    wall = np.asarray(base.particles.is_wall)
    # the outline is a graph x(y) on either side of the equator: inside = between its two branches
    top = int(np.argmax(x_half))
    below = np.interp(x[:, 1], y_half[top:][::-1], x_half[top:][::-1], left=np.nan, right=np.nan)
    above = np.interp(x[:, 1], y_half[:top + 1][::-1], x_half[:top + 1][::-1], left=np.nan, right=np.nan)
    half = np.where(x[:, 1] < y_half[top], below, above)
    inside = np.abs(x[:, 0] - base.info["centre_x"]) < np.nan_to_num(half, nan=-1.0)
    phase = np.where(wall, 2, np.where(inside, 0, 1))
    return base.replace(particles=base.particles.replace(phase=jnp.asarray(phase)))


@pytest.mark.parametrize("theta", [pytest.param(60.0, marks=pytest.mark.slow), 90.0,
                                   pytest.param(120.0, marks=pytest.mark.slow)])
@pytest.mark.parametrize("eotvos, tol", [(1.0, 1.0), (10.0, 3.0)])
def test_fit_recovers_the_angle_of_a_lattice_drop_under_gravity(eotvos, tol, theta):
    scene = _lattice_drop(eotvos, theta, 20)
    fit = shape_fit.young_laplace_angle(scene.state, scene)
    assert fit["angle"] == pytest.approx(theta, abs=tol)
    assert fit["rms_distance"] < 0.5  # the lattice staircase: ~dx/4 from the outline
    assert fit["height"] == pytest.approx(float(drop_shape.drop_height(scene.state, scene)), abs=scene.model.dx)


def test_fit_sees_what_the_circle_fit_misses():
    # At Eo = 10 the 90° drop is a puddle: a circle through its outline meets the wall at ~20°.
    scene = _lattice_drop(10.0, 90.0, 20)
    assert float(drop_shape.contact_angle(scene.state, scene)) < 30.0
    assert shape_fit.young_laplace_angle(scene.state, scene)["angle"] == pytest.approx(90.0, abs=3.0)


@pytest.mark.parametrize("alpha", [30.0, pytest.param(45.0, marks=pytest.mark.slow)])
def test_fit_does_not_depend_on_the_wall_orientation(alpha):
    scene = _lattice_drop(10.0, 90.0, 20)
    flat = shape_fit.young_laplace_angle(scene.state, scene)
    turned = rotated(scene, alpha)
    assert shape_fit.eotvos_number(turned) == pytest.approx(flat["eotvos"], rel=1e-12)
    fit = shape_fit.young_laplace_angle(turned.state, turned)
    assert fit["angle"] == pytest.approx(flat["angle"], abs=1e-6)
    assert fit["rms_distance"] == pytest.approx(flat["rms_distance"], rel=1e-6)


def test_fit_input_validation():
    scene = _lattice_drop(1.0, 90.0, 20)
    with pytest.raises(ValueError, match="eotvos"):
        shape_fit.young_laplace_angle(scene.state, scene, eotvos=0.0)
    with pytest.raises(ValueError, match="bounds"):
        shape_fit.young_laplace_angle(scene.state, scene, bounds=(100.0, 90.0))


def test_cli_summary_of_a_drop_under_gravity_reports_the_outline_fit():
    scene = _lattice_drop(10.0, 90.0, 20)
    lines = cli.drop_on_wall_summary(Result(scene.state, {}, scene, {}))
    angle = float(lines[0].split("measured")[1].split("°")[0])
    assert angle == pytest.approx(90.0, abs=3.0) and "outline fit" in lines[0]
