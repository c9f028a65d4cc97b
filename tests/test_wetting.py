"""Wall scenes (sessile drop, spreading drop, hydrostatic column) and the wall physics they use.

The drop-shape observables on synthetic caps are in test_drop_shape.py.

The simulations (a hydrostatic column of 260 particles, a short smoke run of a coarse sessile
drop of 630 particles) are marked slow.
"""
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import sphjax
from sphjax import geometry, theory
from sphjax.neighbours import NeighbourSearch, pair_geometry
from sphjax.physics import density, forces, walls
from sphjax.physics.contact_line import image_colour, image_phase
from sphjax.physics.forces import particle_surface_stress
from sphjax.scenes.channel import wall_rows
from sphjax.scenes.hydrostatic import hydrostatic_column
from sphjax.scenes.wetting import sessile_drop, spreading_drop

# ----------------------------------------------------------------------------- builders


def _wall_ys(scene):
    x = np.asarray(scene.state.position)
    wall = np.asarray(scene.particles.is_wall)
    return np.unique(np.round(x[wall, 1] / scene.model.dx, 6)) * scene.model.dx


def test_sessile_drop_defaults():
    s = sessile_drop()
    phase = np.asarray(s.particles.phase)
    wall = np.asarray(s.particles.is_wall)
    assert s.info["n_drop"] == int(np.sum((phase == 0) & ~wall)) == 450
    assert s.info["area"] == pytest.approx(0.5)
    assert s.info["young_angle"] == pytest.approx(90.0)
    assert s.info["theory"]["R"] == pytest.approx(0.56419, abs=1e-5)
    assert geometry.components(s.walls)[0].point == (0.0, 0.0) and s.info["centre_x"] == pytest.approx(1.0)
    assert s.observables == ("contact_angle", "drop_height", "base_width")
    assert not {"wall_y", "lid_y", "observables", "dt_stable", "sound_speed"} & set(s.info)  # typed fields now
    assert np.all(phase[wall] == 2) and np.all(np.asarray(s.state.velocity) == 0)
    assert s.model.walls and s.model.contact_line == "smooth_image" and s.model.no_slip is True
    assert s.model.domain.periodic == (True, False)
    assert s.info["n_fluid"] == 60 * 30 and s.info["n_wall"] == 2 * 3 * 60  # the 2 × 1 box
    # The drop block: 30 columns x 15 rows standing on the wall, centred.
    x = np.asarray(s.state.position)[(phase == 0) & ~wall]
    assert x[:, 1].min() == pytest.approx(1 / 60) and x[:, 1].max() == pytest.approx(0.5 - 1 / 60)
    assert x[:, 0].mean() == pytest.approx(1.0)


@pytest.mark.parametrize("start, shape", [("tall", (15, 30)), ("flat", (60, 7.5))])
def test_sessile_starts_keep_the_area(start, shape):
    s = sessile_drop(start=start, box_width=3.0, box_height=1.5)
    assert s.info["n_drop"] == 450
    x = np.asarray(s.state.position)[(np.asarray(s.particles.phase) == 0)]
    cols = len(np.unique(np.round(x[:, 0] * 30, 6)))
    rows = len(np.unique(np.round(x[:, 1] * 30, 6)))
    assert cols == shape[0] and rows == math.ceil(shape[1])


@pytest.mark.parametrize("h_factor", [1.0, 1.3])
def test_walls_cover_the_cutoff(h_factor):
    s = sessile_drop(h_factor=h_factor, dx=1 / 20)
    dx, cutoff = s.model.dx, s.model.cutoff
    rows = wall_rows(h_factor)
    assert rows == math.ceil(3 * h_factor) and rows * dx >= cutoff - 1e-12
    ys = _wall_ys(s)
    bottom, top = ys[ys < 0], ys[ys > 0]
    assert np.allclose(bottom, -(np.arange(rows)[::-1] + 0.5) * dx)
    assert np.allclose(top, 1.0 + (np.arange(rows) + 0.5) * dx)  # box_height 1.0
    lo, hi = s.model.domain.lo, s.model.domain.hi
    assert lo[1] == pytest.approx(-rows * dx - cutoff) and hi[1] == pytest.approx(1.0 + rows * dx + cutoff)
    x = np.asarray(s.state.position)
    assert np.all(x >= np.asarray(lo)) and np.all(x < np.asarray(hi))


