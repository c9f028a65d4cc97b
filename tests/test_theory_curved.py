"""Tests of `theory.drop_on_circle`, the 2-D drop on a fibre or inside a pipe (no gravity)."""
import math

import numpy as np
import pytest

from sphjax import theory

ANGLES = (30.0, 60.0, 90.0, 120.0, 150.0)
CASES = [(theta, radius, concave) for theta in ANGLES for radius in (0.5, 1.0, 3.0) for concave in (False, True)]


def _normals(drop, radius):
    """(n_i, n_s) at the contact point: the interface normal out of the drop and the wall normal into the fluid."""
    p, c = np.array(drop["contact_point"]), np.array(drop["centre"])
    n_s = (-1.0 if drop["concave"] else 1.0) * p / radius
    n_i = np.sign(drop["laplace"]) * (p - c) / drop["R"]  # κ > 0: the drop is inside the arc's circle
    return n_i, n_s


def _in_drop(points, drop, radius):
    """The drop region: on the fluid side of the wall circle and inside (κ > 0) or outside (κ < 0) the arc's circle."""
    r_wall = np.linalg.norm(points, axis=-1)
    r_arc = np.linalg.norm(points - np.array(drop["centre"]), axis=-1)
    fluid = r_wall < radius if drop["concave"] else r_wall > radius
    return fluid & ((r_arc < drop["R"]) if drop["laplace"] > 0 else (r_arc > drop["R"]))


@pytest.mark.parametrize("theta, radius, concave", CASES)
def test_contact_point_lies_on_both_circles_at_the_contact_angle(theta, radius, concave):
    drop = theory.drop_on_circle(0.5 if not concave else min(0.5, 0.6 * math.pi * radius**2), theta, radius, concave)
    p, c = np.array(drop["contact_point"]), np.array(drop["centre"])
    assert np.linalg.norm(p) == pytest.approx(radius, rel=1e-12)
    assert np.linalg.norm(p - c) == pytest.approx(drop["R"], rel=1e-10)
    n_i, n_s = _normals(drop, radius)
    assert math.degrees(math.acos(np.clip(n_i @ n_s, -1, 1))) == pytest.approx(theta, abs=1e-8)
    assert drop["wetted_length"] == pytest.approx(2.0 * radius * math.radians(drop["half_angle"]), rel=1e-14)
    assert drop["laplace"] * drop["R"] == pytest.approx(math.copysign(1.0, drop["laplace"]), rel=1e-14)
    gamma = math.radians(drop["arc_half_angle"])
    assert gamma == pytest.approx(math.radians(theta) + (-1 if concave else 1) * math.radians(drop["half_angle"]))
    assert drop["R"] * abs(math.sin(gamma)) == pytest.approx(p[0], rel=1e-12)


@pytest.mark.parametrize("theta, radius, concave", [(t, r, c) for t in ANGLES for r in (0.5, 1.0) for c in (False, True)])
def test_area_by_counting_lattice_points(theta, radius, concave):
    area = 0.5 if not concave else min(0.5, 0.6 * math.pi * radius**2)
    drop = theory.drop_on_circle(area, theta, radius, concave)
    h = 2e-3
    top = radius + drop["height"] if not concave else radius
    lo = -max(radius, drop["R"]) - h if not concave else -radius
    side = np.arange(lo, top + h, h) + h / 2
    x, y = np.meshgrid(side, side, indexing="ij")
    counted = _in_drop(np.stack([x.ravel(), y.ravel()], -1), drop, radius).sum() * h * h
    assert counted == pytest.approx(area, rel=2e-3)


@pytest.mark.parametrize("concave", [False, True])
@pytest.mark.parametrize("theta", ANGLES)
def test_flat_wall_limit_is_the_circular_cap(theta, concave):
    cap = theory.circular_cap(0.5, theta)
    drop = theory.drop_on_circle(0.5, theta, 1e6, concave)
    assert drop["R"] == pytest.approx(cap["R"], rel=1e-5)
    assert drop["laplace"] == pytest.approx(cap["laplace"], rel=1e-5)
    assert drop["height"] == pytest.approx(cap["height"], rel=1e-5)
    assert drop["wetted_length"] == pytest.approx(cap["base"], rel=1e-5)
    assert drop["centre"][1] - 1e6 == pytest.approx(cap["centre_height"] * (-1 if concave else 1), abs=1e-4)


