"""Walls as geometry (`sphjax.geometry`) against closed forms: signed distance, normal, mirror and
nearest surface point of a tilted plane, a disc (convex, a fibre), a pipe (concave: ~Disc and
Box − Disc), a box (faces, edges, corners, inside and outside) and their unions, intersections
and differences; the JSON round trip a result file uses (the former {"planes": [...]} too);
`jit` with a shape as a static argument; the channel walls' mirror images. No simulation."""
import dataclasses
import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from sphjax.geometry import (Box, Complement, Difference, Disc, Intersection, Plane, Shape, Union, components,
                             from_dict, lattice)


def _tilted(alpha=30.0, point=(0.2, -0.1)):
    a = math.radians(alpha)
    return Plane(point, (2 * math.cos(a), 2 * math.sin(a)))  # not unit length: Plane normalises it


def _polar(centre, r, angle):
    return np.stack([centre[0] + r * np.cos(angle), centre[1] + r * np.sin(angle)], axis=-1)


@dataclasses.dataclass(frozen=True)
class _Ellipse(Shape):
    """A shape of its own: only its signed distance (an approximation, exact on the axes)."""

    a: float
    b: float

    @property
    def dim(self):
        return 2

    def signed_distance(self, x):
        return 1.0 - jnp.sqrt((x[..., 0] / self.a) ** 2 + (x[..., 1] / self.b) ** 2)

    def as_dict(self):
        return {"type": "ellipse"}


def test_tilted_plane_distance_normal_mirror_and_projection():
    plane = _tilted()
    n, p = np.asarray(plane.normal), np.asarray(plane.point)
    assert np.linalg.norm(n) == pytest.approx(1.0, abs=1e-15)
    t = np.array([-n[1], n[0]])  # along the plane
    x = jnp.asarray([p - 0.3 * n + 0.7 * t, p + 0.2 * n - 0.4 * t])
    np.testing.assert_allclose(plane.signed_distance(x), [0.3, -0.2], atol=1e-15)  # > 0 in the solid
    np.testing.assert_allclose(plane.normal(x), [n, n], atol=1e-15)
    np.testing.assert_allclose(Shape.normal(plane, x), [n, n], atol=1e-15)  # −∇φ by autodiff: the same
    np.testing.assert_allclose(plane.mirror(x), [p + 0.3 * n + 0.7 * t, p - 0.2 * n - 0.4 * t], atol=1e-15)
    np.testing.assert_allclose(plane.project(x), [p + 0.7 * t, p - 0.4 * t], atol=1e-15)


@pytest.mark.parametrize("shape, convex", [(Disc((0.3, -0.2), 0.5), True), (~Disc((0.3, -0.2), 0.5), False),
                                           (Box((-2.0, -2.0), (2.0, 2.0)) - Disc((0.3, -0.2), 0.5), False)])
def test_disc_and_pipe_against_the_circle(shape, convex):
    """Fibre (solid disc, fluid outside) and pipe (fluid inside the circle r < R): φ = ±(R − r),
    the normal radial into the fluid, the mirror of radius r at 2R − r, the projection on r = R."""
    c, R = np.array([0.3, -0.2]), 0.5
    angle = np.linspace(0.0, 2 * np.pi, 13)
    r = np.array([0.2, 0.45, 0.5, 0.55, 0.9])[:, None] * np.ones_like(angle)
    x = jnp.asarray(_polar(c, r, angle))
    radial = np.stack([np.cos(angle), np.sin(angle)], axis=-1) * np.ones_like(r)[..., None]
    sign = 1.0 if convex else -1.0
    np.testing.assert_allclose(shape.signed_distance(x), sign * (R - r), atol=1e-14)
    np.testing.assert_allclose(shape.normal(x), sign * radial, atol=1e-14)
    np.testing.assert_allclose(Shape.normal(shape, x), sign * radial, atol=1e-12)  # autodiff agrees
    np.testing.assert_allclose(shape.mirror(x), _polar(c, 2 * R - r, angle), atol=1e-14)
    np.testing.assert_allclose(shape.project(x), _polar(c, R * np.ones_like(r), angle), atol=1e-14)


def test_ball_in_three_dimensions():
    ball = Disc((0.0, 0.0, 1.0), 2.0)
    x = jnp.asarray([[0.0, 3.0, 1.0], [1.0, 1.0, 2.0]])
    np.testing.assert_allclose(ball.signed_distance(x), [-1.0, 2.0 - math.sqrt(3.0)], atol=1e-15)
    np.testing.assert_allclose(ball.normal(x), [[0, 1, 0], np.ones(3) / math.sqrt(3.0)], atol=1e-15)


