"""sphjax.derivatives.slopes (sensitivity): autodiff through the window vs finite differences, forward == reverse,
the batched equilibrium stencil vs single runs, and the calibration loop."""
import math

import numpy as np
import pytest

import sphjax
from sphjax.derivatives import calibration
from sphjax.derivatives import slopes as sens

# A short window straight from the initial rectangle (no equilibration): 0.1 time units =
# 119 steps of the small sessile drop, f64. Short enough that the derivative is not chaotic.
T_END, WINDOW = 0.1, 0.1


@pytest.fixture(scope="module")
def scene():
    return sphjax.scenes.sessile_drop(dx=1 / 15, box_width=2.0, box_height=1.0, sigma_1w=0.5, sigma_2w=0.5)


@pytest.fixture(scope="module")
def forward(scene):
    return sens.sensitivity(scene, T_END, method="window", window=WINDOW, mode="forward")


@pytest.mark.validation
@pytest.mark.slow
def test_forward_equals_reverse(scene, forward):
    angle_r, grads_r = sens.sensitivity(scene, T_END, method="window", window=WINDOW, mode="reverse")
    angle_f, grads_f = forward
    assert angle_r == pytest.approx(angle_f, rel=1e-12)
    for name in ("sigma_1w", "sigma_2w"):
        assert grads_r[name] == pytest.approx(grads_f[name], rel=1e-8, abs=1e-10)


@pytest.mark.slow
def test_autodiff_matches_central_differences(scene, forward):
    angle_f, grads_f = forward
    angle_d, grads_d = sens.finite_difference(scene, T_END, method="window", window=WINDOW, step=1e-6)
    assert angle_d == pytest.approx(angle_f, rel=1e-12)
    for name in ("sigma_1w", "sigma_2w"):
        assert abs(grads_f[name]) > 1e-3  # a real signal, not 0 == 0
        assert grads_f[name] == pytest.approx(grads_d[name], rel=1e-4, abs=1e-6)


@pytest.mark.slow
def test_equilibrium_stencil_equals_single_runs(scene):
    """The batched stencil (one vmapped window for σ¹ʷ ± δ) gives the central difference that
    two separate single-member windows give, to round-off."""
    delta = 0.1
    angle, grads, info = sens.sensitivity(scene, T_END, wrt="sigma_1w", method="equilibrium", window=WINDOW,
                                          delta=delta, points=3, return_info=True)
    assert info["method"] == "equilibrium" and len(info["members"]) == 3
    angle_d, grads_d = sens.finite_difference(scene, T_END, wrt="sigma_1w", method="window", window=WINDOW,
                                              step=delta)
    assert angle == pytest.approx(angle_d, abs=1e-9)
    assert grads["sigma_1w"] == pytest.approx(grads_d["sigma_1w"], rel=1e-7, abs=1e-8)


@pytest.mark.parametrize("kwargs, error, match", [
    ({"wrt": "chi"}, ValueError, "not a surface tension"),
    ({"wrt": ("sigma_1w", "sigma_1w")}, ValueError, "duplicate"),
    ({"mode": "sideways"}, ValueError, "mode"),
    ({"method": "magic"}, ValueError, "method"),
    ({"window": 5.0}, ValueError, "no equilibration"),
    ({"average": 0.0}, ValueError, "average"),
    ({"delta": -0.1}, ValueError, "delta"),
])
def test_bad_arguments(scene, kwargs, error, match):
    with pytest.raises(error, match=match):
        sens.sensitivity(scene, 1.0, **kwargs)


def test_calibrate_loop_reaches_target(scene, monkeypatch):
    """The optimiser logic on a synthetic θ(σ¹ʷ) (the simulation replaced by a smooth model with
    Young-like slope and an offset): Gauss–Newton + secant lands within tol in a few steps, the
    updates are clipped, and the history is complete."""
    def theta(s1w):
        return 90.0 + 50.0 * (s1w - 0.5) + 3.0 * (s1w - 0.5) ** 2 + 2.0

    def fake_sensitivity(current, t_end, wrt, return_state=False, return_info=False, **kw):
        s = float(current.params.sigma_1w)
        return (theta(s), {"sigma_1w": 45.0}, current.state.replace(time=current.state.time * 0 + t_end),
                {"noise": 0.0})

    def fake_measure(current, t_end, state=None, **kw):
        return theta(float(current.params.sigma_1w)), state.replace(time=state.time * 0 + t_end), 0.0

    monkeypatch.setattr(calibration, "sensitivity", fake_sensitivity)
    monkeypatch.setattr(calibration, "measure", fake_measure)
    fit = calibration.calibrate(scene, 120.0, wrt="sigma_1w", steps=15, tol=0.1)
    assert fit.converged and abs(fit.angle - 120.0) < 0.1
    values = fit.history["values"]["sigma_1w"]
    assert len(values) == len(fit.history["angle"]) == len(fit.history["loss"]) <= 16
    assert max(abs(b - a) for a, b in zip(values, values[1:])) <= 0.25 + 1e-12  # clipped steps
    assert fit.young["sigma_1w"] == pytest.approx(0.5 - math.cos(math.radians(120.0)))
    assert np.all(np.diff(fit.history["time"]) > 0)  # warm starts: time goes on


def test_stencil_slope_is_least_squares():
    rows, which = sens.stencil(("sigma_1w", "sigma_2w"), [0.5, 0.5], 0.2, 5)
    assert rows.shape == (9, 2)  # centre + 4 offsets per name
    np.testing.assert_allclose(sorted(rows[1:5, 0]), [0.3, 0.4, 0.6, 0.7])
    assert np.all(rows[1:5, 1] == 0.5) and np.all(rows[5:, 0] == 0.5)


def test_calibrate_rejects_bad_target(scene):
    with pytest.raises(ValueError, match="target_angle"):
        calibration.calibrate(scene, 190.0)
