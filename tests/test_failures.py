"""Failure detection in `simulate`: deliberately broken runs stop with the right cause, the exact
step and the last good state; normal runs (relaxation transients included) are not flagged.

Small scenes (400 particles, at most a few hundred steps). Measured behaviour these tests pin:
* dt = 20 × dt_stable on periodic_drop(dx=1/20) fails at step 2 with cause "density"
  (max|ρ/ρ0 − 1| = 0.63; the kinetic energy crosses its bound in the same step); dt = 5 ×
  dt_stable still runs (the acoustic criterion 0.25 h/c is conservative).
* χ = 0 does NOT make periodic_drop(dx=1/20) fail in a short run (nor in 1000 steps, nor with
  σ = 10 or η/10): the pressure goes negative in the interface layer (min p ≈ −4 against
  +7 with the default χ) and the spurious currents grow, but no failure check fires. The test
  pins that: no error, negative recorded min pressure.
"""
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import sphjax
from sphjax import failures, io
from sphjax.geometry import Box, Disc, Plane, lattice
from sphjax.model import Domain
from sphjax.scenes import periodic_drop, square_drop
from sphjax.scenes.base import assemble, sigma_matrix

DX = 1 / 20


@pytest.fixture(scope="module")
def stable_dt():
    return periodic_drop(dx=DX).scales.dt_stable


@pytest.fixture(scope="module")
def unstable(stable_dt):
    return periodic_drop(dx=DX, dt=20 * stable_dt, allow_unstable_dt=True)


def _assert_good(state):
    for field in ("position", "velocity", "acceleration", "density", "pressure"):
        assert np.isfinite(np.asarray(getattr(state, field))).all(), field


# ----------------------------------------------------------------------------- dt far above the criteria


def test_large_dt_fails_with_density_cause_at_the_exact_step(unstable, tmp_path):
    dt = float(unstable.params.dt)
    path = tmp_path / "unstable.h5"
    # 10 steps in 2 chunks of 5: the failure (step 2) lies inside the first chunk
    with pytest.raises(sphjax.SimulationError) as exc:
        sphjax.simulate(unstable, 10 * dt, n_records=2, out=path)
    e = exc.value
    assert e.cause == "density"
    assert e.step == 2 and e.time == pytest.approx(2 * dt)
    msg = str(e)
    assert "t = 0.0213" in msg and "step 2" in msg and "cause: density" in msg
    assert "max_density_error = 0.1" in msg and "worst particles #" in msg
    assert e.worst[0]["cause"] == "density" and len(e.worst[0]["worst"]) == failures.N_WORST
    # the last good state is the state after step 1, finite, before the failure time
    good = e.result.state
    _assert_good(good)
    assert float(good.time) == pytest.approx(dt) and float(good.time) < e.time
    assert e.result.stats["steps"] == 1
    np.testing.assert_allclose(e.result.history["t"], [0.0, dt])  # initial record + the last good state
    # ... and it is in the file, which says what failed
    meta = io.read_result_meta(path)
    assert meta["status"] == "failed" and meta["failure"]["cause"] == "density" and meta["failure"]["step"] == 2
    state, attrs = io.read_snapshot(path)
    np.testing.assert_array_equal(np.asarray(state.position), np.asarray(good.position))
    np.testing.assert_array_equal(np.asarray(state.acceleration), np.asarray(good.acceleration))
    assert attrs["step"] == 1
    assert path.with_suffix(".xdmf").is_file()


def test_large_dt_kinetic_energy_blow_up(unstable):
    # with the density bound out of the way the blow-up is caught by the kinetic energy
    limits = failures.Limits(max_density_error=1e6, ke_factor=10.0)
    with pytest.raises(sphjax.SimulationError) as exc:
        sphjax.simulate(unstable, 10 * float(unstable.params.dt), limits=limits)
    e = exc.value
    assert e.cause == "kinetic_energy" and e.causes == ("kinetic_energy",)
    assert "kinetic energy" in str(e) and "|v| = " in str(e)
    _assert_good(e.result.state)
    assert float(e.result.state.time) < e.time


@pytest.mark.slow
def test_check_false_runs_through(unstable):
    result = sphjax.simulate(unstable, 3 * float(unstable.params.dt), check=False)
    assert result.stats["steps"] == 3
    assert result.history["density_error"][-1] > 0.1  # it did go bad, unnoticed


