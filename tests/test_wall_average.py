"""Wall averages from the mirror point (contact_line="smooth_image", `walls.wall_neighbours`) and
around the wall particle (Shepard: "original", "image")."""
from __future__ import annotations


import jax.numpy as jnp
import numpy as np
import pytest

import sphjax
from sphjax.model import Domain
from sphjax.neighbours import NeighbourSearch, pair_geometry
from sphjax.physics import walls
from sphjax.geometry import lattice
from sphjax.scenes.base import assemble, sigma_matrix, wall_mirror_from_distance
from sphjax.scenes.wetting import sessile_drop
from sphjax.engine import prepare


def _at_rest(scene):
    x = scene.state.position
    return pair_geometry(x, NeighbourSearch(scene.model).allocate(x), scene.model)


def test_channel_mirror_points_are_the_wall_particles_reflected_in_their_wall():
    s = sessile_drop(dx=1 / 20)
    x = np.asarray(s.state.position)[np.asarray(s.particles.wall_ids)]
    image = x + np.asarray(s.particles.wall_mirror)
    lid = sphjax.geometry.components(s.walls)[1].point[1]
    below = x[:, 1] < 0
    assert np.allclose(image[:, 0], x[:, 0])
    assert np.allclose(image[below, 1], -x[below, 1])  # reflected in y = 0
    assert np.allclose(image[~below, 1], 2 * lid - x[~below, 1])  # reflected in y = lid
    assert np.all((image[:, 1] > 0) & (image[:, 1] < lid))


def test_mirror_points_of_a_cylinder_and_an_inclined_wall_from_their_signed_distance():
    """A solid cylinder of radius R: the image of a wall particle at radius r < R lies on the same
    ray at 2R − r. An inclined plane through p with unit normal n (into the fluid): the image is
    the reflection x − 2((x − p)·n) n."""
    rng = np.random.default_rng(0)
    centre, radius = np.array([0.3, -0.2]), 1.0
    angle = rng.uniform(0, 2 * np.pi, 50)
    r = rng.uniform(0.7, 0.99, 50)
    x = centre + r[:, None] * np.stack([np.cos(angle), np.sin(angle)], -1)
    image = x + wall_mirror_from_distance(x, lambda q: radius - jnp.linalg.norm(q - jnp.asarray(centre)))
    assert np.allclose(np.linalg.norm(image - centre, axis=-1), 2 * radius - r, rtol=0, atol=1e-12)
    assert np.allclose(np.arctan2(*(image - centre).T[::-1]), np.arctan2(*(x - centre).T[::-1]), atol=1e-12)

    n, p = np.array([np.sin(0.4), np.cos(0.4)]), np.array([0.0, 0.1])
    depth = rng.uniform(0.01, 0.2, 50)
    x = p + rng.uniform(-1, 1, 50)[:, None] * np.array([n[1], -n[0]]) - depth[:, None] * n
    image = x + wall_mirror_from_distance(x, lambda q: -jnp.dot(q - jnp.asarray(p), jnp.asarray(n)))
    assert np.allclose(image, x - 2 * ((x - p) @ n)[:, None] * n, rtol=0, atol=1e-12)
    assert np.allclose((image - p) @ n, depth, rtol=0, atol=1e-12)


def test_wall_mirror_from_distance_rejects_fluid_points_and_non_distances():
    wall = np.array([[0.0, -0.05], [0.1, -0.15]])
    with pytest.raises(ValueError, match=r"signed_distance must be > 0 inside the solid.*wall particle 1"):
        wall_mirror_from_distance(wall, lambda q: q[1] + 0.1)  # the second particle is in the fluid
    with pytest.raises(ValueError, match=r"signed_distance must be a distance function, \|∇φ\| = 1.*got \|∇φ\| = 2"):
        wall_mirror_from_distance(wall, lambda q: -2.0 * q[1])
    with pytest.raises(ValueError, match=r"wall_position must have shape \[N_w, d\]"):
        wall_mirror_from_distance(wall[0], lambda q: -q[1])


