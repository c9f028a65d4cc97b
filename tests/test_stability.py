"""Failure modes found by the stability map (experiments/stability_map.py), as tests: the run is
detected as failed, with the right cause; and the wall scenes' lid check and CLI summaries.

Already pinned in tests/test_failures.py and not repeated here: dt = 20 × dt_stable on the
periodic drop fails at step 2 with cause "density" (the map: 16 × fails the same way, 8 × does
not); the kinetic-energy blow-up; NaN; wall penetration and leaving the domain in a hand-built
channel; χ = 0 on the periodic drop does not fail (negative pressure only).

New here, from the map:
* χ = 0 on the sessile drop keeps the fluid above the wall with every wall treatment (the
  traction wall pressure does not copy the interface-layer pressure dip into the wall, which
  with eq. 27's pressure put the contact line in tension; experiments/README.md, "Stability").
* The sessile drop's top wall is checked too.
No density-ratio or viscosity-ratio failure was found (heavy drops up to 1000 and η ratios up to
100 run; the heavy drops are inaccurate in a short run, not unstable), so none is tested.
"""
import types

import jax.numpy as jnp
import numpy as np
import pytest

import sphjax
from sphjax import cli, failures, geometry
from sphjax.scenes import hydrostatic_column, sessile_drop, spreading_drop

DX = 1 / 10
T_END = 0.4  # past the χ = 0 failure (t = 0.32); every run here has the same dt and chunking
N_RECORDS = 4


def _sessile(**kw):
    """The map's sessile drop (120°) at Δx = 1/10, without the shape observables (not needed)."""
    scene = sessile_drop(dx=DX, box_width=2.0, box_height=1.0, sigma_1w=1.0, sigma_2w=0.5, **kw)
    return scene.replace(observables=())


def _fluid_finite(state):
    for field in ("position", "velocity", "density", "pressure"):
        assert np.isfinite(np.asarray(getattr(state, field))).all(), field


# ----------------------------------------------------------------------------- χ = 0 at the contact line


@pytest.mark.slow
@pytest.mark.parametrize("kw", [dict(), dict(chi=0.0, contact_line="original"), dict(chi=0.0, contact_line="image"),
                                dict(chi=0.0)],
                         ids=["chi_rule", "chi0_original", "chi0_image", "chi0_smooth_image"])
def test_the_fluid_stays_above_the_wall(kw):
    scene = _sessile(**kw)
    result = sphjax.simulate(scene, T_END, n_records=N_RECORDS)
    assert float(result.state.time) >= T_END - 1e-9
    fluid = ~np.asarray(scene.particles.is_wall)
    assert np.asarray(result.state.position)[fluid, 1].min() > 0
    if "chi" not in kw:
        assert result.history["min_pressure"].min() > 0  # the rule keeps p > 0


# ----------------------------------------------------------------------------- the lid


@pytest.mark.parametrize("builder, kw, top", [
    (sessile_drop, dict(dx=DX, box_width=2.0, box_height=1.0), 1.0),
    (spreading_drop, dict(dx=DX, box_width=4.0, box_height=1.5), 1.5),
    (hydrostatic_column, dict(), 1.0),
])
def test_wall_scenes_name_their_lid(builder, kw, top):
    scene = builder(**kw)
    floor, lid = geometry.components(scene.walls)
    assert floor.point[1] == 0.0 and floor.normal == (0.0, 1.0)
    assert lid.point[1] == pytest.approx(top) and lid.normal == (0.0, -1.0)
    b = failures.bounds(scene, failures.Limits(), ke_bound=1.0)
    flags, _ = failures.step_flags(scene.state, scene.particles, scene.params, scene.model, b, scene.walls)
    assert not np.asarray(flags).any()  # the start is inside both walls


@pytest.mark.slow
def test_particle_pushed_through_the_sessile_lid():
    scene = _sessile()
    dt = float(scene.params.dt)
    y = np.where(np.asarray(scene.particles.is_wall), -np.inf, np.asarray(scene.state.position)[:, 1])
    top = int(np.argmax(y))
    start = scene.state.replace(velocity=scene.state.velocity.at[top].set(jnp.asarray([0.0, 1.25 * DX / dt])))
    with pytest.raises(sphjax.SimulationError) as exc:
        sphjax.simulate(scene, T_END, n_records=N_RECORDS, initial_state=start)
    e = exc.value
    assert e.cause == "wall_penetration" and e.step == 1
    assert e.worst[0]["worst"][0][0] == top
    assert float(e.result.state.time) == 0.0


# ----------------------------------------------------------------------------- CLI summaries of the wall scenes