@pytest.mark.parametrize("lattice", ["square", "hexagonal"])
@pytest.mark.parametrize("sigmas", [dict(), dict(sigma_1w=0.5), dict(sigma_2w=0.5)])
def test_the_cap_start_is_the_equilibrium_cap_of_the_rectangle_area(lattice, sigmas):
    """start="cap": the drop particles are those inside the Young angle's circular cap of area
    width·height, centred on a mirror line; their number is that area in Δx² to a perimeter's
    worth of particles, and they reach the cap's height and (in the first row) half-width to a
    spacing."""
    dx = 1 / 20
    s = sessile_drop(dx=dx, start="cap", lattice=lattice, **sigmas)
    cap = theory.circular_cap(1.0 * 0.5, s.info["young_angle"])
    x = np.asarray(s.state.position)[np.asarray(s.particles.phase) == 0]
    c = s.info["centre_x"]
    assert np.all(np.hypot(x[:, 0] - c, x[:, 1] - cap["centre_height"]) < cap["R"])
    perimeter = 2 * cap["R"] * math.radians(s.info["young_angle"])
    assert s.info["n_drop"] * dx**2 == pytest.approx(0.5, abs=perimeter * dx)
    assert x[:, 1].max() == pytest.approx(cap["height"], abs=dx)
    base = x[x[:, 1] < dx, 0]
    # the first row, dx/2 up, is narrower than the base by dx/2 · cot θ, and the lattice rounds by up to dx
    shrink = 0.5 * dx / math.tan(math.radians(s.info["young_angle"]))
    assert (base.max() - base.min()) / 2 == pytest.approx(cap["half_width"] - shrink, abs=dx)
    assert c - x[:, 0].min() == pytest.approx(x[:, 0].max() - c, abs=1e-9)  # symmetric


@pytest.mark.parametrize("h_factor", [1.0, 1.3])
def test_the_hexagonal_sessile_drop_is_one_lattice_of_fluid_and_walls(h_factor):
    """lattice="hexagonal": every particle's six nearest neighbours (fluid and wall, across the
    periodic edge) are a = (2/√3)^½ Δx away, Δx² per particle; the walls cover the cutoff for the
    first fluid row; the start block holds width·height/Δx² particles to a row's worth and is
    mirror-symmetric about its centre, like the square lattice's rectangle (the lattice is
    symmetric about x = (m/2 + ¼) a only); the free reference and the kernel choice follow."""
    dx = 1 / 20
    s = sessile_drop(dx=dx, h_factor=h_factor, lattice="hexagonal", kernel="wendland_c4")
    a = dx * (2 / math.sqrt(3)) ** 0.5
    x = np.asarray(s.state.position)
    width = s.model.domain.length[0]
    d = x[:, None] - x[None]
    d[..., 0] -= width * np.round(d[..., 0] / width)
    r = np.sort(np.linalg.norm(d, axis=-1), axis=1)[:, 1:7]
    interior = np.abs(x[:, 1] - geometry.components(s.walls)[1].point[1] / 2) < geometry.components(s.walls)[1].point[1] / 2 + (s.info["wall_rows"] - 1.5) * a
    np.testing.assert_allclose(r[interior], a, rtol=1e-9)
    assert width / a == pytest.approx(round(width / a), abs=1e-9)
    s_row = a * math.sqrt(3) / 2
    ys = _wall_ys(s)
    assert -ys.min() == pytest.approx((s.info["wall_rows"] - 0.5) * s_row)
    # the first fluid row (s/2 above y = 0) reaches 3h − s/2 below it: the next row, at depth
    # (rows + ½) s, lies beyond, and one row fewer would leave the deepest one out
    rows = s.info["wall_rows"]
    assert (rows + 1) * s_row >= s.model.cutoff > rows * s_row
    assert s.info["n_drop"] == pytest.approx(1.0 * 0.5 / dx**2, abs=1.0 / a)
    # the start is left-right symmetric about its centre, walls and phases included
    mirrored = np.stack([(2 * s.info["centre_x"] - x[:, 0]) % width, x[:, 1]], axis=-1)
    gap = np.abs(mirrored[:, None] - x[None])
    gap[..., 0] = np.minimum(gap[..., 0], width - gap[..., 0])
    partner = np.argmin(np.linalg.norm(gap, axis=-1), axis=1)
    np.testing.assert_allclose(x[partner, 1], x[:, 1], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(gap[np.arange(len(x)), partner], axis=-1), 0.0, atol=1e-9)
    np.testing.assert_array_equal(np.asarray(s.particles.phase)[partner], np.asarray(s.particles.phase))
    free = sphjax.scenes.symmetric_reference(s)
    assert free.model.kernel == "wendland_c4" and s.model.kernel == "wendland_c4"
    xf = np.asarray(free.state.position)
    box = np.asarray(free.model.domain.length)
    df = xf[:, None] - xf[None]
    df -= box * np.round(df / box)
    np.testing.assert_allclose(np.sort(np.linalg.norm(df, axis=-1), axis=1)[:, 1:7], a, rtol=1e-9)
    with pytest.raises(ValueError, match="lattice must be one of"):
        sessile_drop(lattice="hex")