# ----------------------------------------------------------------------------- NaN


def test_nan_in_the_initial_state(tmp_path):
    scene = periodic_drop(dx=DX)
    start = scene.state.replace(velocity=scene.state.velocity.at[7, 1].set(jnp.nan))
    with pytest.raises(sphjax.SimulationError) as exc:
        sphjax.simulate(scene, 0.01, initial_state=start, out=tmp_path / "nan.h5")
    e = exc.value
    assert e.cause == "nan" and e.step == 0 and e.time == 0.0
    assert "non-finite velocity in 1 particle(s)" in str(e) and "#7 (non-finite)" in str(e)
    assert io.read_result_meta(tmp_path / "nan.h5")["status"] == "failed"


# ----------------------------------------------------------------------------- walls and the domain


def _channel():
    """One fluid between two walls (3 rows each), periodic in x: fluid 0 <= y < 0.5."""
    width, depth, rows = 0.6, 0.5, 3
    fluid = lattice((0.0, 0.0), (width, depth), DX)
    walls = np.concatenate([lattice((0.0, -rows * DX), (width, 0.0), DX),
                            lattice((0.0, depth), (width, depth + rows * DX), DX)])
    x = np.concatenate([fluid, walls])
    is_wall = np.arange(len(x)) >= len(fluid)
    margin = 3 * DX
    domain = Domain((0.0, -rows * DX - margin), (width, depth + rows * DX + margin), (True, False))
    return assemble(name="channel", kwargs={}, position=x, phase=np.where(is_wall, 1, 0), is_wall=is_wall,
                    domain=domain, dx=DX, h_factor=1.0, rho0=[1.0], eta=[0.1], sigma=sigma_matrix(1, True),
                    gravity=(0.0, 0.0), length=depth, sound_speed=10.0,
                    walls=Plane((0.0, 0.0), (0.0, 1.0)) | Plane((0.0, depth), (0.0, -1.0)))


@pytest.fixture(scope="module")
def channel():
    return _channel()


def _kicked(scene, index, velocity):
    v = scene.state.velocity.at[index].set(jnp.asarray(velocity))
    return scene.state.replace(velocity=v)


def test_channel_at_rest_is_not_flagged(channel):
    result = sphjax.simulate(channel, 20 * float(channel.params.dt), n_records=2)
    assert result.stats["steps"] == 20


def test_wall_penetration_bottom(channel):
    dt = float(channel.params.dt)
    bottom = int(np.argmin(np.where(np.asarray(channel.particles.is_wall), np.inf, np.asarray(channel.state.position)[:, 1])))
    # 1.25 dx in one step: from y = dx/2 to y = -3dx/4, deeper than the first wall row (the margin dx/2)
    start = _kicked(channel, bottom, (0.0, -1.25 * DX / dt))
    with pytest.raises(sphjax.SimulationError) as exc:
        sphjax.simulate(channel, 5 * dt, n_records=1, initial_state=start)
    e = exc.value
    assert e.cause == "wall_penetration" and e.step == 1
    assert e.worst[0]["worst"][0][0] == bottom
    assert f"#{bottom} (depth 0.0375 = 0.75 dx at (" in str(e)
    assert "up to 0.0375 = 0.75 dx beyond its surface (allowed depth wall_margin·dx = 0.025)" in str(e)
    _assert_good(e.result.state)
    assert float(e.result.state.time) == 0.0


def test_wall_penetration_lid(channel):
    dt = float(channel.params.dt)
    fluid_y = np.where(np.asarray(channel.particles.is_wall), -np.inf, np.asarray(channel.state.position)[:, 1])
    top = int(np.argmax(fluid_y))
    start = _kicked(channel, top, (0.0, 1.25 * DX / dt))
    with pytest.raises(sphjax.SimulationError) as exc:
        sphjax.simulate(channel, 5 * dt, n_records=1, initial_state=start)
    assert exc.value.cause == "wall_penetration" and exc.value.worst[0]["worst"][0][0] == top
    assert "inside a wall, up to 0.0375 = 0.75 dx" in str(exc.value)