def _fake_result(scene, history):
    return types.SimpleNamespace(scene=scene, state=scene.state, history=history, stats={})


def test_summaries_are_registered():
    for name in ("sessile-drop", "spreading-drop", "hydrostatic-column"):
        assert name in cli.SUMMARIES


def test_sessile_summary_angle_is_the_late_mean_against_young():
    scene = sessile_drop(dx=DX, box_width=2.0, box_height=1.0, sigma_1w=1.0, sigma_2w=0.5)
    cap = scene.info["theory"]
    history = {"t": np.array([0.0, 1.0, 2.0, 3.0, 4.0]), "contact_angle": np.array([90.0, 100.0, 110.0, 118.0, 123.0]),
               "drop_height": np.full(5, cap["height"]), "base_width": np.full(5, 1.1 * cap["base"]),
               "kinetic_energy": np.array([[0.0, 0.0]] * 4 + [[2.5e-4, 1e-4]])}
    lines = cli.summary_lines(_fake_result(scene, history))
    text = "\n".join(lines)
    assert "measured 120.50°" in text and "Young's law 120.00°" in text  # mean over t >= 3: (118 + 123)/2
    assert "error +0.50°" in text and "mean over t = 3–4" in text
    assert "drop height" in text and "error +0.00 %" in text
    assert "base width" in text and "error +10.00 %" in text and "circular cap" in text
    assert "drop KE        0.00025" in text


def test_sessile_summary_reports_the_late_drift_of_the_angle():
    """The change of the mean angle from the third to the last quarter, against the records'
    fluctuation, says whether the run reached equilibrium."""
    scene = sessile_drop(dx=DX, box_width=2.0, box_height=1.0)
    t = np.linspace(0.0, 8.0, 17)  # quarters: t < 2, < 4, < 6, <= 8
    cap = scene.info["theory"]
    base = {"t": t, "drop_height": np.full(17, cap["height"]), "base_width": np.full(17, cap["base"]),
            "kinetic_energy": np.zeros((17, 2))}

    def drift_line(angle):
        lines = cli.summary_lines(_fake_result(scene, dict(base, contact_angle=angle)))
        return next(line for line in lines if line.startswith("angle drift"))

    # a steady spread at 0.4°/time: quarter means 4.75 and 7 apart in t, the last quarter's
    # records spread by 0.4 std(6, 6.5, ..., 8) = 0.28°
    relaxing = drift_line(95.0 - 0.4 * t)
    assert "-0.90° from the third to the last quarter, records ±0.28°" in relaxing
    assert "still relaxing" in relaxing
    assert "(steady)" in drift_line(90.0 + 0.01 * np.cos(t))
    # a settled contact line hopping by ±0.3° from record to record is steady, with a trend of
    # 0.05°/time hidden below its fluctuation as well
    hopping = 89.4 + 0.3 * (-1.0) ** np.arange(17)
    assert "(steady)" in drift_line(hopping) and "(steady)" in drift_line(hopping + 0.05 * t)
    # ... but not a trend of 0.4°/time under the same hopping (0.9° against ±0.4°)
    assert "still relaxing" in drift_line(hopping - 0.4 * t)


def test_spreading_summary_compares_with_the_exact_drop():
    scene = spreading_drop(dx=DX, box_width=4.0, box_height=1.5, eotvos=1.0)
    ref = scene.info["theory"]
    history = {"t": np.array([0.0, 1.0]), "contact_angle": np.array([90.0, 91.0]),
               "drop_height": np.array([1.0, 0.98 * ref["height"]]), "base_width": np.array([2.0, 2 * ref["half_width"]]),
               "kinetic_energy": np.array([[0.0, 0.0], [1e-3, 0.0]])}
    text = "\n".join(cli.summary_lines(_fake_result(scene, history)))
    # under gravity the angle is the outline fit of the final state, not the recorded circle fit
    # (its value is tested in test_shape_fit); no drift line, which would be the circle fit's
    assert "Young–Laplace outline fit" in text and "Young's law 90.00°" in text and "measured 91.00°" not in text
    assert "angle drift" not in text
    assert "exact 2-D drop (Eo = 1)" in text and "error -2.00 %" in text and "error +0.00 %" in text


def test_hydrostatic_summary_fits_the_pressure_slope():
    scene = hydrostatic_column()  # starts in the Tait-hydrostatic balance: dp/dy = −ρ g
    lines = cli.summary_lines(_fake_result(scene, {}))
    assert len(lines) == 1 and "theory −ρg = -1" in lines[0]
    slope = float(lines[0].split("dp/dy")[1].split()[0])
    assert slope == pytest.approx(-1.0, rel=0.01)