@pytest.mark.parametrize("sigmas", [dict(sigma_1w=0.0, sigma_2w=1.5), dict(sigma_1w=2.0, sigma_2w=0.5)])
def test_no_equilibrium_angle_is_rejected(sigmas):
    with pytest.raises(ValueError, match="no equilibrium") as err:
        sessile_drop(**sigmas)
    for name in ("sigma_1w", "sigma_2w", "sigma_12"):
        assert name in str(err.value)


def test_symmetric_reference_is_a_free_drop_of_twice_the_area_with_the_same_coefficients_and_step():
    sessile = sessile_drop(dx=1 / 20, sigma_12=2.0, eta_drop=0.3, chi_factor=8.0)
    free = sphjax.scenes.symmetric_reference(sessile)
    assert not np.any(np.asarray(free.particles.is_wall))
    assert free.info["radius"] ** 2 * math.pi == pytest.approx(2 * sessile.info["area"], rel=1e-12)
    assert free.info["n_drop"] == pytest.approx(2 * sessile.info["n_drop"], rel=0.03)  # a lattice circle
    for name in ("chi", "p0", "dt", "eta", "rho0"):  # the same sound speed, χ and step
        np.testing.assert_allclose(getattr(free.params, name), getattr(sessile.params, name), rtol=1e-12, err_msg=name)
    assert float(free.params.sigma[0, 1]) == 2.0
    with pytest.raises(ValueError, match="90°"):
        sphjax.scenes.symmetric_reference(sessile_drop(dx=1 / 20, sigma_1w=0.5))


@pytest.mark.parametrize("lattice", ["square", "hexagonal"])
def test_mirrored_reference_is_the_rectangle_and_its_mirror_image(lattice):
    """start="mirror": the paper's reference, the sessile rectangle and its image in the wall."""
    sessile = sessile_drop(dx=1 / 20, lattice=lattice, chi_factor=8.0)
    free = sphjax.scenes.symmetric_reference(sessile, start="mirror")
    for name in ("chi", "p0", "dt", "eta", "rho0"):
        np.testing.assert_allclose(getattr(free.params, name), getattr(sessile.params, name), rtol=1e-12, err_msg=name)
    drop = np.asarray(free.state.position)[np.asarray(free.particles.phase) == 0]
    width, height = sessile.info["start_size"]
    extent = drop.max(axis=0) - drop.min(axis=0)  # the patch is w × 2h, up to a spacing
    np.testing.assert_allclose(extent, [width, 2 * height], atol=1.2 * sessile.info["kwargs"]["dx"])
    # twice the rectangle's particles (exactly on the square lattice; ±1 per row pair on the
    # hexagonal one, whose rows alternate in length across the mirror line)
    assert abs(free.info["n_drop"] - 2 * sessile.info["n_drop"]) <= (0 if lattice == "square" else 10)
    centre = np.asarray(free.info["centre"])
    mirrored = 2 * centre[0] - drop[:, 0]  # mirror-symmetric in x about its centre
    assert np.max(np.min(np.abs(mirrored[:, None] - drop[None, :, 0]) + np.abs(drop[:, None, 1] - drop[None, :, 1]),
                         axis=1)) < 1e-9
    assert sphjax.scenes.symmetric_reference(sessile_drop(dx=1 / 20, start="cap"), start="mirror").info["name"] \
        == "periodic_drop"  # the mirrored cap is the circle
    with pytest.raises(ValueError, match="start must be 'circle' or 'mirror'"):
        sphjax.scenes.symmetric_reference(sessile, start="square")


