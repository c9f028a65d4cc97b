"""Wall layers (`geometry.wall_particles`) and their weights in the density sum (`physics.density`).

The layers follow the surface: an axis-aligned plane gives the channel's lattice walls bit for
bit; every layer lies inside the solid within depth + Δx/2, no two particles closer than Δx/2;
a disc's rings weigh their share of the annulus, so their weights add up to its area. Near the
wall a fluid particle must see the bulk number density 1/Δx²: at an inclined plane with the
square lattice on the fluid side, and, at fibres and pipes of radius 3Δx to 8Δx, the wall's half
Σ_w w_w W(x − x_w) at the surface equals the continuum ∫_solid W dV/Δx² (the half a continuous
fluid would complete to 1/Δx²). The number density with `Particles.wall_weight` counts a wall
particle as w_w c_w fluid particles and gives it the volume Δx^d w_w/c_w (docs/method.md §2).
"""
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.spatial import cKDTree

from sphjax.engine.neighbour_lists import allocate
from sphjax.geometry import Box, Disc, Plane, Shape, lattice, wall_particles
from sphjax.kernels import quintic_w
from sphjax.model import Domain, Model, Particles
from sphjax.neighbours import pair_geometry
from sphjax.physics import density

DX = 1.0


def _inclined(degrees):
    a = math.radians(degrees)
    return Plane((0.0, 0.0), (-math.sin(a), math.cos(a)))


def _walls(solid, h, half=12.0):
    return wall_particles(solid, dx=DX, depth=3 * h, lo=(-half, -half), hi=(half, half), periodic=(False, False))


@pytest.mark.parametrize("h_factor", [1.0, 1.3])
def test_axis_aligned_planes_are_the_channel_walls_bit_for_bit(h_factor):
    """The floor and lid of the channel give the lattice rows of the two slabs ceil(3h/Δx) deep,
    floor then lid, as the channel's walls were always laid (`lattice` of each slab)."""
    W, H, dx = 2.0, 1.0, 1 / 30
    x, w = wall_particles(Plane((0, 0), (0, 1)) | Plane((0, H), (0, -1)), dx=dx, depth=3 * h_factor * dx,
                          lo=(0, 0), hi=(W, H), periodic=(True, False))
    rows = math.ceil(3 * h_factor - 1e-9)
    nx, ny = round(W / dx), round(H / dx)
    former = np.concatenate([lattice((0.0, -rows * dx), (nx * dx, 0.0), dx),
                             lattice((0.0, ny * dx), (nx * dx, ny * dx + rows * dx), dx)])
    np.testing.assert_array_equal(x, former)
    np.testing.assert_array_equal(w, np.ones(len(x)))


SOLIDS = {"fibre 3dx": Disc((0.3, -0.2), 3.0), "fibre 6dx": Disc((0.0, 0.0), 6.0),
          "pipe 3dx": ~Disc((0.3, -0.2), 3.0), "pipe 6dx": Box((-12.0, -12.0), (12.0, 12.0)) - Disc((0.0, 0.0), 6.0),
          "plane 15°": _inclined(15.0), "plane 30°": _inclined(30.0),
          "plane and fibre": Plane((0.0, -4.0), (0.0, 1.0)) | Disc((0.0, -2.5), 3.0),
          "box": Box((-4.0, -3.0), (5.0, 2.0)), "box hole": ~Box((-6.0, -5.0), (7.0, 4.0))}


@pytest.mark.parametrize("name", SOLIDS)
@pytest.mark.parametrize("h", [1.0, 1.3])
def test_layers_lie_in_the_solid_and_apart(name, h):
    solid = SOLIDS[name]
    x, w = _walls(solid, h)
    phi = np.asarray(solid.signed_distance(jnp.asarray(x)))
    assert len(x) > 0 and phi.min() > 0 and phi.max() <= 3 * h + 0.5 * DX
    pairs = cKDTree(x).query_pairs(0.5 * DX)
    assert not pairs, f"{len(pairs)} pairs closer than dx/2"
    assert np.all(w > 0.8) and np.all(w < 1.2)


@pytest.mark.parametrize("radius", [3.0, 6.0, 2.2])
@pytest.mark.parametrize("h", [1.0, 1.3])
def test_ring_weights_add_up_to_the_annulus(radius, h):
    """Σ w_w Δx² = the area the rings fill: π R² − π (R − nΔx)² inside a fibre (π R² when the
    layers reach its centre), π (R + nΔx)² − π R² around a pipe; n = ceil(3h/Δx)."""
    n = math.ceil(3 * h / DX - 1e-9)
    x, w = _walls(Disc((0.0, 0.0), radius), h, half=radius + 4 * h)
    assert np.sum(w) * DX**2 == pytest.approx(math.pi * (radius**2 - max(radius - n * DX, 0.0) ** 2), rel=1e-12)
    x, w = _walls(~Disc((0.0, 0.0), radius), h, half=radius)
    assert np.sum(w) * DX**2 == pytest.approx(math.pi * ((radius + n * DX) ** 2 - radius**2), rel=1e-12)