@pytest.mark.parametrize("contact_line", ["original", "smooth_image"])
def test_wall_rows_take_the_fluid_field_at_their_mirror_points(contact_line):
    """Fields y and x² on the fluid lattice, averaged into the first two wall rows (away from
    the periodic seam, where x² jumps). The mirror mean of y is the height of the mirror point,
    up to 0.0145 Δx: the first row's disc reaches into the wall, the second's is cut at the
    list's reach, 3.25 Δx, and either loses the neighbour row on one side (weight 1.5 % of the
    centre at h_m = Δx/2). Its spread along the wall, (⟨x²⟩ − x_w²)^½, is 0.17 Δx. The Shepard
    means spread over 0.59–0.68 Δx, and the second row's field is that of the first fluid row,
    a whole Δx below its mirror point: the wall's fields blurred along and across the wall."""
    s = sessile_drop(dx=1 / 20, contact_line=contact_line)
    mirror = contact_line == "smooth_image"
    dx = s.model.dx
    wall = walls.wall_neighbours(_at_rest(s), s.particles, s.model)
    x = np.asarray(s.state.position)
    ids = np.asarray(s.particles.wall_ids)
    away_from_seam = np.abs(x[ids, 0] - s.info["centre_x"]) < 0.5
    height = np.asarray(wall.average(jnp.asarray(x[:, 1])))
    spread2 = np.asarray(wall.average(jnp.asarray(x[:, 0] ** 2))) - x[ids, 0] ** 2  # (third row: no fluid)
    for depth, mirror_offset in ((0.5, 0.0145), (1.5, -0.0145)):
        row = away_from_seam & np.isclose(x[ids, 1], -depth * dx)
        offset = (height[row] - depth * dx) / dx
        if mirror:
            assert np.allclose(offset, mirror_offset, atol=1e-3)
            assert np.allclose(np.sqrt(spread2[row]), 0.170 * dx, rtol=0.01)
        else:
            assert np.all(np.sqrt(spread2[row]) > 0.55 * dx)
    if mirror:
        normal, y = np.asarray(wall.normal), x[ids, 1]
        assert np.allclose(normal[(y < 0) & (y > -2 * dx)], [0.0, 1.0])
        assert np.allclose(normal[y < -2 * dx], 0.0)  # the third row: no fluid in reach
    else:
        second = away_from_seam & np.isclose(x[ids, 1], -1.5 * dx)
        assert np.allclose(height[second], 0.5 * dx)


@pytest.mark.parametrize("contact_line, limit", [("image", None), ("smooth_image", 0.02)])
def test_the_flat_90_degree_slab_is_in_balance_at_the_wall(contact_line, limit):
    """Phase 1 filling |x − centre| < ½ from the wall to the lid: flat interfaces meeting both
    walls at 90°, an exact equilibrium. In the bulk the slab is uniform in y, so a first-row
    particle's acceleration minus that of the mid-height particle of its column is the force the
    wall treatment adds at the contact line. With the mirror point ("smooth_image") it is below
    2 % of the interface layer's own normal force (measured 1.3 %); with the image phase and
    Shepard averages, which blur the interface's pressure along the wall, more than 10 %."""
    scene = sessile_drop(dx=1 / 20, contact_line=contact_line)
    x = np.asarray(scene.state.position)
    fluid = ~np.asarray(scene.particles.is_wall)
    phase = np.where(fluid, np.where(np.abs(x[:, 0] - scene.info["centre_x"]) < 0.5, 0, 1), 2)
    scene = scene.replace(particles=scene.particles.replace(phase=jnp.asarray(phase, jnp.int32)),
                          observables=())
    state, _ = prepare(scene)
    acc = np.asarray(state.acceleration)
    row = np.round(x[:, 1] / scene.model.dx - 0.5).astype(int)
    col = np.round(x[:, 0] / scene.model.dx - 0.5).astype(int)
    mid = (row[fluid].max() + 1) // 2
    bulk = {c: acc[fluid & (row == mid) & (col == c)][0] for c in np.unique(col[fluid])}
    first = np.flatnonzero(fluid & (row == 0))
    deviation = max(np.abs(acc[i] - bulk[col[i]]).max() for i in first)
    interface = np.abs(acc[fluid & (row == mid)]).max()
    assert interface > 10.0  # the interface layer does carry its normal force
    if limit is None:
        assert deviation > 0.1 * interface
    else:
        assert deviation < limit * interface