def test_negative_sigma_and_bad_start_are_rejected():
    with pytest.raises(ValueError, match="sigma_2w"):
        sessile_drop(sigma_2w=-0.1)
    with pytest.raises(ValueError, match="sigma_12"):
        sessile_drop(sigma_12=0.0)
    with pytest.raises(ValueError, match="start"):
        sessile_drop(start="round")
    with pytest.raises(ValueError, match="box_width"):
        sessile_drop(box_width=3.01)
    with pytest.raises(TypeError, match="sigma_2w must be a number"):
        sessile_drop(sigma_2w="0.5")
    with pytest.raises(TypeError, match="sigma_1w must be a number"):
        spreading_drop(sigma_1w=[1.0])


def test_unknown_keyword_suggests_the_closest_name():
    with pytest.raises(TypeError, match="did you mean 'sigma_1w'"):
        sessile_drop(sigma_1W=0.5)
    with pytest.raises(TypeError, match="did you mean 'eotvos'"):
        spreading_drop(eotvo=2.0)
    with pytest.raises(TypeError, match="did you mean 'depth'"):
        hydrostatic_column(dept=1.0)


def test_young_angles_of_the_paper():
    assert sessile_drop(sigma_1w=1.0, sigma_2w=0.5).info["young_angle"] == pytest.approx(120.0)
    s = sessile_drop(sigma_1w=0.5, sigma_2w=1.0)
    assert s.info["young_angle"] == pytest.approx(60.0)
    assert s.info["theory"]["height"] == pytest.approx(0.45113, abs=1e-5)
    assert float(s.params.sigma_1w) == 0.5 and float(s.params.sigma_2w) == 1.0


def test_spreading_drop_defaults():
    s = spreading_drop()
    assert s.info["n_drop"] == pytest.approx(math.pi / 2 * 900, rel=0.01)
    assert s.info["young_angle"] == pytest.approx(90.0)
    # Eo = Δρ g R0²/σ with Δρ = 1 − 0.1
    assert -float(s.params.gravity[1]) == pytest.approx(1.0 / 0.9) and float(s.params.gravity[0]) == 0.0
    assert s.info["theory"]["height"] == pytest.approx(0.883465, abs=1e-5)
    assert s.info["e0"] == pytest.approx(1.0)
    assert s.model.gravity and s.model.domain.length[0] == pytest.approx(8.0)
    assert list(np.asarray(s.params.rho0)) == [1.0, 0.1]


def test_spreading_drop_needs_a_heavier_drop():
    with pytest.raises(ValueError, match="rho_drop > rho_ambient"):
        spreading_drop(rho_ambient=1.0)
    s = spreading_drop(eotvos=0.0, rho_ambient=1.0, dx=1 / 10)
    assert not s.model.gravity and s.info["theory"]["height"] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="eotvos"):
        spreading_drop(eotvos=-1.0)


# ----------------------------------------------------------------------------- image phases