@pytest.mark.parametrize("radius", [1.6, 3.0])
def test_ball_shells_add_up_to_the_shell_volume(radius):
    """3-D: Σ w_w Δx³ = 4π/3 (R³ − (R − nΔx)³) (to the centre when the shells reach it), the
    shells in the solid and no two particles closer than Δx/2."""
    ball = Disc((0.0, 0.0, 0.0), radius)
    x, w = wall_particles(ball, dx=DX, depth=3.0, lo=(-5.0,) * 3, hi=(5.0,) * 3, periodic=(False,) * 3)
    assert np.sum(w) * DX**3 == pytest.approx(4 * math.pi / 3 * (radius**3 - max(radius - 3 * DX, 0.0) ** 3), rel=1e-12)
    assert np.all(np.asarray(ball.signed_distance(jnp.asarray(x))) > 0) and not cKDTree(x).query_pairs(0.5 * DX)


def _number_density(points, positions, weights, h):
    """Σ_j ω_j W(|x − x_j|, h) at ``points`` (the quintic kernel, pairs within 3h)."""
    tree = cKDTree(positions)
    out = np.zeros(len(points))
    for i, near in enumerate(tree.query_ball_point(points, 3 * h)):
        r = np.linalg.norm(positions[near] - points[i], axis=-1)
        out[i] = np.sum(weights[near] * np.asarray(quintic_w(r, h, 2)))
    return out


def _fluid_lattice(solid, walls, half=12.0):
    """The square lattice where φ < 0 and at least Δx/2 from every wall particle."""
    grid = lattice((-half, -half), (half, half), DX)
    far = cKDTree(walls).query(grid)[0] >= 0.5 * DX
    return grid[(np.asarray(solid.signed_distance(jnp.asarray(grid))) < 0) & far]


@pytest.mark.parametrize("degrees", [15.0, 30.0])
@pytest.mark.parametrize("h", [1.0, 1.3])
def test_inclined_wall_and_lattice_fluid_have_the_bulk_number_density(degrees, h):
    """At points on an inclined plane (along 8Δx of it) and at the fluid particles within Δx of
    it, the mean of Σ_j ω_j W_ij (fluid and wall, the self term included) is 1/Δx²."""
    solid = _inclined(degrees)
    walls, w = _walls(solid, h)
    fluid = _fluid_lattice(solid, walls)
    positions, weights = np.concatenate([fluid, walls]), np.concatenate([np.ones(len(fluid)), w])
    a = math.radians(degrees)
    along = np.array([math.cos(a), math.sin(a)])
    surface = np.linspace(-4.0, 4.0, 161)[:, None] * along
    assert np.mean(_number_density(surface, positions, weights, h)) * DX**2 == pytest.approx(1.0, abs=2e-3)
    phi = np.asarray(solid.signed_distance(jnp.asarray(fluid)))
    near = fluid[(phi > -DX) & (np.abs(fluid @ along) < 4.0)]
    assert np.mean(_number_density(near, positions, weights, h)) * DX**2 == pytest.approx(1.0, abs=1e-2)


def _continuum_solid_half(solid, point, h, n=150):
    """∫_solid W(|x − point|, h) dV by the midpoint rule in polar coordinates about ``point``."""
    s = (np.arange(n) + 0.5) * 3 * h / n
    t = (np.arange(2 * n) + 0.5) * np.pi / n
    S, T = np.meshgrid(s, t)
    x = jnp.asarray(np.stack([point[0] + S * np.cos(T), point[1] + S * np.sin(T)], axis=-1))
    inside = np.asarray(solid.signed_distance(x)) > 0
    return np.sum(np.asarray(quintic_w(S, h, 2)) * S * inside) * (3 * h / n) * (np.pi / n)


@pytest.mark.parametrize("concave", [False, True], ids=["fibre", "pipe"])
@pytest.mark.parametrize("h", [1.0, 1.3])
def test_curved_wall_supplies_its_half_of_the_number_density(concave, h):
    """At the surface of fibres and pipes of radius R = 3Δx to 8Δx, the rings' mean
    Σ_w w_w W(x − x_w) is the continuum ∫_solid W dV/Δx² to 1.5 %: the wall's half of 1/Δx²
    (without the weights, the rounding of n_k = round(2π r_k/Δx) misses it by up to 4 %)."""
    angle = np.linspace(0.0, 2 * np.pi, 48, endpoint=False)
    for radius in np.arange(3.0, 8.01, 0.25):
        disc = Disc((0.0, 0.0), float(radius))
        solid = ~disc if concave else disc
        walls, w = _walls(solid, h, half=radius + 4 * h)
        surface = radius * np.stack([np.cos(angle), np.sin(angle)], axis=-1)
        seen = np.mean(_number_density(surface, walls, w, h)) * DX**2
        assert seen == pytest.approx(_continuum_solid_half(solid, surface[0], h), rel=1.5e-2), f"R = {radius} dx"