def test_mirror_average_needs_the_wall_mirror():
    dx = 0.1
    fluid = lattice((0.0, 0.0), (1.0, 0.5), dx)
    wall = lattice((0.0, -0.3), (1.0, 0.0), dx)
    position = np.concatenate([fluid, wall])
    is_wall = np.arange(len(position)) >= len(fluid)
    kw = dict(name="plate", kwargs={}, position=position, phase=np.where(is_wall, 1, 0), is_wall=is_wall,
              domain=Domain((0.0, -0.6), (1.0, 0.8), (True, False)), dx=dx, h_factor=1.0, rho0=[1.0],
              eta=[0.1], sigma=sigma_matrix(1, True), gravity=(0.0, -1.0), length=0.5, height=0.5)
    for treatment in ("original", "image"):
        assert assemble(**kw, contact_line=treatment).model.contact_line == treatment
    with pytest.raises(ValueError, match="contact_line='smooth_image' needs particles.wall_mirror"):
        assemble(**kw)
    with pytest.raises(ValueError, match=r"wall_mirror must have shape \[30, 2\]"):
        assemble(**kw, wall_mirror=np.ones((30, 1)))
    with pytest.raises(ValueError, match="wall_mirror must be finite and nonzero"):
        assemble(**kw, wall_mirror=np.zeros((30, 2)))
    mirror = np.stack([np.zeros(30), -2.0 * wall[:, 1]], -1)
    model = assemble(**kw, wall_mirror=mirror).model
    assert model.contact_line == "smooth_image" and model.mirror_average
    with pytest.raises(ValueError, match="contact_line must be one of"):
        sphjax.scenes.sessile_drop(contact_line="ghost")


@pytest.mark.validation
@pytest.mark.slow
def test_the_mirror_average_is_differentiable():
    """d(contact angle)/d(wall tensions) through a short window with the mirror-point weights
    (smooth in the positions): forward-mode autodiff equals central differences."""
    from sphjax.derivatives import slopes as sens
    scene = sessile_drop(dx=1 / 15, sigma_1w=0.5, sigma_2w=0.5)
    angle, grads = sens.sensitivity(scene, 0.1, method="window", window=0.1, mode="forward")
    angle_d, grads_d = sens.finite_difference(scene, 0.1, method="window", window=0.1, step=1e-6)
    assert angle == pytest.approx(angle_d, rel=1e-12)
    for name in ("sigma_1w", "sigma_2w"):
        assert abs(grads[name]) > 1e-3
        assert grads[name] == pytest.approx(grads_d[name], rel=1e-4, abs=1e-6)


@pytest.mark.slow
def test_the_force_has_a_finite_derivative_with_a_fluid_particle_on_a_mirror_point():
    """On the initial lattice every fluid particle of the first rows sits exactly on the mirror
    point of a wall particle (r_m = 0): the derivative of the accelerations with respect to the
    positions must be finite there (W'(0) = 0), as it is one step later."""
    from sphjax.derivatives import linearised_dynamics
    scene = sessile_drop(dx=1 / 20, box_width=0.8, box_height=0.4, width=0.2, height=0.1)
    x = np.asarray(scene.state.position)
    mirror_points = x[np.asarray(scene.particles.wall_ids)] + np.asarray(scene.particles.wall_mirror)
    fluid = x[~np.asarray(scene.particles.is_wall)]
    on_mirror = np.min(np.linalg.norm(mirror_points[:, None] - fluid[None], axis=-1), axis=1) < 1e-12
    assert on_mirror.sum() >= len(fluid) // 8  # the premise: many walls' mirror points hold a particle
    stiffness, damping, _ = linearised_dynamics(scene)
    assert np.isfinite(stiffness).all() and np.isfinite(damping).all()
    assert np.abs(stiffness).max() > 0