@pytest.mark.parametrize("radius, concave", [(0.5, False), (1.0, False), (0.5, True), (1.0, True), (2.0, True)])
def test_ninety_degrees_makes_orthogonal_circles(radius, concave):
    drop = theory.drop_on_circle(0.5, 90.0, radius, concave)
    assert drop["centre_distance"] ** 2 == pytest.approx(drop["R"] ** 2 + radius**2, rel=1e-12)


@pytest.mark.parametrize("theta", ANGLES)
@pytest.mark.parametrize("fraction", [0.2, 0.45, 0.8])  # 0.5 at 90° is the flat interface (R = ∞)
def test_pipe_drop_and_its_ambient_bubble_share_one_arc(theta, fraction):
    """In a pipe, the ambient is itself a drop of area π R_c² − A at 180° − θ, on the opposite wetted arc."""
    radius = 0.7
    area = fraction * math.pi * radius**2
    drop = theory.drop_on_circle(area, theta, radius, concave=True)
    bubble = theory.drop_on_circle(math.pi * radius**2 - area, 180.0 - theta, radius, concave=True)
    assert bubble["R"] == pytest.approx(drop["R"], rel=1e-9)
    assert bubble["laplace"] == pytest.approx(-drop["laplace"], rel=1e-9)
    assert bubble["half_angle"] == pytest.approx(180.0 - drop["half_angle"], rel=1e-9)
    assert drop["wetted_length"] + bubble["wetted_length"] == pytest.approx(2 * math.pi * radius, rel=1e-12)
    assert bubble["centre"][1] == pytest.approx(-drop["centre"][1], rel=1e-9, abs=1e-12)  # mirrored frame
    assert drop["height"] + bubble["height"] == pytest.approx(2 * radius, rel=1e-12)


@pytest.mark.parametrize("theta", ANGLES)
@pytest.mark.parametrize("radius", [0.3, 1.0, 4.0])
def test_fibre_drop_seen_from_its_arc_is_a_pipe_drop(theta, radius):
    """The fibre drop's lens C \\ O: inside the arc's circle C (a pipe of radius R) the solid's part C ∩ O is
    a drop of area π R² − A at 180° − θ whose interface is the fibre's circle."""
    fibre = theory.drop_on_circle(0.5, theta, radius)
    lens = theory.drop_on_circle(math.pi * fibre["R"] ** 2 - 0.5, 180.0 - theta, fibre["R"], concave=True)
    assert lens["R"] == pytest.approx(radius, rel=1e-9)
    assert lens["centre_distance"] == pytest.approx(fibre["centre_distance"], rel=1e-9)
    assert np.linalg.norm(lens["contact_point"]) == pytest.approx(fibre["R"], rel=1e-12)
    assert lens["contact_point"][0] == pytest.approx(fibre["contact_point"][0], rel=1e-9)  # the same chord


def test_drop_spreads_more_on_a_fibre_and_less_in_a_pipe_at_ninety_degrees():
    """Against the flat cap, at 90° the arc's circle stays orthogonal to the wall: a fibre curves away under the
    drop (more wetted length for the area), a pipe curves around it."""
    flat = theory.circular_cap(0.5, 90.0)["base"]
    assert theory.drop_on_circle(0.5, 90.0, 1.0)["wetted_length"] < flat
    assert theory.drop_on_circle(0.5, 90.0, 1.0, True)["wetted_length"] > flat


def test_input_validation():
    with pytest.raises(ValueError, match="area"):
        theory.drop_on_circle(0.0, 60.0, 1.0)
    with pytest.raises(ValueError, match="theta_deg"):
        theory.drop_on_circle(0.5, 180.0, 1.0)
    with pytest.raises(ValueError, match="wall_radius"):
        theory.drop_on_circle(0.5, 60.0, -1.0)
    with pytest.raises(ValueError, match="area must be < pi wall_radius"):
        theory.drop_on_circle(0.8, 60.0, 0.5, concave=True)
    with pytest.raises(ValueError, match="concave"):
        theory.drop_on_circle(0.5, 60.0, 0.5, concave="yes")


def test_segment_area_series_joins_the_closed_form():
    """The lens area's g(γ) = (γ − sin γ cos γ)/sin² γ switches to its Taylor series below |γ| = 0.01."""
    switch = 1e-2
    for gamma in (switch, -switch):
        below, above = theory._segment_ratio(gamma * (1 - 1e-12)), theory._segment_ratio(gamma * (1 + 1e-12))
        assert below == pytest.approx(above, rel=1e-10)
    assert theory._segment_ratio(math.pi / 2) == pytest.approx(math.pi / 2, rel=1e-15)
    assert theory._segment_ratio(1e-8) == pytest.approx(2e-8 / 3, rel=1e-14)