def test_leaving_the_domain(channel):
    dt = float(channel.params.dt)
    fluid = np.flatnonzero(~np.asarray(channel.particles.is_wall))
    i = int(fluid[0])
    start = _kicked(channel, i, (0.0, -10 * DX / dt))  # through the wall and out of the box in one step
    with pytest.raises(sphjax.SimulationError) as exc:
        sphjax.simulate(channel, 5 * dt, n_records=1, initial_state=start)
    e = exc.value
    assert e.cause == "left_domain" and "wall_penetration" in e.causes
    assert e.worst[0]["worst"][0][0] == i and "outside the domain [-0.3, 0.8)" in str(e)


# ----------------------------------------------------------------------------- normal runs and χ = 0


@pytest.mark.parametrize("builder", [periodic_drop, square_drop])
def test_relaxation_transients_are_not_flagged(builder):
    scene = builder(dx=DX)
    t_end = 300 * float(scene.params.dt)
    result = sphjax.simulate(scene, t_end, n_records=10)
    ke = result.history["kinetic_energy"].sum(axis=1)
    e_ref = failures.reference_energy(scene, scene.state)
    assert ke.max() > 0 and ke.max() < e_ref  # rises from 0 and stays 100x below the bound
    assert result.history["density_error"].max() < 0.05
    assert np.all(result.history["min_pressure"][1:] > 0)


def test_chi_zero_does_not_fail_but_pressure_goes_negative():
    scene = periodic_drop(dx=DX, chi=0.0)
    assert float(scene.params.chi) == 0.0
    result = sphjax.simulate(scene, 300 * float(scene.params.dt), n_records=10)
    assert result.stats["steps"] == 300  # no failure is detected ...
    assert result.history["min_pressure"][1:].max() < 0  # ... but the interface layer is in tension
    assert result.history["density_error"].max() < 0.1


def test_diagnose_orders_causes_by_priority(channel):
    state = channel.state
    b = failures.bounds(channel, failures.Limits(), ke_bound=1.0)
    flags = np.array([True, False, False, True, False])
    found = failures.diagnose(state.replace(pressure=state.pressure.at[3].set(jnp.inf)), channel, b, flags)
    assert [f["cause"] for f in found] == ["nan", "density"]
    assert found[0]["worst"] == [(3, "non-finite")]


def test_reference_energy_rule():
    scene = periodic_drop(dx=DX)
    # ½ M (U² + (δc)²) with U² = σ/(ρ R) = 4, M = 1, δc = 0.01 c
    expected = 0.5 * (4.0 + (0.01 * scene.scales.sound_speed) ** 2)
    assert failures.reference_energy(scene, scene.state) == pytest.approx(expected)
    assert failures.Limits().density_bound(scene) == pytest.approx(0.1)
    assert failures.Limits().density_bound(periodic_drop(dx=DX, delta=0.02)) == pytest.approx(0.2)


def _solid_scene(solid, fluid, wall):
    """Fluid particles ``fluid`` and wall particles ``wall`` around the solid ``solid``."""
    x = np.concatenate([fluid, wall])
    is_wall = np.arange(len(x)) >= len(fluid)
    domain = Domain((-1.0, -1.0), (2.0, 2.0), (False, False))
    return assemble(name="solid", kwargs={}, position=x, phase=np.where(is_wall, 1, 0), is_wall=is_wall,
                    domain=domain, dx=DX, h_factor=1.0, rho0=[1.0], eta=[0.1], sigma=sigma_matrix(1, True),
                    gravity=(0.0, 0.0), length=0.2, sound_speed=10.0, walls=solid)


def _assert_penetration_caught(scene, index, target, depth):
    """Particle ``index`` moved to ``target`` (``depth`` inside the solid) is flagged with that
    depth, and only beyond wall_margin; margins are data (one compilation)."""
    check = jax.jit(lambda s, b: failures.step_flags(s, scene.particles, scene.params, scene.model, b,
                                                     scene.walls)[0])
    b = failures.bounds(scene, failures.Limits(), ke_bound=1.0)
    assert not np.asarray(check(scene.state, b)).any()
    pushed = scene.state.replace(position=scene.state.position.at[index].set(jnp.asarray(target)))
    assert list(np.asarray(check(pushed, b))) == [False, False, True, False, False]
    lenient = failures.bounds(scene, failures.Limits(wall_margin=2 * depth / DX), ke_bound=1.0)
    assert not np.asarray(check(pushed, lenient)).any()
    assert check._cache_size() == 1  # the margin is data: no recompilation
    found = failures.diagnose(pushed, scene, b, np.asarray(check(pushed, b)))
    assert found[0]["cause"] == "wall_penetration" and found[0]["worst"][0][0] == index
    assert f"up to {depth:.4g} = {depth / DX:.3g} dx beyond its surface" in found[0]["text"]