def test_box_faces_edges_and_corners():
    box = Box((0.0, 0.0), (2.0, 1.0))
    x = jnp.asarray([[0.5, 0.2],   # inside, nearest the floor face
                     [1.9, 0.5],   # inside, nearest the right face
                     [1.0, -0.3],  # outside, below a face
                     [2.3, 1.4],   # outside, beyond the corner (2, 1)
                     [-0.3, -0.4],  # outside, beyond the corner (0, 0)
                     [2.0, 0.5]])  # on the surface
    np.testing.assert_allclose(box.signed_distance(x), [0.2, 0.1, -0.3, -0.5, -0.5, 0.0], atol=1e-15)
    np.testing.assert_allclose(box.normal(x), [[0, -1], [1, 0], [0, -1], [0.6, 0.8], [-0.6, -0.8], [1, 0]], atol=1e-15)
    np.testing.assert_allclose(box.project(x)[3:5], [[2.0, 1.0], [0.0, 0.0]], atol=1e-15)
    cube = Box((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))  # 3-D: beyond an edge and a corner
    y = jnp.asarray([[0.5, 1.3, 1.4], [1.2, 1.2, -0.1], [0.5, 0.5, 0.9]])
    np.testing.assert_allclose(cube.signed_distance(y), [-0.5, -math.sqrt(0.09), 0.1], atol=1e-15)
    np.testing.assert_allclose(cube.normal(y), [[0, 0.6, 0.8], np.array([0.2, 0.2, -0.1]) / 0.3, [0, 0, 1]],
                               atol=1e-15)


def test_channel_union_takes_the_nearest_solid():
    floor, lid = Plane((0.0, 0.0), (0.0, 1.0)), Plane((0.0, 1.0), (0.0, -1.0))
    walls = floor | lid
    assert isinstance(walls, Union) and components(walls) == (floor, lid) and components(floor) == (floor,)
    assert components(walls | Disc((0.5, 0.5), 0.1))[:2] == (floor, lid)  # a | b | c is flat
    x = jnp.asarray([[0.3, 0.2], [0.3, 0.9], [0.3, -0.1], [0.3, 1.05]])
    np.testing.assert_allclose(walls.signed_distance(x), [-0.2, -0.1, 0.1, 0.05], atol=1e-15)
    np.testing.assert_allclose(walls.normal(x), [[0, 1], [0, -1], [0, 1], [0, -1]], atol=1e-15)
    np.testing.assert_allclose(walls.mirror(x)[2:], [[0.3, 0.1], [0.3, 0.95]], atol=1e-15)


def test_intersection_difference_and_complement():
    """A wedge (two planes' intersection), a plate with a round notch (a difference) and a
    complement, against their closed forms."""
    wedge = Plane((0.0, 0.0), (0.0, 1.0)) & Plane((0.0, 0.0), (-1.0, 0.0))  # the quadrant x > 0, y < 0
    x = jnp.asarray([[0.5, -0.2], [0.1, -0.7], [-0.3, -0.5]])
    np.testing.assert_allclose(wedge.signed_distance(x), [0.2, 0.1, -0.3], atol=1e-15)
    np.testing.assert_allclose(wedge.normal(x), [[0, 1], [-1, 0], [-1, 0]], atol=1e-15)
    notched = Plane((0.0, 0.0), (0.0, 1.0)) - Disc((0.0, 0.0), 0.3)  # floor with a half-disc hollow
    y = jnp.asarray([[0.0, -0.1], [2.0, -0.1], [0.0, -0.5], [0.2, 0.0]])
    np.testing.assert_allclose(notched.signed_distance(y), [-0.2, 0.1, 0.2, -0.1], atol=1e-15)
    np.testing.assert_allclose(notched.normal(y), [[0, 1], [0, 1], [0, 1], [-1, 0]], atol=1e-15)  # −n_hole in it
    solid = ~Plane((0.0, 0.0), (0.0, 1.0))
    np.testing.assert_allclose(solid.signed_distance(y), [-0.1, -0.1, -0.5, 0.0], atol=1e-15)
    np.testing.assert_allclose(solid.normal(y), np.tile([0.0, -1.0], (4, 1)), atol=1e-15)
    assert isinstance(wedge, Intersection) and isinstance(notched, Difference) and isinstance(solid, Complement)


def test_a_shape_of_its_own_needs_only_its_distance():
    ellipse = _Ellipse(2.0, 1.0)  # on the axes ∇φ ∥ the axis
    x = jnp.asarray([[3.0, 0.0], [0.0, -0.5]])
    np.testing.assert_allclose(ellipse.normal(x), [[1, 0], [0, -1]], atol=1e-15)
    np.testing.assert_allclose((ellipse | Plane((0.0, -5.0), (0.0, 1.0))).normal(x), [[1, 0], [0, -1]], atol=1e-15)


