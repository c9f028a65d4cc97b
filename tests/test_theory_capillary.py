"""Tests of the 2-D slot's capillary-rise references in sphjax.theory: the raised area, the
Young–Laplace meniscus and Bosanquet's rise h(t), each against a closed form or a limit."""
import math

import numpy as np
import pytest
from scipy import integrate

from sphjax import theory

GAP = 0.5


def _g(bond, sigma=1.0, delta_rho=1.0):
    """Gravity of the Bond number Bo = d² Δρ g/σ of the slot."""
    return bond * sigma / (delta_rho * GAP**2)


# ----------------------------------------------------------------------------- raised area


def test_rise_area_closed_form_and_sign():
    # 2 σ cos θ/(Δρ g): σ = 0.7, Δρ = 0.9, g = 2 at θ = 60° gives 0.7/1.8
    assert theory.capillary_rise_area(0.7, 60.0, 0.9, 2.0) == pytest.approx(0.7 / 1.8, rel=1e-14)
    assert theory.capillary_rise_area(0.7, 120.0, 0.9, 2.0) == pytest.approx(-0.7 / 1.8, rel=1e-14)
    assert theory.capillary_rise_area(1.0, 90.0, 1.0, 1.0) == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("bad", [dict(sigma=0.0), dict(theta_deg=180.0), dict(delta_rho=-1.0), dict(g=0.0)])
def test_rise_area_rejects(bad):
    args = dict(sigma=1.0, theta_deg=60.0, delta_rho=1.0, g=1.0, **{})
    args.update(bad)
    with pytest.raises(ValueError, match=next(iter(bad))):
        theory.capillary_rise_area(**args)


# ----------------------------------------------------------------------------- meniscus


@pytest.mark.parametrize("theta", [30.0, 60.0, 120.0, 150.0])
@pytest.mark.parametrize("bond", [0.01, 0.5, 1.0, 10.0])
def test_meniscus_area_is_the_force_balance(theta, bond):
    m = theory.slot_meniscus(GAP, theta, 1.0, 1.0, _g(bond), n=2001)
    expected = theory.capillary_rise_area(1.0, theta, 1.0, _g(bond))
    assert m["x"][0] == pytest.approx(-GAP / 2, abs=1e-9) and m["x"][-1] == pytest.approx(GAP / 2, abs=1e-9)
    # the area of the returned profile, integrated here independently of the solver's own
    assert integrate.simpson(m["y"], x=m["x"]) == pytest.approx(expected, rel=1e-6)
    assert m["area"] == pytest.approx(expected, rel=1e-9)
    assert m["mean_height"] == pytest.approx(expected / GAP, rel=1e-9)
    assert m["bond"] == pytest.approx(bond, rel=1e-12)


@pytest.mark.parametrize("theta", [30.0, 60.0, 120.0])
@pytest.mark.parametrize("bond", [0.1, 1.0, 5.0])
def test_meniscus_solves_young_laplace(theta, bond):
    g = _g(bond)
    m = theory.slot_meniscus(GAP, theta, 1.0, 1.0, g, n=4001)
    x, y = m["x"], m["y"]
    lc2 = 1.0 / g
    # σ κ = Δρ g y with κ = y''/(1 + y'²)^(3/2) (central differences; the ψ grid is denser at the centre)
    dy = np.gradient(y, x)
    kappa = np.gradient(dy, x) / (1 + dy**2) ** 1.5
    inner = slice(10, -10)
    assert np.allclose(kappa[inner], y[inner] / lc2, rtol=2e-3, atol=2e-3 * abs(m["wall_height"]) / lc2)
    # the contact angle at each wall: slope cot θ at x = d/2 (tan ψ_w), −cot θ at −d/2
    slope = 1.0 / math.tan(math.radians(theta))
    assert dy[-1] == pytest.approx(slope, rel=2e-2) and dy[0] == pytest.approx(-slope, rel=2e-2)
    # the first integral: y_w² = y0² + 2 l_c² (1 − sin θ), with the sign of the rise
    y0, yw = m["centre_height"], m["wall_height"]
    assert yw**2 == pytest.approx(y0**2 + 2 * lc2 * (1 - math.sin(math.radians(theta))), rel=1e-8)
    assert np.sign(y0) == np.sign(yw) == np.sign(math.cos(math.radians(theta)))


@pytest.mark.parametrize("theta", [30.0, 60.0, 75.0])
def test_meniscus_small_bond_is_a_circular_arc(theta):
    bond = 1e-4
    m = theory.slot_meniscus(GAP, theta, 1.0, 1.0, _g(bond), n=401)
    th = math.radians(theta)
    R = GAP / (2 * math.cos(th))
    # centre height from the area 2 l_c² cos θ: the rectangle d y0 plus the arc's segment above y0
    segment = 2 * R**2 * math.cos(th) - R**2 * (math.cos(th) * math.sin(th) + math.pi / 2 - th)
    y0 = (2 * math.cos(th) * GAP**2 / bond - segment) / GAP
    assert m["centre_height"] == pytest.approx(y0, abs=1e-3 * GAP)
    arc = y0 + R - np.sqrt(R**2 - m["x"] ** 2)
    assert np.max(np.abs(m["y"] - arc)) < 1e-3 * GAP
    assert m["wall_height"] - m["centre_height"] == pytest.approx(R * (1 - math.sin(th)), rel=1e-3)


@pytest.mark.parametrize("theta", [30.0, 60.0, 120.0])
def test_meniscus_wide_slot_tends_to_the_single_plate(theta):
    g = _g(400.0)  # d = 20 l_c
    lc = 1.0 / math.sqrt(g)
    m = theory.slot_meniscus(GAP, theta, 1.0, 1.0, g)
    single = lc * math.sqrt(2 * (1 - math.sin(math.radians(theta))))
    assert abs(m["wall_height"]) == pytest.approx(single, rel=1e-6)
    assert abs(m["centre_height"]) < 1e-3 * lc


