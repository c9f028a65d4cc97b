"""Drop-shape observables on walls of any shape (`sphjax.drop_shape`): synthetic lattice drops of
exact circular outline and known contact angle θ, no simulation.

The drop is the set of lattice points (spacing Δx = 1/60, axis-aligned) inside a circle of
radius R and centre C and on the fluid side of the wall; the ambient is a band of lattice points
round the circle, the wall lattice points within 3Δx of the surface. For a wall circle of radius
a about O (a fibre: fluid outside; a pipe: fluid inside) the construction follows from the
triangle O, C, x_c at a contact point x_c (|x_c − O| = a, |x_c − C| = R, |C − O| = D) and
cos θ = n_i·n_s (n_i out of the drop, n_s into the fluid):

    fibre, drop inside its circle      D² = a² + R² − 2aR cos θ,
    pipe,  drop inside its circle      D² = a² + R² + 2aR cos θ,
    pipe,  drop outside its circle     D² = a² + R² − 2aR cos θ   (a wetting meniscus),

the contact points at ±β about the direction O→C, cos β = (a² + D² − R²)/(2aD), the wetted
arc 2aβ (2a(π − β) for the meniscus, which wets the far side). On a plane: the centre at
height −R cos θ, contact points at ±R sin θ along it, wetted length 2R sin θ, height R(1 − cos θ).

A lattice-filled outline carries a discretisation error: the angle is asserted within 1°, the
contact points, the wetted length and the height within Δx (the top particle lies up to Δx
below the outline, + Δx/2). The length along the surface between the *measured* contact points
is asserted to 0.5 % (the polyline of projected chord points, `drop_shape.wetted_length`), the
contact points' distance from the surface to 1e-9.
"""
import dataclasses
import functools
import math

import jax
import numpy as np
import pytest

from sphjax import drop_shape
from sphjax.geometry import Disc, Plane, lattice
from sphjax.model import Domain
from sphjax.scenes.base import assemble, sigma_matrix

DX = 1 / 60
NAMES = ("contact_points", "contact_angles", "contact_angle", "wetted_length", "drop_height")


def _scene(solid, centre, radius, inside=True):
    """Drop = lattice points inside (``inside``) or outside the circle (centre, radius) on the
    fluid side of ``solid``; ambient = the other fluid points within 6Δx of the circle."""
    reach = radius + 8 * DX
    lo, hi = np.asarray(centre) - reach, np.asarray(centre) + reach
    x = lattice(tuple(lo), tuple(hi), DX)
    phi = np.asarray(solid.signed_distance(x))
    r = np.linalg.norm(x - np.asarray(centre), axis=1)
    in_circle = r < radius
    drop = (phi < 0) & (in_circle if inside else ~in_circle)
    if not inside:  # the meniscus: the liquid beyond the circle, as far as the box goes
        drop &= r < radius + 6 * DX
    ambient = (phi < 0) & ~drop & (np.abs(r - radius) < 6 * DX)
    wall = (phi >= 0) & (phi < 3 * DX) & (r < reach)
    keep = drop | ambient | wall
    x, drop, wall = x[keep], drop[keep], wall[keep]
    phase = np.where(wall, 2, np.where(drop, 0, 1))
    domain = Domain(tuple(lo - DX), tuple(hi + DX), (False, False))
    return assemble(name="synthetic", kwargs={}, position=x, phase=phase, is_wall=wall, domain=domain, dx=DX,
                    h_factor=1.3, rho0=[1.0, 1.0], eta=[0.1, 0.1], sigma=sigma_matrix(2, True, sigma_12=1.0),
                    gravity=(0.0, 0.0), length=radius, sound_speed=10.0, walls=solid)


def _measure(scene):
    out = jax.jit(lambda state: {n: getattr(drop_shape, n)(state, scene) for n in NAMES})(scene.state)
    return {k: np.asarray(v, dtype=float) for k, v in out.items()}


def _unit(degrees):
    a = math.radians(degrees)
    return np.array([math.cos(a), math.sin(a)])


# ----------------------------------------------------------------------------- constructions


@functools.lru_cache(maxsize=None)
def _inclined(alpha, theta):
    """A cap of radius 0.5 on the plane through (0.1, 0.2) with its normal at 90° + α."""
    n, t = _unit(90.0 + alpha), _unit(alpha)
    base, R, th = np.array([0.1, 0.2]), 0.5, math.radians(theta)
    solid = Plane(tuple(base), tuple(n))
    centre = base - R * math.cos(th) * n
    exact = {"points": [base - R * math.sin(th) * t, base + R * math.sin(th) * t],
             "wetted": 2 * R * math.sin(th), "height": R * (1 - math.cos(th))}
    return _scene(solid, centre, R), exact, solid


def _circle_wall(a, R, theta, concave, inside, direction):
    """A circle wall of radius a about O = (0.2, 0.1) and the drop circle of radius R."""
    origin, u = np.array([0.2, 0.1]), _unit(direction)
    c = math.cos(math.radians(theta))
    sign = 1.0 if concave and inside else -1.0  # the pipe with the drop inside: +; a fibre, a meniscus: −
    D = math.sqrt(a * a + R * R + sign * 2 * a * R * c)
    beta = math.acos((a * a + D * D - R * R) / (2 * a * D))
    wetted_half = beta if inside else math.pi - beta
    side = 0.0 if inside else 180.0  # the wetted arc's middle, seen from O, from the direction O→C
    points = [origin + a * _unit(direction + side - math.degrees(wetted_half)),
              origin + a * _unit(direction + side + math.degrees(wetted_half))]
    if concave:
        solid = ~Disc(tuple(origin), a)
        height = a - (D - R) if inside else a - (R - D)
    else:
        solid = Disc(tuple(origin), a)
        height = D + R - a
    exact = {"points": points, "wetted": 2 * a * wetted_half, "height": height}
    return solid, origin + D * u, exact


