"""sphjax.engine: the drivers are one scan driver, so they agree with each other bit for bit;
the one growth rule and re-allocation loop; the measurement noise and the calibration's stop."""
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import sphjax
from sphjax.derivatives import calibration, window
from sphjax.engine import make_rollout, neighbour_lists, prepare, rollout

FIELDS = ("position", "velocity", "acceleration", "density", "pressure", "time")
N_STEPS, N_RECORDS = 40, 4


@pytest.fixture(scope="module")
def scene():
    return sphjax.scenes.sessile_drop(dx=1 / 10, box_width=2.0, box_height=1.0)


@pytest.fixture(scope="module")
def simulated(scene):
    return sphjax.simulate(scene, N_STEPS * float(scene.params.dt), n_records=N_RECORDS, progress=False)


def _assert_same_state(a, b, atol=0.0):
    for field in FIELDS:
        x, y = np.asarray(getattr(a, field)), np.asarray(getattr(b, field))
        if atol == 0.0:
            np.testing.assert_array_equal(x, y, err_msg=field)
        else:
            np.testing.assert_allclose(x, y, rtol=0, atol=atol * max(1.0, np.abs(y).max()), err_msg=field)


@pytest.fixture(scope="module")
def rolled(scene):
    state, nbrs = prepare(scene)
    roll = jax.jit(make_rollout(scene.model, N_STEPS, chunk=N_STEPS // N_RECORDS, checkpoint=True))
    return roll(state, nbrs, scene.particles, scene.params)


@pytest.mark.slow
def test_rollouts_agree_bit_for_bit(scene, rolled):
    """The pure rollout is the same steps however it is chunked and checkpointed, and the host
    driver `rollout.run` is it: the same state after N steps, bit for bit."""
    final, _, aux = rolled
    assert not bool(aux["overflow"])
    state, nbrs = prepare(scene)
    plain = jax.jit(make_rollout(scene.model, N_STEPS, chunk=N_STEPS, checkpoint=False))
    _assert_same_state(plain(state, nbrs, scene.particles, scene.params)[0], final)
    _assert_same_state(rollout.run(scene, N_STEPS, chunk=7)[0], final)


@pytest.mark.slow
def test_guarded_chunks_equal_the_rollout_to_round_off(scene, simulated, rolled):
    """simulate's chunks are the same scan with the failure guard; the guard's select changes how
    XLA fuses the step, so the states agree to round-off (not to the bit), with the same rebuilds."""
    final, _, aux = rolled
    assert simulated.stats["steps"] == N_STEPS
    assert int(aux["rebuilds"]) == simulated.stats["rebuilds"]
    _assert_same_state(final, simulated.state, atol=1e-10)


@pytest.mark.slow
def test_measured_window_equals_simulate(scene, simulated):
    """`window.measure` with no equilibration runs the window from the scene's state: its final
    state is simulate's (to round-off), its angle the mean of the same steps' contact angles and
    its noise their standard error."""
    dt = float(scene.params.dt)
    angle, final, se = window.measure(scene, N_STEPS * dt, window=N_STEPS * dt, average=1.0, chunk=10)
    _assert_same_state(final, simulated.state, atol=1e-10)
    samples = simulated.history["contact_angle"][1:]  # simulate's records fall on the same steps
    assert angle == pytest.approx(float(np.mean(samples)), rel=1e-9)
    assert se == pytest.approx(float(np.std(samples, ddof=1) / math.sqrt(len(samples))), rel=1e-6)


# ----------------------------------------------------------------------------- the growth rule


class _List:
    def __init__(self, capacity):
        self.idx = np.zeros((3, capacity), np.int32)


def test_one_growth_rule_and_reallocation_loop():
    """with_room redoes the work with extra = max(8, K // 4) · k (k counted over the run) and
    gives up after MAX_REALLOCATIONS in a row."""
    asked = []

    def reallocate(extra):
        asked.append(extra)
        return _List(40 + extra)

    outcomes = iter([True, True, False])
    out, nbrs, k = neighbour_lists.with_room(lambda nb: nb, _List(40), reallocate,
                                             overflowed=lambda out, k: next(outcomes), reallocations=1)
    assert k == 2 and asked == [10 * 2, 15 * 3] and nbrs.idx.shape[1] == 40 + 45
    assert neighbour_lists.extra_capacity(_List(8), 1) == 8  # at least 8 slots
    with pytest.raises(neighbour_lists.NeighbourOverflow, match="overflowed"):
        neighbour_lists.with_room(lambda nb: nb, _List(40), lambda extra: _List(40 + extra),
                                  overflowed=lambda out, k: True)


# ----------------------------------------------------------------------------- noise and calibration


def test_noise_is_the_standard_error_of_the_averaged_samples():
    samples = np.array([10.0, 20.0, 1.0, 2.0, 3.0, 4.0])
    tail = samples[3:]  # the last half
    assert float(window.window_average(jnp.asarray(samples), 0.5)) == pytest.approx(tail.mean())
    assert window.noise(samples, 0.5) == pytest.approx(np.std(tail, ddof=1) / math.sqrt(3))
    assert math.isnan(window.noise(samples, 0.1))  # one sample: no estimate


def _fake_window(monkeypatch, theta, noise, slope=45.0):
    calls = []

    def fake_sensitivity(current, t_end, wrt, return_state=False, return_info=False, **kw):
        calls.append(kw)
        return (theta(float(current.params.sigma_1w)), {"sigma_1w": slope},
                current.state.replace(time=current.state.time * 0 + t_end), {"noise": noise})

    def fake_measure(current, t_end, state=None, **kw):
        return theta(float(current.params.sigma_1w)), state.replace(time=state.time * 0 + t_end), noise

    monkeypatch.setattr(calibration, "sensitivity", fake_sensitivity)
    monkeypatch.setattr(calibration, "measure", fake_measure)
    return calls


def test_calibrate_stops_inside_the_noise(scene, monkeypatch):
    """θ(σ) = 90 + 50 (σ − σ₀) + a constant 1.5° bias the slope does not see: with SE = 1°, the
    iteration stops once |θ − θ*| < 2 SE, and with noise_level=0 it goes on to tol."""
    s0 = float(scene.params.sigma_1w)

    def theta(s):
        return 90.0 + 50.0 * (s - s0) + 1.5 * math.tanh(10 * (s - s0))

    _fake_window(monkeypatch, theta, noise=1.0, slope=50.0)
    fit = calibration.calibrate(scene, 100.0, wrt="sigma_1w", steps=10, tol=0.01)
    assert fit.converged and 0.01 <= abs(fit.angle - 100.0) < 2.0 and fit.noise == 1.0
    assert fit.history["noise"] == [1.0] * len(fit.history["angle"])
    strict = calibration.calibrate(scene, 100.0, wrt="sigma_1w", steps=10, tol=0.01, noise_level=0.0)
    assert strict.converged and abs(strict.angle - 100.0) < 0.01
    assert len(strict.history["angle"]) > len(fit.history["angle"])


def test_calibrate_autodiff_slope_is_forward_mode_through_the_window(scene, monkeypatch):
    calls = _fake_window(monkeypatch, lambda s: 90.0 + 50.0 * (s - 0.3), noise=0.1, slope=50.0)
    fit = calibration.calibrate(scene, 100.0, wrt="sigma_1w", steps=5, slope="autodiff", tol=0.01)
    assert fit.converged
    assert len(calls) == len(fit.history["angle"])  # one derivative run per step, no secants
    assert all(c["method"] == "window" and c["mode"] == "forward" for c in calls)


def test_defaults_are_named_constants():
    import inspect

    from sphjax.derivatives import slopes
    assert inspect.signature(slopes.sensitivity).parameters["method"].default == slopes.DEFAULT_METHOD
    assert inspect.signature(calibration.calibrate).parameters["slope"].default == calibration.DEFAULT_SLOPE
    assert slopes.DEFAULT_METHOD in slopes.METHODS and calibration.DEFAULT_SLOPE in calibration.SLOPES