def test_meniscus_flat_at_90_and_mirror_symmetric():
    flat = theory.slot_meniscus(GAP, 90.0, 1.0, 1.0, _g(0.5))
    assert np.all(flat["y"] == 0.0) and flat["area"] == 0.0
    rise, dip = (theory.slot_meniscus(GAP, t, 1.0, 1.0, _g(0.5)) for t in (60.0, 120.0))
    assert np.allclose(dip["y"], -rise["y"], rtol=1e-12, atol=0.0)
    assert rise["area"] > 0 > dip["area"]


def test_meniscus_rejects():
    with pytest.raises(ValueError, match="gap"):
        theory.slot_meniscus(0.0, 60.0, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="theta_deg"):
        theory.slot_meniscus(GAP, 0.0, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="n must"):
        theory.slot_meniscus(GAP, 60.0, 1.0, 1.0, 1.0, n=100)


# ----------------------------------------------------------------------------- Bosanquet


@pytest.mark.parametrize("theta", [60.0, 120.0])
def test_bosanquet_reaches_the_equilibrium_height(theta):
    # a heavy liquid under a light, less viscous ambient; the slot dips 0.5 into the reservoir
    t = np.array([0.0, 400.0])
    kw = dict(depth=1.5, rho_ambient=0.1, eta_ambient=0.02, length=3.0)
    h = theory.bosanquet_slot(t, GAP, theta, 1.0, 1.0, 0.1, 2.0, **kw)
    h_eq = theory.capillary_rise_area(1.0, theta, 0.9, 2.0) / GAP
    assert h[-1] == pytest.approx(h_eq, rel=1e-6)
    assert np.sign(h[-1]) == np.sign(math.cos(math.radians(theta)))


def test_bosanquet_viscous_limit_is_lucas_washburn():
    # no gravity, viscous time ρ d²/(12 η) = 1/480 ≪ t: h² − h0² = σ cos θ d t/(3 η)
    t = np.linspace(0.0, 10.0, 11)
    h = theory.bosanquet_slot(t, GAP, 60.0, 1.0, 1.0, 10.0, 0.0, h0=0.01)
    lw = theory.lucas_washburn_slot(t, GAP, 60.0, 1.0, 10.0, h0=0.01)
    assert np.allclose(h[1:], lw[1:], rtol=5e-3)
    assert np.allclose(lw**2 - 0.01**2, 0.5 * GAP * t / 30.0, rtol=1e-12)
    # with an immersed length D the column is D + h
    h_d = theory.bosanquet_slot(t, GAP, 60.0, 1.0, 1.0, 10.0, 0.0, depth=0.3)
    assert np.allclose(h_d[1:], theory.lucas_washburn_slot(t, GAP, 60.0, 1.0, 10.0, depth=0.3)[1:], rtol=5e-3)


def test_bosanquet_inertial_start():
    # no gravity, t ≪ ρ d²/(12 η) ≈ 21: from rest, d(h ḣ)/dt = 2σ cos θ/(ρ d) ⇒ h² = h0² + (2σ cos θ/(ρ d)) t²
    t = np.linspace(0.0, 0.1, 6)
    h = theory.bosanquet_slot(t, GAP, 60.0, 1.0, 1.0, 1e-3, 0.0, h0=0.01)
    assert np.allclose(h**2 - 0.01**2, 2 * 0.5 / GAP * t**2, rtol=1e-2)


def test_bosanquet_viscous_gravity_closed_form():
    # no inertia: 12 η h ḣ/d² = Δρ g (h_eq − h) ⇒ t = (12 η/(Δρ g d²)) [h0 − h − h_eq ln((h_eq − h)/(h_eq − h0))]
    eta, g, h0 = 1.0, _g(0.5), 0.01  # time scale 12 η/(Δρ g d²) = 24, viscous time ρ d²/(12 η) = 1/48
    h_eq = theory.capillary_rise_area(1.0, 60.0, 1.0, g) / GAP
    t = np.linspace(5.0, 100.0, 12)
    h = theory.bosanquet_slot(np.concatenate([[0.0], t]), GAP, 60.0, 1.0, 1.0, eta, g, h0=h0)[1:]
    assert np.all(h < h_eq) and h[-1] > 0.9 * h_eq
    t_of_h = 12 * eta / (g * GAP**2) * (h0 - h - h_eq * np.log((h_eq - h) / (h_eq - h0)))
    assert np.allclose(t_of_h, t, rtol=1e-2)


def test_bosanquet_rejects():
    t = np.linspace(0.0, 1.0, 3)
    with pytest.raises(ValueError, match="h0"):
        theory.bosanquet_slot(t, GAP, 60.0, 1.0, 1.0, 0.1, 1.0)  # no column: D + h0 = 0
    with pytest.raises(ValueError, match="length"):
        theory.bosanquet_slot(t, GAP, 60.0, 1.0, 1.0, 0.1, 1.0, h0=0.1, rho_ambient=0.1)
    with pytest.raises(ValueError, match="leaves the slot"):  # a depression of 1.1 below a slot 0.5 deep
        theory.bosanquet_slot(np.array([0.0, 50.0]), GAP, 120.0, 1.0, 1.0, 0.1, 2.0, depth=0.5)
    with pytest.raises(ValueError, match="t must"):
        theory.bosanquet_slot(t[::-1], GAP, 60.0, 1.0, 1.0, 0.1, 1.0, h0=0.1)
    with pytest.raises(ValueError, match="theta_deg"):
        theory.lucas_washburn_slot(t, GAP, 120.0, 1.0, 0.1)
