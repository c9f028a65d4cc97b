"""A scene from geometry (`scenes.scene_from_geometry`): the built-in wall scenes are such scenes
bit for bit, a disc wall with a phase region gets the right particles and masses, bad input is
named, and the docs' example runs."""
import dataclasses
import functools
import math
import re
from pathlib import Path

import numpy as np
import pytest

import sphjax
from sphjax import scenes
from sphjax.geometry import Disc, Plane
from sphjax.scenes import hydrostatic_column, scene_from_geometry, sessile_drop
from sphjax.scenes.base import hexagonal_spacing
from sphjax.scenes.channel import channel_walls
from sphjax.scenes.wetting import _rectangle_mask

DX = 1 / 20


def _assert_same_scene(a, b):
    """The same arrays (values, dtype, shape), Model, Scales, walls and observables."""
    for group in ("state", "particles", "params"):
        for field in dataclasses.fields(getattr(a, group)):
            x, y = (np.asarray(getattr(getattr(s, group), field.name)) for s in (a, b))
            assert x.dtype == y.dtype and x.shape == y.shape, f"{group}.{field.name}"
            np.testing.assert_array_equal(x, y, err_msg=f"{group}.{field.name}")
    assert a.model == b.model and a.scales == b.scales and a.walls == b.walls and a.observables == b.observables


# ----------------------------------------------------------------------------- the built-ins


@pytest.mark.parametrize("hf, rows, depth", [(1.2, 4, 0.6), (1.5, 5, 1.2)])
def test_channel_particles_are_the_explicit_lattice(hf, rows, depth):
    """The hydrostatic column's channel (2 × depth at Δx = 1/20, h = h_factor Δx: ceil(3 h_factor)
    wall rows; at 1.5 the outermost row lies exactly 3h deep): fluid at ((i+½)Δx, (j+½)Δx) in
    lattice order, then the floor rows at y = −rows Δx + (k+½)Δx and the lid rows at
    depth + (k+½)Δx; masses ρΔx², mirror vectors (0, 2 d_w) into the fluid; the Domain reaches 3h
    beyond the wall slabs."""
    width = 2.0
    scene = hydrostatic_column(box_width=width, depth=depth, dx=DX, h_factor=hf, start="uniform", rho=1.5)
    nx, ny = 40, round(depth / DX)

    def block(y0, n_rows):
        x, y = np.meshgrid(0.0 + DX * (np.arange(nx) + 0.5), y0 + DX * (np.arange(n_rows) + 0.5), indexing="ij")
        return np.stack([x.ravel(), y.ravel()], axis=-1)

    lid = ny * DX
    expected = np.concatenate([block(0.0, ny), block(-rows * DX, rows), block(lid, rows)])
    np.testing.assert_array_equal(np.asarray(scene.state.position), expected)
    n_f = nx * ny
    is_wall = np.asarray(scene.particles.is_wall)
    assert not is_wall[:n_f].any() and is_wall[n_f:].all()
    np.testing.assert_array_equal(np.asarray(scene.particles.mass), np.full(len(expected), 1.5 * DX**2))
    wall = expected[n_f:]
    depth_w = np.where(wall[:, 1] < 0, -wall[:, 1], wall[:, 1] - lid)
    mirror = np.stack([np.zeros(len(wall)), np.where(wall[:, 1] < 0, 2 * depth_w, -2 * depth_w)], axis=-1)
    np.testing.assert_array_equal(np.asarray(scene.particles.wall_mirror), mirror)
    np.testing.assert_array_equal(np.asarray(scene.particles.wall_weight), np.ones(len(wall)))
    h = hf * DX
    assert scene.model.domain.lo == (0.0, -rows * DX - 3 * h) and scene.model.domain.periodic == (True, False)
    assert scene.model.domain.hi == (nx * DX, lid + rows * DX + 3 * h)


