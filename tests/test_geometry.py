"""Walls as geometry (`sphjax.geometry`): signed distance, normal and mirror point of planes and of
their union, the JSON round trip a result file uses, and agreement with the channel's wall
mirror offsets (`Particles.wall_mirror`). No simulation."""
import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from sphjax.geometry import Plane, Walls
from sphjax.scenes.channel import walled_channel


def _tilted(alpha=30.0, point=(0.2, -0.1)):
    a = math.radians(alpha)
    return Plane(point, (2 * math.cos(a), 2 * math.sin(a)))  # not unit length: Plane normalises it


def test_plane_signed_distance_normal_and_mirror():
    plane = _tilted()
    n = np.asarray(plane.normal)
    assert np.linalg.norm(n) == pytest.approx(1.0, abs=1e-15)
    walls = Walls((plane,))
    x = jnp.asarray([np.asarray(plane.point) - 0.3 * n, np.asarray(plane.point) + 0.2 * n])
    np.testing.assert_allclose(walls.signed_distance(x), [0.3, -0.2], atol=1e-15)  # > 0 in the solid
    np.testing.assert_allclose(walls.normal(x), [n, n], atol=1e-15)
    mirror = np.asarray(walls.mirror(x))
    np.testing.assert_allclose(mirror[0], np.asarray(plane.point) + 0.3 * n, atol=1e-15)
    np.testing.assert_allclose(mirror[1], np.asarray(plane.point) - 0.2 * n, atol=1e-15)
    grad = jax.grad(lambda p: walls.signed_distance(p))(x[0])
    np.testing.assert_allclose(grad, -n, atol=1e-15)  # n = −∇φ


def test_union_takes_the_nearest_solid():
    floor, lid = Plane((0.0, 0.0), (0.0, 1.0)), Plane((0.0, 1.0), (0.0, -1.0))
    walls = Walls((floor, lid))
    x = jnp.asarray([[0.3, 0.2], [0.3, 0.9], [0.3, -0.1], [0.3, 1.05]])
    np.testing.assert_allclose(walls.signed_distance(x), [-0.2, -0.1, 0.1, 0.05], atol=1e-15)
    np.testing.assert_array_equal(walls.nearest(x), [0, 1, 0, 1])
    np.testing.assert_allclose(walls.mirror(x)[2:], [[0.3, 0.1], [0.3, 0.95]], atol=1e-15)


@pytest.mark.parametrize("lattice_name", ["square", "hexagonal"])
def test_channel_mirror_offsets_are_the_walls_mirror_points(lattice_name):
    channel = walled_channel(1.0, 0.5, 1 / 20, 1.0, lattice_name)
    x = jnp.asarray(channel.walls)
    np.testing.assert_allclose(channel.surfaces.mirror(x) - x, channel.wall_mirror, atol=1e-12)
    assert np.all(np.asarray(channel.surfaces.signed_distance(x)) > 0)
    assert np.all(np.asarray(channel.surfaces.signed_distance(jnp.asarray(channel.fluid))) < 0)


def test_walls_round_trip_through_json_and_are_static():
    walls = Walls((_tilted(), Plane((0.0, 1.0), (0.0, -1.0))))
    back = Walls.from_dict(json.loads(json.dumps(walls.as_dict())))
    assert back == walls and hash(back) == hash(walls)
    f = jax.jit(lambda x, w: w.signed_distance(x), static_argnums=1)
    np.testing.assert_allclose(f(jnp.zeros((1, 2)), back), f(jnp.zeros((1, 2)), walls))


def test_stored_planes_read_back_bit_for_bit():
    """A normal normalised once is kept as it is (normalising it again changes its last bits for
    about a third of all directions, and the mirror points and a resumed run with them)."""
    normals = np.random.default_rng(0).normal(size=(200, 2))  # of any length: normalised once by Plane
    walls = Walls(tuple(Plane((0.1, 0.2), tuple(v)) for v in normals))
    assert Walls.from_dict(json.loads(json.dumps(walls.as_dict()))).planes == walls.planes


def test_invalid_geometry_is_refused():
    with pytest.raises(ValueError, match="normal must have 2 components"):
        Plane((0.0, 0.0), (1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="finite and nonzero"):
        Plane((0.0, 0.0), (0.0, 0.0))
    with pytest.raises(ValueError, match="at least one geometry.Plane"):
        Walls(())
    with pytest.raises(ValueError, match="same dimension"):
        Walls((Plane((0.0, 0.0), (0.0, 1.0)), Plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))))