def test_image_phase_copies_the_column_above():
    s = sessile_drop()
    m = s.model
    nbrs = NeighbourSearch(m).allocate(s.state.position)
    pairs = pair_geometry(s.state.position, nbrs, m)
    image = np.asarray(image_phase(pairs, s.particles, m.cutoff + 0.5 * m.skin * m.dx))
    x = np.asarray(s.state.position)
    wall = np.asarray(s.particles.is_wall)
    phase = np.asarray(s.particles.phase)
    col = np.floor(x[:, 0] / m.dx).astype(int)
    first = ~wall & (x[:, 1] < m.dx)
    above = dict(zip(col[first], phase[first]))
    bottom = wall & (x[:, 1] < 0)
    expected = np.array([above[c] for c in col[bottom]])
    assert np.array_equal(image[bottom], expected)  # all three rows
    assert np.sum(image[bottom] == 0) == 3 * 30  # the 30 columns under the drop
    assert np.all(image[wall & (x[:, 1] > 0)] == 1)  # the lid sees only ambient
    assert np.array_equal(image[~wall], phase[~wall])


@pytest.mark.slow
def test_smooth_image_colour_is_a_continuous_mean_of_the_fluid_above():
    """The image colour of "smooth_image", the mean colour around each wall particle's mirror
    point: a partition of unity on every wall particle that sees fluid, the column's phase far
    from the drop's edges, a monotone ramp across an edge, and a nonzero derivative with respect
    to the position of the drop particle at the corner (the nearest-neighbour image phase is
    piecewise constant there)."""
    s = sessile_drop()
    m = s.model
    reach = 1.5 * m.dx  # the support 3 h_m of the mirror-point weights (walls.MIRROR_H = 0.5)
    nbrs = NeighbourSearch(m).allocate(s.state.position)

    def colour_of(position):
        pairs = pair_geometry(position, nbrs, m)
        return image_colour(pairs, s.particles, m, position.dtype, walls.wall_neighbours(pairs, s.particles, m))

    colour = np.asarray(colour_of(s.state.position))
    x = np.asarray(s.state.position)
    wall = np.asarray(s.particles.is_wall)
    sees = wall & (colour.sum(axis=1) > 0)
    bottom = sees & (x[:, 1] < 0)
    assert np.all(colour[~wall] == 0)
    assert np.sum(bottom) == 2 * 60  # the first two rows under the fluid (the third is out of reach)
    assert np.allclose(colour[sees].sum(axis=1), 1.0, atol=1e-12)
    assert colour.min() >= 0.0
    drop = ~wall & (np.asarray(s.particles.phase) == 0)
    left, right = x[drop, 0].min() - m.dx / 2, x[drop, 0].max() + m.dx / 2
    inner = bottom & (x[:, 0] > left + reach) & (x[:, 0] < right - reach)
    outer = bottom & ((x[:, 0] < left - reach) | (x[:, 0] > right + reach))
    assert np.allclose(colour[inner, 0], 1.0, atol=1e-12) and np.all(colour[outer, 0] == 0.0)
    top_row = bottom & (x[:, 1] > -m.dx) & (np.abs(x[:, 0] - left) < 2 * reach)
    order = np.argsort(x[top_row, 0])
    ramp = colour[top_row, 0][order]
    assert np.all(np.diff(ramp) >= 0) and ramp[0] < 0.1 and ramp[-1] > 0.9
    corner = int(np.flatnonzero(drop & (x[:, 1] < m.dx))[np.argmin(x[drop & (x[:, 1] < m.dx), 0])])
    beside = int(np.flatnonzero(top_row)[np.argmin(np.abs(x[top_row, 0] - (x[corner, 0] - m.dx)))])
    grad = jax.grad(lambda p: colour_of(p)[beside, 0])(s.state.position)
    assert float(grad[corner, 0]) < -1.0  # per unit length: the corner moving away lowers the colour


# ----------------------------------------------------------------------------- wall pressure


P0 = 1.0  # the flat layer's far-field pressure


