"""Tests of the analytical references in sphjax.theory (docs/method.md §7.1, §10.2–10.7)."""
import math

import numpy as np
import pytest
from scipy import integrate

from sphjax import theory

# ----------------------------------------------------------------------------- Young


@pytest.mark.parametrize("sigmas, expected", [((1.0, 0.0, 0.0), 90.0),
                                              ((1.0, 1.0, 0.5), 120.0),
                                              ((1.0, 0.5, 1.0), 60.0)])
def test_young_angle_paper_cases(sigmas, expected):
    assert theory.young_angle(*sigmas) == pytest.approx(expected, abs=1e-12)


def test_young_angle_rejects_no_equilibrium():
    with pytest.raises(ValueError, match="sigma_12"):
        theory.young_angle(1.0, 0.0, 1.5)
    with pytest.raises(ValueError, match="sigma_12"):
        theory.young_angle(0.0, 0.0, 0.0)


@pytest.mark.parametrize("sigmas", [(1.0, 1.0, 0.5), (1.0, 0.5, 1.0), (2.0, 0.3, 0.1), (0.7, 0.0, 0.0)])
def test_young_angle_derivatives_match_finite_differences(sigmas):
    derivs = theory.young_angle_derivatives(*sigmas)
    h = 1e-6
    for index, name in enumerate(("sigma_12", "sigma_1w", "sigma_2w")):
        up, down = list(sigmas), list(sigmas)
        up[index] += h
        down[index] -= h
        fd = (theory.young_angle(*up) - theory.young_angle(*down)) / (2 * h)
        assert derivs[name] == pytest.approx(fd, rel=1e-6, abs=1e-8)
    # more wall tension on the drop side makes the drop less wetting
    assert derivs["sigma_1w"] > 0 > derivs["sigma_2w"]


# ----------------------------------------------------------------------------- caps


@pytest.mark.parametrize("theta, expected", [
    (60.0, dict(R=0.90227, height=0.45113, base=1.56277, max_width=1.56277, laplace=1.10832)),
    (90.0, dict(R=0.56419, height=0.56419, base=1.12838, max_width=1.12838, laplace=1.77245)),
    (120.0, dict(R=0.44478, height=0.66717, base=0.77039, max_width=0.88956, laplace=2.24829)),
])
def test_circular_cap_method_table(theta, expected):
    cap = theory.circular_cap(0.5, theta)
    for key, value in expected.items():
        assert cap[key] == pytest.approx(value, rel=1e-4), key


@pytest.mark.parametrize("theta", [30.0, 60.0, 90.0, 120.0, 150.0])
def test_circular_cap_geometry(theta):
    area = 0.5
    cap = theory.circular_cap(area, theta)
    R, yc = cap["R"], cap["centre_height"]
    # area above the wall (y > 0) of the circle of radius R centred at height yc
    chord = lambda y: 2.0 * math.sqrt(max(R * R - (y - yc) ** 2, 0.0))
    numeric = integrate.quad(chord, 0.0, cap["height"], epsabs=1e-13, epsrel=1e-12)[0]
    assert numeric == pytest.approx(area, rel=1e-9)
    assert chord(0.0) == pytest.approx(cap["base"], rel=1e-12)
    assert math.degrees(2 * math.atan(cap["height"] / cap["half_width"])) == pytest.approx(theta, rel=1e-12)
    assert cap["laplace"] == pytest.approx(theory.laplace_jump(1.0, R), rel=1e-14)


@pytest.mark.parametrize("theta", [45.0, 90.0, 135.0])
def test_spherical_cap(theta):
    volume = 0.3
    cap = theory.spherical_cap(volume, theta)
    R, yc = cap["R"], cap["centre_height"]
    disc = lambda y: math.pi * (R * R - (y - yc) ** 2)
    assert integrate.quad(disc, 0.0, cap["height"])[0] == pytest.approx(volume, rel=1e-10)
    assert cap["laplace"] == pytest.approx(theory.laplace_jump(1.0, R, dim=3), rel=1e-14)
    hemisphere = theory.spherical_cap(2 * math.pi / 3, 90.0)
    assert hemisphere["R"] == pytest.approx(1.0, rel=1e-12)


def test_paper_eq10_is_the_cap_of_a_semicircle():
    for theta in (30.0, 90.0, 150.0):
        cap = theory.circular_cap(math.pi / 2, theta)
        assert theory.cap_height_small_eotvos(1.0, theta) == pytest.approx(cap["height"], rel=1e-12)
    assert theory.cap_height_small_eotvos(2.0, 90.0) == pytest.approx(2.0, rel=1e-12)