def test_hexagonal_channel_mirror_vectors_are_twice_the_depth():
    """The hexagonal channel (its own particles, `scene_from_particles`): each wall particle's
    mirror vector is (0, 2 d_w) into the fluid, d_w its depth below its own wall's surface."""
    scene = sessile_drop(dx=DX, lattice="hexagonal")
    lid = sphjax.geometry.components(scene.walls)[1].point[1]
    y = np.asarray(scene.state.position)[np.asarray(scene.particles.wall_ids), 1]
    mirror = np.stack([np.zeros(len(y)), np.where(y < 0, 2 * -y, -2 * (y - lid))], axis=-1)
    np.testing.assert_array_equal(np.asarray(scene.particles.wall_mirror), mirror)
    _, row = hexagonal_spacing(DX)
    assert set(np.round(-y[y < 0] / row - 0.5, 9)) == {0.0, 1.0, 2.0}  # rows s/2, 3s/2, 5s/2 deep


def test_sessile_drop_is_a_scene_from_geometry():
    """sessile_drop (a 120° drop, the rectangle start with a partly filled top row) equals
    scene_from_geometry of its channel, its start mask and its length scale, bit for bit."""
    kw = dict(width=0.6, height=0.33, box_width=1.6, box_height=0.8, sigma_1w=1.0, sigma_2w=0.5, dx=DX)
    builtin = sessile_drop(**kw)
    mask = functools.partial(_rectangle_mask, dx=DX, centre_x=0.8, width=0.6, height=0.33)
    own = scene_from_geometry(
        box=((0.0, 0.0), (32 * DX, 16 * DX)), dx=DX, periodic=(True, False), walls=channel_walls(16 * DX),
        phases=(mask,), sigma={"sigma_12": 1.0, "sigma_1w": 1.0, "sigma_2w": 0.5}, density=[1.0, 1.0],
        viscosity=[0.1, 0.1], length=builtin.scales.length, observables=builtin.observables)
    _assert_same_scene(own, builtin)
    assert builtin.info["n_drop"] == int(np.sum(np.asarray(own.particles.phase) == 0))
    np.testing.assert_array_equal(np.asarray(builtin.params.sigma), [[0.0, 1.0, 1.0], [1.0, 0.0, 0.5], [1.0, 0.5, 0.0]])


def test_hydrostatic_column_is_a_scene_from_geometry():
    builtin = hydrostatic_column(depth=0.5, box_width=0.8, dx=DX, g=2.0, start="uniform")
    own = scene_from_geometry(box=((0.0, 0.0), (0.8, 0.5)), dx=DX, periodic=(True, False),
                              walls=channel_walls(10 * DX), sigma={}, gravity=(0.0, -2.0), length=0.5, height=0.5)
    _assert_same_scene(own, builtin)


# ----------------------------------------------------------------------------- a disc wall


@pytest.fixture(scope="module")
def fibre_scene():
    """A fibre of radius 0.3 in a periodic 2 × 2 box, phase 1 the ring 0.3 < r < 0.6 about it."""
    fibre = Disc((1.0, 1.0), 0.3)
    return scene_from_geometry(box=((0.0, 0.0), (2.0, 2.0)), dx=DX, periodic=(True, True), walls=fibre,
                               phases=(Disc((1.0, 1.0), 0.6),), density=[2.0, 1.0],
                               sigma={"sigma_12": 1.0, "sigma_1w": 0.5, "sigma_2w": 1.0})


def test_disc_wall_and_phase_region_have_the_right_particles(fibre_scene):
    """Fluid fills the box outside the fibre: phase 1 the ring's area π(0.6² − 0.3²), phase 2 the
    rest, 4 − π 0.6², each to within a quarter of a lattice cell per unit of its perimeter (a
    ring lost or added at the fibre would be off by its whole circumference times Δx)."""
    phase = np.asarray(fibre_scene.particles.phase)
    is_wall = np.asarray(fibre_scene.particles.is_wall)
    area_1, area_2 = math.pi * (0.6**2 - 0.3**2), 4.0 - math.pi * 0.6**2
    perimeter_1, perimeter_2 = 2 * math.pi * (0.6 + 0.3), 2 * math.pi * 0.6
    assert abs(np.sum(phase[~is_wall] == 0) * DX**2 - area_1) < 0.25 * perimeter_1 * DX
    assert abs(np.sum(phase[~is_wall] == 1) * DX**2 - area_2) < 0.25 * perimeter_2 * DX
    assert np.all(phase[is_wall] == 2)
    x = np.asarray(fibre_scene.state.position)
    r = np.linalg.norm(x - 1.0, axis=1)
    assert np.all(r[~is_wall] > 0.3) and np.all(r[is_wall] < 0.3)
    assert fibre_scene.model.domain.lo == (0.0, 0.0) and fibre_scene.model.domain.hi == (2.0, 2.0)