def _flat_fluid_wall_layer(contact_line):
    """Phase-1 fluid on a flat wall (σ¹ʷ = 1) with the fluid pressure in normal balance,
    p_f = P0 + Π_f,yy (T_yy = −P0 throughout the fluid). Returns the pieces the layer tests
    need and ``tension(p, rows)``, the tangential tension ∫ (T_xx + P0) dy of those rows with
    T = −p I + Π."""
    s = sessile_drop(dx=1 / 20, sigma_1w=1.0, sigma_2w=0.5, contact_line=contact_line)
    m = s.model
    parts = s.particles.replace(phase=jnp.where(s.particles.is_wall, 2, 0))
    x = s.state.position
    pairs = pair_geometry(x, NeighbourSearch(m).allocate(x), m)
    number = density.number_density(pairs, m, None)
    volume = density.particle_volume(number, parts, m, None)
    wall_nbrs = walls.wall_neighbours(pairs, parts, m)
    stress = particle_surface_stress(pairs, volume, image_colour(pairs, parts, m, volume.dtype, wall_nbrs), parts,
                                     s.params, m, wall_nbrs)
    p_fluid = P0 + stress[:, 1, 1]
    xn = np.asarray(x)
    wall = np.asarray(parts.is_wall)
    in_reach = np.asarray(pairs.sum(pairs.w * ~pairs.gather(parts.is_wall)) > 0)
    floor, lower_fluid = wall & in_reach & (xn[:, 1] < 0), ~wall & (xn[:, 1] < 0.5)

    def tension(p, rows):
        return float(jnp.sum((P0 - p + stress[:, 0, 0])[rows])) * m.dx**2 / m.domain.length[0]

    return dict(scene=s, parts=parts, pairs=pairs, wall_nbrs=wall_nbrs, number=number, stress=stress, p_fluid=p_fluid,
                floor=floor, lower_fluid=lower_fluid, tension=tension)


@pytest.mark.slow
def test_traction_wall_pressure_gives_each_half_of_a_fluid_wall_layer_half_the_tension():
    """The flat layer with the image treatment (its wall particles carry a fluid–wall stress of
    their own, with Shepard averages): its tangential tension is σ¹ʷ split equally, the fluid
    rows carry the planar check's 0.5004. With `traction_wall_pressure` the wall rows carry 0.5
    too and the normal traction is continuous into the wall; with Adami's extrapolated pressure
    the wall rows carry 0.71: the layer pulls with 1.21 σ¹ʷ, the bias measured on the static
    drops."""
    layer = _flat_fluid_wall_layer("image")
    s, parts, stress, floor = layer["scene"], layer["parts"], layer["stress"], layer["floor"]
    tension = layer["tension"]
    wall_nbrs = layer["wall_nbrs"]
    adami = walls.wall_pressure(wall_nbrs, layer["p_fluid"], density.density_summation(layer["number"], parts), parts,
                                s.params, False)
    traction = walls.traction_wall_pressure(wall_nbrs, adami, stress, parts)
    assert tension(layer["p_fluid"], layer["lower_fluid"]) == pytest.approx(0.5004, abs=1e-4)
    assert tension(traction, floor) == pytest.approx(0.5, abs=1e-3)
    assert np.allclose(np.asarray(P0 - traction + stress[:, 1, 1])[floor], 0.0, atol=1e-12)
    assert tension(adami, floor) == pytest.approx(0.706, abs=0.01)


def test_smooth_image_puts_the_whole_fluid_wall_tension_on_the_fluid_rows():
    """"smooth_image": the wall is rigid, so the fluid rows of the flat layer carry all of σ¹ʷ,
    twice the image treatment's one-sided 0.5004 (the wall rows carry the fluid's stress
    mirrored, not a half layer of their own)."""
    layer = _flat_fluid_wall_layer("smooth_image")
    assert layer["tension"](layer["p_fluid"], layer["lower_fluid"]) == pytest.approx(1.0008, abs=1e-4)


# ----------------------------------------------------------------------------- runs