def test_puddle_height():
    # l_c = sqrt(2/(0.5*4)) = 1, theta = 60 -> e = 2 sin 30 = 1
    assert theory.puddle_height(2.0, 0.5, 4.0, 60.0) == pytest.approx(1.0, rel=1e-12)


# ----------------------------------------------------------------------------- sessile drop


@pytest.mark.parametrize("eotvos, ratio, half_width", [
    (0.001, 0.999863, 1.000149), (0.1, 0.986591, 1.014694), (1.0, 0.883465, 1.134567),
    (5.0, 0.607516, 1.556791), (10.0, 0.446101, 1.979804), (20.0, 0.316225, 2.641761)])
def test_sessile_drop_method_table(eotvos, ratio, half_width):
    drop = theory.sessile_drop_2d(eotvos, 90.0)
    assert drop["height"] / theory.cap_height_small_eotvos(1.0, 90.0) == pytest.approx(ratio, rel=1e-5)
    assert theory.sessile_drop_height_ratio(eotvos, 90.0) == pytest.approx(ratio, rel=1e-5)
    assert drop["half_width"] == pytest.approx(half_width, rel=1e-5)
    assert drop["area"] == pytest.approx(math.pi / 2, rel=1e-10)


def _shoot_in_arc_length(kappa0, eotvos, theta_deg):
    """Independent check: integrate the Young–Laplace ODE in arc length, stop at φ = θ."""
    theta = math.radians(theta_deg)

    def rhs(s, y):
        x, z, phi, _ = y
        return [math.cos(phi), math.sin(phi), kappa0 + eotvos * z, 2 * x * math.sin(phi)]

    event = lambda s, y: y[2] - theta
    event.terminal = True
    sol = integrate.solve_ivp(rhs, [0.0, 50.0], [0.0, 0.0, 0.0, 0.0], events=event,
                              rtol=1e-11, atol=1e-13, method="DOP853")
    x, z, _, area = sol.y_events[0][0]
    return z, x, area


@pytest.mark.parametrize("eotvos, theta", [(1.0, 90.0), (3.0, 60.0), (2.0, 135.0)])
def test_sessile_drop_agrees_with_arc_length_ode(eotvos, theta):
    drop = theory.sessile_drop_2d(eotvos, theta)
    e, a, area = _shoot_in_arc_length(drop["apex_curvature"], eotvos, theta)
    assert drop["height"] == pytest.approx(e, rel=1e-8)
    assert drop["half_width"] == pytest.approx(a, rel=1e-8)
    assert area == pytest.approx(math.pi / 2, rel=1e-8)


def test_sessile_drop_tends_to_puddle_at_large_eotvos():
    for theta in (90.0, 30.0, 150.0):
        drop = theory.sessile_drop_2d(100.0, theta)
        assert drop["height"] == pytest.approx(theory.puddle_height(1.0, 100.0, 1.0, theta), rel=1e-3)
        assert drop["area"] == pytest.approx(math.pi / 2, rel=1e-10)
        assert 0.0 < drop["apex_curvature"] < 1e-10


@pytest.mark.parametrize("theta", [60.0, 90.0, 120.0])
def test_sessile_drop_tends_to_circular_cap_at_small_eotvos(theta):
    cap = theory.circular_cap(math.pi / 2, theta)
    drop = theory.sessile_drop_2d(1e-4, theta)
    assert drop["height"] == pytest.approx(cap["height"], rel=1e-4)
    assert drop["half_width"] == pytest.approx(cap["half_width"], rel=1e-4)
    assert drop["apex_curvature"] == pytest.approx(cap["laplace"], rel=1e-4)
    # gravity flattens the drop
    assert drop["height"] < cap["height"] and drop["half_width"] > cap["half_width"]


def test_sessile_drop_scales_with_R0():
    unit, scaled = theory.sessile_drop_2d(2.0, 75.0), theory.sessile_drop_2d(2.0, 75.0, R0=3.0)
    assert scaled["height"] == pytest.approx(3.0 * unit["height"], rel=1e-12)
    assert scaled["half_width"] == pytest.approx(3.0 * unit["half_width"], rel=1e-12)
    assert scaled["area"] == pytest.approx(9.0 * unit["area"], rel=1e-12)
    assert scaled["apex_curvature"] == pytest.approx(unit["apex_curvature"] / 3.0, rel=1e-12)