@pytest.mark.parametrize("alpha", [0.0, 30.0, 90.0, 135.0])
def test_penetration_check_works_for_any_wall_orientation(alpha):
    """A single plane wall through (0.5, 0.5) with normal at angle α: fluid particles on its fluid
    side pass, one pushed (3/4) dx into the solid fails, and only beyond wall_margin."""
    n = np.array([math.cos(math.radians(alpha)), math.sin(math.radians(alpha))])
    t = np.array([-n[1], n[0]])
    point = np.array([0.5, 0.5])
    fluid = point + DX * np.array([[a + 0.5 * b, b + 0.5] for a in range(-6, 7) for b in range(4)]) @ np.stack([t, n])
    wall = point + DX * np.array([[a + 0.5, -(b + 0.5)] for a in range(-6, 7) for b in range(3)]) @ np.stack([t, n])
    scene = _solid_scene(Plane(tuple(point), tuple(n)), fluid, wall)
    _assert_penetration_caught(scene, 0, point - 0.75 * DX * n, 0.75 * DX)


def _rings(centre, radii):
    """Points on circles of ``radii`` about ``centre``, about DX apart along each."""
    out = []
    for r in radii:
        k = max(int(round(2 * math.pi * r / DX)), 1)
        a = 2 * math.pi * (np.arange(k) + 0.5) / k
        out.append(np.asarray(centre) + r * np.stack([np.cos(a), np.sin(a)], 1))
    return np.concatenate(out)


@pytest.mark.parametrize("concave", [False, True])
def test_penetration_check_on_a_curved_wall(concave):
    """A fibre (Disc) and a pipe (Box − Disc) of radius 0.3: rings of fluid on the fluid side
    pass; one fluid particle moved 0.7 dx into the solid along the local normal is caught, with
    its depth, whatever its angle."""
    centre, radius = np.array([0.5, 0.5]), 0.3
    inward = np.arange(3) + 0.5
    if concave:
        solid = Box((0.0, 0.0), (1.0, 1.0)) - Disc(tuple(centre), radius)
        fluid, wall = _rings(centre, radius - DX * inward), _rings(centre, radius + DX * inward)
    else:
        solid = Disc(tuple(centre), radius)
        fluid, wall = _rings(centre, radius + DX * inward), _rings(centre, radius - DX * inward)
    scene = _solid_scene(solid, fluid, wall)
    index = 5  # on the ring next to the wall, at an oblique angle
    u = (fluid[index] - centre) / np.linalg.norm(fluid[index] - centre)
    target = centre + (radius + (0.7 if concave else -0.7) * DX) * u
    _assert_penetration_caught(scene, index, target, 0.7 * DX)


def test_wall_penetration_of_a_fibre_in_simulate():
    """The guarded chunk closes over the scene's solid: a particle kicked into a fibre stops the run."""
    centre, radius = np.array([0.5, 0.5]), 0.3
    inward = np.arange(3) + 0.5
    fluid = _rings(centre, radius + DX * inward)
    scene = _solid_scene(Disc(tuple(centre), radius), fluid, _rings(centre, radius - DX * inward))
    dt = float(scene.params.dt)
    index = 5
    u = (fluid[index] - centre) / np.linalg.norm(fluid[index] - centre)
    start = _kicked(scene, index, -u * 1.25 * DX / dt)  # from 0.5 dx outside to 0.75 dx inside
    with pytest.raises(sphjax.SimulationError) as exc:
        sphjax.simulate(scene, 5 * dt, n_records=1, initial_state=start)
    e = exc.value
    assert e.cause == "wall_penetration" and e.step == 1 and e.worst[0]["worst"][0][0] == index
    assert "0.75 dx beyond its surface" in str(e)


def test_scene_without_scales_is_refused(channel):
    with pytest.raises(ValueError, match="scene.scales must be a model.Scales"):
        failures.reference_energy(channel.replace(scales=None), channel.state)