def test_disc_wall_masses_are_density_times_wall_volume(fibre_scene):
    """Wall masses ρ¹ V_w, V_w = Δx² w (ρ¹ = 2, the first phase's density); the weights of a ring
    differ from 1, and the walls fill the annulus 3h deep, π(R² − (R − 3h)²) = Σ V_w."""
    is_wall = np.asarray(fibre_scene.particles.is_wall)
    weight = np.asarray(fibre_scene.particles.wall_weight)
    mass = np.asarray(fibre_scene.particles.mass)
    np.testing.assert_allclose(mass[is_wall], 2.0 * DX**2 * weight, rtol=1e-14)
    np.testing.assert_allclose(mass[~is_wall], np.where(np.asarray(fibre_scene.particles.phase)[~is_wall] == 0,
                                                        2.0, 1.0) * DX**2, rtol=1e-14)
    assert np.ptp(weight) > 1e-3
    np.testing.assert_allclose(np.sum(weight) * DX**2, math.pi * (0.3**2 - (0.3 - 3 * DX) ** 2), rtol=1e-12)


def test_a_pipe_reaches_out_of_the_box():
    """One fluid under gravity inside a pipe (~Disc, R = 0.4) in the closed box [0, 1)²: the fluid
    is the disc, π R² to within a quarter cell per unit perimeter; the wall rings lie outside
    r = R and beyond the box, and the Domain holds them with a margin of 3h."""
    scene = scene_from_geometry(box=((0.0, 0.0), (1.0, 1.0)), dx=DX, walls=~Disc((0.5, 0.5), 0.4),
                                gravity=(0.0, -1.0), height=0.8)
    x, is_wall = np.asarray(scene.state.position), np.asarray(scene.particles.is_wall)
    r = np.linalg.norm(x - 0.5, axis=1)
    assert abs(np.sum(~is_wall) * DX**2 - math.pi * 0.4**2) < 0.25 * 2 * math.pi * 0.4 * DX
    assert np.all(r[~is_wall] < 0.4) and np.all(r[is_wall] > 0.4)
    assert x[is_wall].min() < 0.0 and x[is_wall].max() > 1.0
    lo, hi = np.asarray(scene.model.domain.lo), np.asarray(scene.model.domain.hi)
    assert np.all(x.min(0) - lo > 3 * DX) and np.all(hi - x.max(0) > 3 * DX)
    assert scene.model.domain.periodic == (False, False)


# ----------------------------------------------------------------------------- validation

GOOD = dict(box=((0.0, 0.0), (1.0, 1.0)), dx=DX, periodic=(True, True), phases=(Disc((0.5, 0.5), 0.25),))


