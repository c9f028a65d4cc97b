"""The drop on an inclined wall (`scenes.inclined`) and on a fibre or in a pipe (`scenes.cylinder`):
the builders' particles against `theory.circular_cap` / `theory.drop_on_circle`, and one short,
coarse run on a wall at 30° (marked slow)."""
import math

import numpy as np
import pytest

import sphjax
from sphjax import theory
from sphjax.scenes.cylinder import drop_on_cylinder
from sphjax.scenes.inclined import inclined_drop
from sphjax.scenes.wetting import sessile_drop

ANGLE_TENSIONS = {60.0: (0.5, 1.0), 90.0: (0.0, 0.0), 120.0: (1.0, 0.5)}  # θ_Y: (σ¹ʷ, σ²ʷ), σ¹² = 1


def _parts(scene):
    x = np.asarray(scene.state.position)
    wall = np.asarray(scene.particles.is_wall)
    drop = (np.asarray(scene.particles.phase) == 0) & ~wall
    return x, wall, drop


def _direction(deg):
    a = math.radians(deg)
    return np.array([math.cos(a), math.sin(a)]), np.array([-math.sin(a), math.cos(a)])


# ----------------------------------------------------------------------------- inclined wall


@pytest.mark.parametrize("incline, start", [(0.0, "rectangle"), (15.0, "cap"), (30.0, "rectangle"), (30.0, "cap"),
                                            (45.0, "cap"), (90.0, "rectangle")])
def test_inclined_drop_stands_on_the_rotated_wall(incline, start):
    s1w, s2w = ANGLE_TENSIONS[60.0]
    scene = inclined_drop(incline=incline, start=start, sigma_1w=s1w, sigma_2w=s2w, dx=1 / 20)
    x, wall, drop = _parts(scene)
    dx = 1 / 20
    tangent, normal = _direction(incline)  # written out here, not read from the scene
    rel = x - np.asarray(scene.info["foot"])
    s, z = rel @ tangent, rel @ normal
    # no fluid in the solid, every wall particle inside it
    assert np.all(np.asarray(scene.walls.signed_distance(x[~wall])) < 0)
    assert np.all(np.asarray(scene.walls.signed_distance(x[wall])) > 0)
    # the drop stands on the plane: above it, touching it, centred on the foot
    assert z[drop].min() > 0 and z[drop].min() < dx
    assert abs(s[drop].mean()) < dx
    if start == "rectangle":
        shape_area, perimeter = 0.5, 3.0
        assert np.all(np.abs(s[drop]) < 0.5) and z[drop].max() < 0.5
    else:
        cap = theory.circular_cap(0.5, 60.0)
        shape_area, perimeter = 0.5, cap["base"] + 2 * math.radians(60.0) * cap["R"]
        assert z[drop].max() == pytest.approx(cap["height"], abs=dx)
        assert cap["base"] - 3 * dx < np.ptp(s[drop]) < cap["base"]
    assert scene.info["area"] == pytest.approx(drop.sum() * dx**2)
    assert abs(scene.info["area"] - shape_area) < perimeter * dx
    assert scene.info["theory"] == pytest.approx(theory.circular_cap(scene.info["area"], 60.0), rel=1e-12)
    assert scene.info["young_angle"] == pytest.approx(60.0)
    assert scene.observables == ("contact_angle", "contact_angles", "drop_height", "wetted_length")
    assert scene.model.domain.periodic == (False, False) and scene.model.gravity is False


def test_inclined_drop_at_zero_is_the_sessile_drop_block():
    """At α = 0 the rectangle is the sessile drop's 30 × 15 block, in the same place relative to its foot."""
    incl, flat = inclined_drop(), sessile_drop()
    xi, _, di = _parts(incl)
    xf, _, df = _parts(flat)
    a = np.round((xi[di] - np.asarray(incl.info["foot"])) * 30, 6)
    b = np.round((xf[df] - np.array([flat.info["centre_x"], 0.0])) * 30, 6)
    assert sorted(map(tuple, a)) == sorted(map(tuple, b))


def test_inclined_drop_validation():
    with pytest.raises(ValueError, match="incline"):
        inclined_drop(incline=91.0)
    with pytest.raises(ValueError, match="incline"):
        inclined_drop(incline=-5.0)
    with pytest.raises(ValueError, match="side walls or lid"):
        inclined_drop(box_width=1.2, box_height=1.2)
    with pytest.raises(ValueError, match="box_width"):
        inclined_drop(box_width=3.01)
    with pytest.raises(ValueError, match="start"):
        inclined_drop(start="circle")
    with pytest.raises(ValueError, match="sigma_12"):
        inclined_drop(sigma_1w=0.0, sigma_2w=2.0)
    with pytest.raises(TypeError, match="incline"):
        inclined_drop(inclination=30.0)


# ----------------------------------------------------------------------------- fibre and pipe


@pytest.mark.parametrize("concave, radius, theta, start", [
    (False, 0.5, 60.0, "cap"), (False, 1.0, 120.0, "cap"), (False, 0.5, 120.0, "cap90"),
    (True, 0.5, 120.0, "cap"), (True, 1.0, 60.0, "cap"), (True, 0.5, 60.0, "cap90")])  # the last wraps the pipe, κ < 0