ALL_SHAPES = [_tilted(), Disc((0.1, 0.2), 0.3), Box((0.0, -1.0), (1.0, 1.0)), ~Disc((0.0, 0.0), 0.5),
              Box((-1.0, -1.0), (1.0, 1.0)) - Disc((0.1, 0.0), 0.5), _tilted() | Plane((0.0, 1.0), (0.0, -1.0)),
              Plane((0.0, 0.0), (0.0, 1.0)) & Disc((0.0, 0.0), 1.0)]


@pytest.mark.parametrize("shape", ALL_SHAPES, ids=lambda s: type(s).__name__)
def test_round_trip_through_json_and_static_jit(shape):
    back = from_dict(json.loads(json.dumps(shape.as_dict())))
    assert back == shape and hash(back) == hash(shape)
    x = jnp.asarray(np.random.default_rng(1).uniform(-1.5, 1.5, size=(50, 2)))
    f = jax.jit(lambda x, s: (s.signed_distance(x), s.normal(x), s.mirror(x)), static_argnums=1)
    for a, b in zip(f(x, back), (shape.signed_distance(x), shape.normal(x), shape.mirror(x))):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-14)  # compiled: rounding may differ
    x32 = x.astype(jnp.float32)
    assert {shape.signed_distance(x32).dtype, shape.normal(x32).dtype, shape.mirror(x32).dtype} == {np.dtype(np.float32)}


def test_former_planes_format_reads_as_a_union_bit_for_bit():
    """A normal normalised once is kept as it is (normalising it again changes its last bits for
    about a third of all directions, and the mirror points and a resumed run with them)."""
    normals = np.random.default_rng(0).normal(size=(200, 2))  # of any length: normalised once by Plane
    planes = tuple(Plane((0.1, 0.2), tuple(v)) for v in normals)
    old = json.loads(json.dumps({"planes": [{"point": list(p.point), "normal": list(p.normal)} for p in planes]}))
    assert from_dict(old) == Union(planes) and components(from_dict(old)) == planes
    assert from_dict(json.loads(json.dumps(Union(planes).as_dict()))).shapes == planes


def test_channel_walls_mirror_onto_the_fluid_lattice():
    """The mirror image of each wall row of the channel (floor and lid) is a fluid row: on the
    square lattice 2 φ n maps the cell centres below y = 0 and above y = H onto those inside."""
    dx, width, height = 1 / 20, 1.0, 0.5
    walls = Plane((0.0, 0.0), (0.0, 1.0)) | Plane((0.0, height), (0.0, -1.0))
    fluid = lattice((0.0, 0.0), (width, height), dx)
    x = np.concatenate([lattice((0.0, -3 * dx), (width, 0.0), dx), lattice((0.0, height), (width, height + 3 * dx), dx)])
    image = np.asarray(walls.mirror(jnp.asarray(x)))
    assert np.all(np.asarray(walls.signed_distance(jnp.asarray(x))) > 0)
    assert np.all(np.asarray(walls.signed_distance(jnp.asarray(fluid))) < 0)
    nearest = np.min(np.linalg.norm(image[:, None, :] - fluid[None, :, :], axis=-1), axis=1)
    assert nearest.max() < 1e-12


def test_lattice_is_cell_centres_in_index_order():
    points = lattice((0.0, -1.0), (0.5, 0.0), 0.25)
    np.testing.assert_allclose(points, [[0.125, -0.875], [0.125, -0.625], [0.125, -0.375], [0.125, -0.125],
                                        [0.375, -0.875], [0.375, -0.625], [0.375, -0.375], [0.375, -0.125]])


def test_invalid_geometry_is_refused():
    with pytest.raises(ValueError, match="normal must have 2 components"):
        Plane((0.0, 0.0), (1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="finite and nonzero"):
        Plane((0.0, 0.0), (0.0, 0.0))
    with pytest.raises(ValueError, match="radius must be finite and > 0"):
        Disc((0.0, 0.0), 0.0)
    with pytest.raises(ValueError, match="lo < hi on every axis"):
        Box((0.0, 1.0), (1.0, 1.0))
    with pytest.raises(ValueError, match="at least one geometry.Shape"):
        Union(())
    with pytest.raises(ValueError, match="same dimension"):
        Plane((0.0, 0.0), (0.0, 1.0)) | Plane((0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
    with pytest.raises(ValueError, match="unknown shape type 'Torus'"):
        from_dict({"type": "Torus"})