def _small_wall_system(wall_weight, compression):
    """A fluid block on a wall slab (2-D, h = 1.3Δx, Δx = 0.1): positions, Particles, Model, pairs."""
    dx, h = 0.1, 0.13
    fluid = lattice((0.0, 0.0), (1.0, 0.5), dx)
    walls, _ = wall_particles(Plane((0.0, 0.0), (0.0, 1.0)), dx=dx, depth=3 * h, lo=(0.0, 0.0), hi=(1.0, 0.5),
                              periodic=(True, False))
    position = np.concatenate([fluid, walls])
    is_wall = np.arange(len(position)) >= len(fluid)
    particles = Particles.of(np.where(is_wall, 1, 0), np.ones(len(position)), is_wall,
                             wall_weight=None if wall_weight is None else wall_weight(walls))
    model = Model(dim=2, n_phases=1, dx=dx, h=h, domain=Domain((0.0, -0.6), (1.0, 1.1), (True, False)), walls=True,
                  contact_line="smooth_image", no_slip=True)
    pairs = pair_geometry(jnp.asarray(position), allocate(model, jnp.asarray(position)), model)
    c = None if compression is None else jnp.where(jnp.asarray(is_wall), compression, 1.0)
    return position, particles, model, pairs, c


@pytest.mark.parametrize("compression", [None, 1.02])
def test_density_sum_counts_wall_weight_times_compression(compression):
    weight_of = lambda walls: 1.0 + 0.5 * np.sin(7.0 * walls[:, 0]) ** 2  # noqa: E731 - arbitrary weights in [1, 1.5]
    position, particles, model, pairs, c = _small_wall_system(weight_of, compression)
    sigma_n = density.number_density(pairs, model, density.number_weight(particles, c))
    omega = np.ones(len(position))
    omega[np.asarray(particles.wall_ids)] = weight_of(position[np.asarray(particles.wall_ids)]) * (compression or 1.0)
    dist = np.abs(position[:, None, :] - position[None, :, :])
    dist[..., 0] = np.minimum(dist[..., 0], 1.0 - dist[..., 0])  # periodic in x
    kernel = np.array(quintic_w(np.linalg.norm(dist, axis=-1), model.h, 2))
    np.fill_diagonal(kernel, 0.0)
    expected = kernel @ omega + float(quintic_w(0.0, model.h, 2))  # the self term counts once
    np.testing.assert_allclose(sigma_n, expected, rtol=1e-12)
    volume = np.asarray(density.particle_volume(sigma_n, particles, model, c))
    walls = np.asarray(particles.wall_ids)
    np.testing.assert_allclose(volume[walls], model.dx**2 * weight_of(position[walls]) / (compression or 1.0), rtol=1e-14)


def test_unit_weights_are_today_bit_for_bit():
    """Particles.of without weights gives ones in the mass's dtype, and the density sum and the
    volumes are those of ω = c (the compression alone) bit for bit."""
    position, particles, model, pairs, c = _small_wall_system(None, 1.02)
    assert particles.wall_weight.dtype == particles.mass.dtype and np.all(np.asarray(particles.wall_weight) == 1.0)
    sigma_n = density.number_density(pairs, model, density.number_weight(particles, c))
    np.testing.assert_array_equal(sigma_n, density.number_density(pairs, model, c))
    wall_volume = jnp.asarray(model.dx**2, sigma_n.dtype) / c
    np.testing.assert_array_equal(density.particle_volume(sigma_n, particles, model, c),
                                  jnp.where(particles.is_wall, wall_volume, 1.0 / sigma_n))
    f32 = Particles.of(particles.phase, particles.mass.astype(jnp.float32), particles.is_wall)
    assert f32.wall_weight.dtype == jnp.float32
    with pytest.raises(ValueError, match="one entry per wall particle"):
        Particles.of(particles.phase, particles.mass, particles.is_wall, wall_weight=np.ones(3))


def test_invalid_arguments_are_refused():
    plane = Plane((0.0, 0.0), (0.0, 1.0))
    with pytest.raises(ValueError, match="dx must be finite and > 0"):
        wall_particles(plane, dx=0.0, depth=3.0, lo=(0, 0), hi=(1, 1), periodic=(True, False))
    with pytest.raises(ValueError, match="depth must be finite and > 0"):
        wall_particles(plane, dx=0.1, depth=-1.0, lo=(0, 0), hi=(1, 1), periodic=(True, False))
    with pytest.raises(ValueError, match="the solid's 2 axes"):
        wall_particles(plane, dx=0.1, depth=0.3, lo=(0, 0, 0), hi=(1, 1, 1), periodic=(True, False, False))
    with pytest.raises(ValueError, match="no wall layers for a"):
        wall_particles(_Odd(), dx=0.1, depth=0.3, lo=(0, 0), hi=(1, 1), periodic=(True, False))


class _Odd(Shape):  # a shape of one's own: no layer rule
    dim = 2

    def signed_distance(self, x):
        return -x[..., 1]