def test_drop_on_cylinder_is_the_lens_of_theory(concave, radius, theta, start):
    dx = 1 / 20
    s1w, s2w = ANGLE_TENSIONS[theta]
    scene = drop_on_cylinder(wall_radius=radius, concave=concave, start=start, sigma_1w=s1w, sigma_2w=s2w, dx=dx)
    x, wall, drop = _parts(scene)
    centre = np.asarray(scene.info["wall_centre"])
    r = np.linalg.norm(x - centre, axis=-1)
    # the wall: fluid only on its own side, wall particles only in the solid
    fluid_side = (r < radius) if concave else (r > radius)
    assert np.all(fluid_side[~wall]) and not np.any(fluid_side[wall])
    shape = theory.drop_on_circle(0.5, 90.0 if start == "cap90" else theta, radius, concave)
    perimeter = shape["wetted_length"] + 2 * math.radians(abs(shape["arc_half_angle"])) * shape["R"]
    assert abs(drop.sum() * dx**2 - 0.5) < perimeter * dx
    ref = theory.drop_on_circle(scene.info["area"], theta, radius, concave)
    for key in ("R", "laplace", "height", "wetted_length"):
        assert scene.info["theory"][key] == pytest.approx(ref[key], rel=1e-9), key
    # the drop touches the wall, at the top of the circle, symmetric about the vertical through the centre
    assert np.abs(r[drop] - radius).min() < dx
    rel = x[drop] - centre
    assert rel[:, 1].mean() > 0 and abs(rel[:, 0].mean()) < 1e-9
    mirrored = np.round(rel * np.array([-1.0, 1.0]) / dx, 6)
    assert sorted(map(tuple, mirrored)) == sorted(map(tuple, np.round(rel / dx, 6)))
    # the drop's height above the wall along the vertical through its middle
    middle = drop & (np.abs(x[:, 0] - centre[0]) < dx)
    y = x[middle, 1] - centre[1]
    top = radius - y.min() if concave else y.max() - radius
    assert top == pytest.approx(shape["height"], abs=1.5 * dx)


def test_fibre_box_keeps_the_drop_from_its_periodic_images():
    scene = drop_on_cylinder(wall_radius=0.5, sigma_1w=1.0, sigma_2w=0.5, dx=1 / 20)
    x, wall, drop = _parts(scene)
    lo, hi = np.asarray(scene.model.domain.lo), np.asarray(scene.model.domain.hi)
    assert scene.model.domain.periodic == (True, True)
    occupied = np.concatenate([x[drop], x[wall]])
    cutoff = 3 * scene.model.h
    for axis in (0, 1):
        assert (hi - lo)[axis] - np.ptp(occupied[:, axis]) > 2 * cutoff


def test_drop_on_cylinder_validation():
    with pytest.raises(ValueError, match="wall_radius"):
        drop_on_cylinder(wall_radius=0.1)
    with pytest.raises(ValueError, match="area"):
        drop_on_cylinder(wall_radius=0.5, concave=True, area=0.8)
    with pytest.raises(ValueError, match="box_width"):
        drop_on_cylinder(concave=True, box_width=2.0)
    with pytest.raises(ValueError, match="box_height"):
        drop_on_cylinder(box_height=1.0)
    with pytest.raises(ValueError, match="start"):
        drop_on_cylinder(start="rectangle")
    with pytest.raises(TypeError, match="concave"):
        drop_on_cylinder(concave="pipe")
    with pytest.raises(ValueError, match="area"):
        drop_on_cylinder(area=-0.5)


# ----------------------------------------------------------------------------- measured at rest


@pytest.mark.parametrize("builder, kw, theta", [
    (inclined_drop, {"incline": 45.0}, 60.0), (inclined_drop, {"incline": 15.0}, 120.0),
    (drop_on_cylinder, {"wall_radius": 0.5}, 120.0), (drop_on_cylinder, {"wall_radius": 1.0}, 60.0),
    (drop_on_cylinder, {"wall_radius": 1.0, "concave": True}, 120.0)])
def test_cap_start_measures_the_young_angle_against_the_local_normal(builder, kw, theta):
    """The equilibrium start, measured by `observables.contact_angle` (the substrate's own normal at
    the contact points): within the lattice's few degrees of Young, where an angle against the
    lattice's vertical (or a lens built about the wrong centre) is off by 15° or more."""
    s1w, s2w = ANGLE_TENSIONS[theta]
    scene = builder(**kw, start="cap", sigma_1w=s1w, sigma_2w=s2w, dx=1 / 30)
    angle = float(sphjax.observables.SHAPE_OBSERVABLES["contact_angle"](scene.state, scene))
    assert angle == pytest.approx(theta, abs=4.0)


# ----------------------------------------------------------------------------- one run


@pytest.mark.slow
@pytest.mark.validation
@pytest.mark.parametrize("theta", [60.0])
def test_inclined_drop_keeps_the_young_angle_against_the_plane_normal(theta):
    """A 60° cap on a wall at 30°, Δx = 1/20, started at rest: its angle against the plane's normal
    stays within a few degrees of Young. An angle measured against the lattice's vertical (or the
    wall physics taking the wrong normal) is off by about the incline, 30°."""
    s1w, s2w = ANGLE_TENSIONS[theta]
    scene = inclined_drop(incline=30.0, start="cap", sigma_1w=s1w, sigma_2w=s2w, dx=1 / 20, box_width=2.4,
                          box_height=2.4)
    result = sphjax.simulate(scene, 1.0, n_records=4, progress=False)  # the default bound allows for the cut lattice's start
    h = result.history
    assert np.all(np.abs(h["contact_angle"] - theta) < 6.0)
    assert np.all(np.abs(np.asarray(h["contact_angles"]) - theta) < 8.0)
    assert h["wetted_length"][-1] == pytest.approx(scene.info["theory"]["base"], rel=0.1)