@functools.lru_cache(maxsize=None)
def _fibre(theta):
    solid, centre, exact = _circle_wall(0.5, 0.5, theta, concave=False, inside=True, direction=80.0)
    return _scene(solid, centre, 0.5), exact, solid


@functools.lru_cache(maxsize=None)
def _pipe(theta):
    solid, centre, exact = _circle_wall(1.0, 0.5, theta, concave=True, inside=True, direction=-100.0)
    return _scene(solid, centre, 0.5), exact, solid


@functools.lru_cache(maxsize=None)
def _meniscus():
    """A 60° wetting meniscus in a pipe of radius 1: the liquid lies outside its circle (R = 1.5,
    centre above the pipe's axis), so the interface normal out of the liquid points to the centre."""
    solid, centre, exact = _circle_wall(1.0, 1.5, 60.0, concave=True, inside=False, direction=80.0)
    return _scene(solid, centre, 1.5, inside=False), exact, solid


# ----------------------------------------------------------------------------- the checks


def _check(case, theta, exact_arc):
    scene, exact, solid = case
    got = _measure(scene)
    np.testing.assert_allclose(got["contact_angles"], [theta, theta], atol=1.0)
    assert got["contact_angle"] == pytest.approx(theta, abs=1.0)
    points = got["contact_points"]
    np.testing.assert_allclose(np.asarray(solid.signed_distance(points)), 0.0, atol=1e-9)  # on the surface
    error = min(max(np.linalg.norm(points[i] - exact["points"][j]) for i, j in ((0, k), (1, 1 - k))) for k in (0, 1))
    assert error < DX, (points, exact["points"])  # (in either order; the order: test below)
    assert got["wetted_length"] == pytest.approx(exact["wetted"], abs=DX)
    assert got["wetted_length"] == pytest.approx(exact_arc(points), rel=5e-3)  # along the surface
    assert got["drop_height"] == pytest.approx(exact["height"], abs=DX)


def _arc(origin, a, long_way=False):
    """Exact arc length between two points of a circle wall (the short way, or the long way)."""
    def length(points):
        u, v = (np.asarray(p) - origin for p in points)
        angle = math.acos(np.clip(np.dot(u, v) / (a * a), -1.0, 1.0))
        return a * (2 * math.pi - angle if long_way else angle)
    return length


@pytest.mark.parametrize("theta", [60.0, 120.0])
@pytest.mark.parametrize("alpha", [0.0, 15.0, 30.0, 45.0])
def test_drop_on_an_inclined_plane(alpha, theta):
    _check(_inclined(alpha, theta), theta, lambda p: float(np.linalg.norm(p[1] - p[0])))


@pytest.mark.parametrize("theta", [60.0, 120.0])
def test_drop_on_a_fibre(theta):
    _check(_fibre(theta), theta, _arc(np.array([0.2, 0.1]), 0.5))


@pytest.mark.parametrize("theta", [60.0, 120.0])
def test_drop_inside_a_pipe(theta):
    _check(_pipe(theta), theta, _arc(np.array([0.2, 0.1]), 1.0))


def test_meniscus_outside_its_circle():
    """The liquid lies outside its fitted circle: the side of the interface is read from the
    particles, and the wetted arc is the long way round (through the base point)."""
    _check(_meniscus(), 60.0, _arc(np.array([0.2, 0.1]), 1.0, long_way=True))


def test_contact_points_are_ordered_along_the_wall():
    scene, exact, _ = _inclined(30.0, 60.0)
    _, _, tangent = (np.asarray(v) for v in drop_shape.wall_frame(scene.state, scene))
    points = _measure(scene)["contact_points"]
    assert np.dot(points[1] - points[0], tangent) > 0


@pytest.mark.slow
@pytest.mark.validation
def test_contact_angles_are_differentiable_on_a_fibre():
    scene, _, _ = _fibre(60.0)

    def angle(x):
        return drop_shape.contact_angle(scene.state.replace(position=x), scene)

    grad = np.asarray(jax.grad(angle)(scene.state.position))
    assert np.all(np.isfinite(grad)) and np.abs(grad).max() > 0
    assert np.all(grad[np.asarray(scene.particles.is_wall)] == 0)
    # against a central difference along the gradient (the fit is smooth in the positions)
    x0 = scene.state.position
    step = 1e-7 * grad / np.linalg.norm(grad)
    slope = (float(angle(x0 + step)) - float(angle(x0 - step))) / (2e-7)
    assert slope == pytest.approx(np.linalg.norm(grad), rel=1e-4)


def test_fibre_in_a_periodic_box():
    """A fibre in a doubly periodic box, the drop's centroid in the upper half of both axes: the
    centroid stays in the box's own image, so the same values as in the open box (to 1e-6: the
    circular mean differs a little from the plain one, which moves the base point that splits
    the wetted arc's polyline)."""
    scene, _, _ = _fibre(60.0)
    periodic = Domain((-0.6, -0.5), (0.95, 1.25), (True, True))
    x = np.asarray(scene.state.position)
    assert np.all(x > periodic.lo) and np.all(x < periodic.hi)
    got = _measure(scene.replace(model=dataclasses.replace(scene.model, domain=periodic)))
    for key, value in _measure(scene).items():
        np.testing.assert_allclose(got[key], value, rtol=0, atol=1e-6, err_msg=key)