@pytest.mark.parametrize("eotvos, theta", [(1.0, 90.0), (10.0, 60.0), (2.0, 135.0)])
def test_sessile_drop_profile_closes_on_the_drop(eotvos, theta):
    drop = theory.sessile_drop_2d(eotvos, theta)
    x, y = theory.sessile_drop_2d_profile(eotvos, theta, n=4000)
    assert (x[0], y[0]) == pytest.approx((0.0, drop["height"]), abs=1e-12)
    assert (x[-1], y[-1]) == pytest.approx((drop["half_width"], 0.0), abs=1e-7)
    area = 2.0 * abs(np.trapezoid(x, y))  # 2 ∫ x dy over the right half
    assert area == pytest.approx(math.pi / 2, rel=1e-5)


def test_sessile_drop_profile_is_the_circular_cap_at_small_eotvos():
    cap = theory.circular_cap(math.pi / 2, 120.0)
    x, y = theory.sessile_drop_2d_profile(1e-5, 120.0)
    centre_y = -cap["R"] * math.cos(math.radians(120.0))
    assert np.hypot(x, y - centre_y) == pytest.approx(np.full_like(x, cap["R"]), rel=2e-5)


def test_sessile_drop_input_validation():
    with pytest.raises(ValueError, match="eotvos"):
        theory.sessile_drop_2d(0.0)
    with pytest.raises(ValueError, match="theta_deg"):
        theory.sessile_drop_2d(1.0, 180.0)
    with pytest.raises(ValueError, match="n must be"):
        theory.sessile_drop_2d_profile(1.0, 90.0, n=1)
    with pytest.raises(ValueError, match="area"):
        theory.circular_cap(-1.0, 90.0)


# ----------------------------------------------------------------------------- Lamb, waves, hydrostatics


def test_lamb_pysph_oscillating_rod():
    omega = theory.lamb_frequency(2, 1.0, 0.2, 1.0, 1.0, dim=2)
    assert omega == pytest.approx(19.365, rel=1e-3)
    assert 2 * math.pi / omega == pytest.approx(0.3245, rel=1e-3)
    assert theory.lamb_damping(2, 0.05, 0.2, dim=2) == pytest.approx(5.0, rel=1e-12)


@pytest.mark.parametrize("n", [2, 3, 5])
def test_lamb_rayleigh_limit_3d(n):
    sigma, R, rho = 0.7, 1.3, 2.0
    omega = theory.lamb_frequency(n, sigma, R, rho, 0.0, dim=3)
    assert omega ** 2 == pytest.approx(n * (n - 1) * (n + 2) * sigma / (rho * R ** 3), rel=1e-12)
    assert theory.lamb_damping(n, 0.1, R, dim=3) == pytest.approx((n - 1) * (2 * n + 1) * 0.1 / R ** 2)


def test_lamb_rejects_bad_mode():
    with pytest.raises(ValueError, match="mode n"):
        theory.lamb_frequency(1, 1.0, 1.0, 1.0, 1.0)


def test_capillary_wave():
    k, sigma, rho_1, rho_2 = 2 * math.pi / 0.5, 0.3, 1.0, 0.1
    deep = theory.capillary_wave_frequency(k, sigma, rho_1, rho_2)
    assert deep ** 2 == pytest.approx(sigma * k ** 3 / (rho_1 + rho_2), rel=1e-12)
    assert theory.capillary_wave_frequency(k, sigma, rho_1, rho_2, 50.0, 50.0) == pytest.approx(deep, rel=1e-12)
    shallow = theory.capillary_wave_frequency(k, sigma, rho_1, rho_2, 0.05, math.inf)
    expected = sigma * k ** 3 / (rho_1 / math.tanh(k * 0.05) + rho_2)
    assert shallow ** 2 == pytest.approx(expected, rel=1e-12)
    assert shallow < deep
    ks = np.array([1.0, 2.0, 4.0])
    assert np.allclose(theory.capillary_wave_frequency(ks, 1.0, 1.0, 1.0) ** 2, ks ** 3 / 2.0)


def test_hydrostatic_pressure():
    y = np.array([0.0, 0.5, 2.0])
    p = theory.hydrostatic_pressure(y, 1000.0, 9.81, 2.0, chi=5.0)
    assert np.allclose(p, 1000.0 * 9.81 * (2.0 - y) + 5.0)
    assert theory.hydrostatic_pressure(2.0, 1.0, 1.0, 2.0) == 0.0


def test_laplace_jump():
    assert theory.laplace_jump(2.0, 0.5) == pytest.approx(4.0)
    assert theory.laplace_jump(2.0, 0.5, dim=3) == pytest.approx(8.0)
    with pytest.raises(ValueError, match="dim"):
        theory.laplace_jump(1.0, 1.0, dim=4)