@pytest.mark.parametrize("change, match", [
    (dict(box=((0.0, 0.0), (1.0,))), "box must be"),
    (dict(box=((0.0, 1.0), (1.0, 0.5))), "box must have finite corners with lo < hi"),
    (dict(periodic=(True,)), "periodic must be 2 bools"),
    (dict(dx=0.03), r"box: the periodic axis 0 .* whole number .* dx=0.03"),
    (dict(dx=-0.1), "dx must be > 0"),
    (dict(box=((0.0, 0.0), (0.3, 1.0))), r"box: the periodic axis 0 .* must exceed two kernel cutoffs plus dx"),
    (dict(phases=Disc((0.5, 0.5), 0.25)), "phases must be a tuple"),
    (dict(phases=("disc",)), r"phases\[0\] must be a geometry.Shape or a function"),
    (dict(phases=(lambda x: x[:, 0],)), r"phases\[0\] must map points \[N, d\] to bool \[N\]"),
    (dict(phases=(Disc((0.5, 0.5), 0.25), Disc((0.5, 0.5), 0.1))), r"phases\[1\] \(phase 2\) holds no fluid particle"),
    (dict(phases=(Disc((0.5, 0.5), 2.0),)), r"the last phase \(2, outside every region"),
    (dict(sigma=1.0), "sigma must be a dict of surface tensions by name"),
    (dict(sigma={"sigma_13": 1.0}), r"sigma: .*phase '3' does not exist"),
    (dict(sigma={"gamma_12": 1.0}), "sigma: 'gamma_12' is not a surface-tension name"),
    (dict(sigma={"sigma_1w": 1.0}), "sigma: sigma_1w is a wall tension but the scene has no walls"),
    (dict(sigma={"sigma_12": -1.0}), r"sigma_12 must lie in \[0.0, inf\]"),
    (dict(density=[1.0, 1.0, 1.0]), r"density must have one value per phase \(2"),
    (dict(density=[1.0, 0.0]), r"density\[1\] must be > 0"),
    (dict(viscosity=[-0.1, 0.1]), r"viscosity\[0\] must be > 0"),
    (dict(gravity=(0.0, -1.0, 0.0)), "gravity must be 2 finite numbers"),
    (dict(walls=Disc((0.5, 0.5, 0.5), 0.2)), "walls is a 3-D shape but the box is 2-D"),
    (dict(walls=Plane((0.0, 2.0), (0.0, 1.0)), phases=()), "no fluid particle: the walls fill the box"),
    (dict(h_factor=0.0), "h_factor must be > 0"),
    (dict(kernel="gauss"), "kernel must be one of"),
    (dict(phases=()), "nothing sets the sound speed"),
])
def test_bad_input_names_the_parameter(change, match):
    with pytest.raises((ValueError, TypeError), match=match):
        scene_from_geometry(**{**GOOD, **change})


def test_unknown_keyword_suggests_the_closest():
    with pytest.raises(TypeError, match="did you mean 'periodic'"):
        scene_from_geometry(**GOOD, periodics=(True, True))


def test_a_drop_without_walls_and_its_defaults():
    """No walls: a two-phase periodic box with σ¹² = D.SIGMA, ρ = D.DENSITY, η = D.VISCOSITY, the
    sound-speed length the drop's equivalent radius (A/π)^½, and the call described in info."""
    scene = scene_from_geometry(**GOOD)
    n_drop = int(np.sum(np.asarray(scene.particles.phase) == 0))
    assert scene.scales.length == pytest.approx(math.sqrt(n_drop * DX**2 / math.pi), rel=1e-12)
    assert float(scene.params.sigma_12) == scenes.defaults.SIGMA and not scene.model.walls
    np.testing.assert_array_equal(np.asarray(scene.params.rho0), [scenes.defaults.DENSITY] * 2)
    np.testing.assert_array_equal(np.asarray(scene.params.eta), [scenes.defaults.VISCOSITY] * 2)
    assert scene.info["kwargs"]["phases"] == [Disc((0.5, 0.5), 0.25).as_dict()]


# ----------------------------------------------------------------------------- the docs' example


def test_the_docs_example_runs(monkeypatch):
    """The first python block of docs/own-scene.md, as written (its run shortened to two steps)."""
    text = (Path(__file__).parent.parent / "docs" / "own-scene.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S).group(1)
    assert len(code.strip().splitlines()) < 10
    simulate = sphjax.simulate

    def short(scene, t_end, **kw):
        return simulate(scene, t_end=2 * float(scene.params.dt), progress=False)

    monkeypatch.setattr(sphjax, "simulate", short)
    namespace = {}
    exec(compile(code, "own-scene.md", "exec"), namespace)
    scene = namespace["scene"]
    assert scene.model.walls and scene.model.n_phases == 2
    assert np.isfinite(np.asarray(namespace["result"].state.position)).all()