@pytest.mark.slow
@pytest.mark.parametrize("contact_line", ["original", "smooth_image"])
def test_hydrostatic_column_settles_with_the_right_gradient(contact_line):
    """Eq. 27's body-force term extrapolates p_f + ρ_f g·(x_w − x_f) from each fluid neighbour, so
    the wall pressure is hydrostatic with either set of weights, the wall's own (Shepard,
    "original") or its mirror point's ("smooth_image")."""
    scene = hydrostatic_column(contact_line=contact_line)
    assert scene.info["n_fluid"] == 200 and scene.info["n_wall"] == 60
    result = sphjax.simulate(scene, t_end=2.5, n_records=5)  # ~2000 steps: the start rings briefly
    fluid = ~np.asarray(scene.particles.is_wall)
    y = np.asarray(result.state.position)[fluid, 1]
    p = np.asarray(result.state.pressure)[fluid]
    rho, g, depth, h = 1.0, 1.0, 1.0, scene.model.h
    slope_all = np.polyfit(y, p, 1)[0]
    inner = (y > 3 * h) & (y < depth - 3 * h)
    fit = np.polyfit(y[inner], p[inner], 1)
    assert slope_all == pytest.approx(-rho * g, rel=0.01)
    assert fit[0] == pytest.approx(-rho * g, rel=0.01)
    residual = p[inner] - np.polyval(fit, y[inner])
    assert np.sqrt(np.mean(residual**2)) < 5e-3 * rho * g * depth  # linear profile (measured: 1.5e-3)
    # mean density stays ρ0, so p ≈ χ at mid-depth
    assert np.polyval(fit, depth / 2) == pytest.approx(float(scene.params.chi), abs=0.01 * rho * g * depth)
    drift = np.abs(np.asarray(result.state.position) - np.asarray(scene.state.position))[fluid].max()
    assert drift < 0.01 * scene.model.dx
    assert result.history["max_speed"].max() < 0.01 * math.sqrt(g * depth)


@pytest.mark.slow
def test_coarse_sessile_drop_runs_and_records_its_shape():
    scene = sessile_drop(dx=1 / 15, box_width=2.0, box_height=1.0, sigma_1w=1.0, sigma_2w=0.5)
    assert scene.info["n_drop"] == 112 and scene.particles.n == 450 + 180
    dt = float(scene.params.dt)
    result = sphjax.simulate(scene, t_end=60 * dt, n_records=2)
    for key in ("contact_angle", "drop_height", "base_width", "kinetic_energy"):
        assert np.all(np.isfinite(result.history[key])), key
    assert result.history["base_width"][0] == pytest.approx(1.0)
    assert result.history["drop_height"][0] == pytest.approx(8 / 15)


def _accelerations_at_rest(scene, particles, params):
    """Accelerations (numpy, zero on walls) at the scene's initial positions, at rest."""
    x = scene.state.position
    nbrs = NeighbourSearch(scene.model).allocate(x)
    return np.asarray(forces.acceleration(x, jnp.zeros_like(x), nbrs, particles, params, scene.model)[0])


@pytest.mark.parametrize("contact_line, neutral", [("image", True), ("smooth_image", True), ("original", False)])
def test_a_common_shift_of_the_wall_tensions_is_neutral(contact_line, neutral):
    """Young's law depends on σ²ʷ − σ¹ʷ only, so adding s to both wall tensions must act on the
    fluid as an adhesion that does not care which fluid is at the wall: the change of every
    fluid acceleration is the same for the drop on the wall as for the wall under ambient fluid
    alone. Exact (to round-off) for "image" and "smooth_image", whose walls feel the fluid as one
    phase; the original method's walls sum σ^{wl} S(∇C^l) over the phases, and since
    |∇C¹| + |∇C²| > |∇C¹ + ∇C²| where the two meet, its wall tension rises at the contact line."""
    s = sessile_drop(dx=1 / 20, contact_line=contact_line)
    ambient = s.particles.replace(phase=jnp.where(s.particles.is_wall, s.particles.phase, 1))

    def shift_response(particles):
        def acc(shift):
            return _accelerations_at_rest(s, particles, s.params.replace(sigma_1w=shift, sigma_2w=shift))
        return acc(0.5) - acc(0.0)

    fluid = ~np.asarray(s.particles.is_wall)
    drop, alone = shift_response(s.particles)[fluid], shift_response(ambient)[fluid]
    scale = np.max(np.abs(alone))
    assert scale > 1.0  # the shift does act (a wall–fluid layer stress), just not on the contact line
    difference = np.max(np.abs(drop - alone)) / scale
    if neutral:
        assert difference < 1e-10
    else:
        assert difference > 1e-2
