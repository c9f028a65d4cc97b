"""Tests of the quintic spline kernel (docs/method.md §1).

Every reference number here is either an exact mathematical identity (normalisation,
F·r = dW/dr, finite-difference derivative) or a check value of docs/method.md §1, which we
re-derived independently while writing these tests.
"""
import itertools
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import integrate, optimize

import sphjax  # noqa: F401  (enables float64 in JAX)
from sphjax import kernels

DIMS = (1, 2, 3)
# α_d h^d of docs/method.md §1, written out independently of kernels.py.
ALPHA = {1: 1.0 / 120.0, 2: 7.0 / (478.0 * math.pi), 3: 1.0 / (120.0 * math.pi)}
# Surface of the unit sphere in d dimensions (1-D: the two points ±1).
SPHERE = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}


def w_of(r, h, dim):
    return np.asarray(kernels.quintic_w(np.asarray(r, dtype=np.float64), h, dim))


def dwdr_of(r, h, dim):
    return np.asarray(kernels.quintic_dwdr(np.asarray(r, dtype=np.float64), h, dim))


def f_of(r, h, dim):
    return np.asarray(kernels.quintic_f(np.asarray(r, dtype=np.float64), h, dim))


# ----------------------------------------------------------------------------- normalisation


@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("h", [1.0, 0.037])
def test_normalisation_integral_is_one(dim, h):
    """∫ W dV = S_d ∫_0^{3h} r^{d-1} W(r) dr = 1 (radial quadrature, knots at h and 2h)."""
    value, _ = integrate.quad(lambda r: SPHERE[dim] * r ** (dim - 1) * float(w_of(r, h, dim)),
                              0.0, 3.0 * h, points=[h, 2.0 * h], epsabs=0.0, epsrel=1e-12, limit=200)
    assert value == pytest.approx(1.0, rel=1e-6)


@pytest.mark.parametrize("dim", DIMS)
def test_normalisation_constant_is_the_exact_one(dim):
    """α_d of kernels.py equals the exact constant (in 3-D, not the 0.28 % too large 3/(359π))."""
    for h in (1.0, 0.25):
        assert kernels.quintic_normalisation(dim, h) * h**dim == pytest.approx(ALPHA[dim], rel=1e-14)
    with pytest.raises(ValueError):
        kernels.quintic_normalisation(4, 1.0)


# ----------------------------------------------------------------------------- derivatives


@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("h", [1.0, 0.05])
def test_dwdr_matches_central_differences(dim, h):
    q = np.linspace(0.013, 3.2, 311)  # crosses the knots q = 1, 2, 3 and the cutoff
    r = q * h
    step = 1e-5 * h
    fd = (w_of(r + step, h, dim) - w_of(r - step, h, dim)) / (2.0 * step)
    exact = dwdr_of(r, h, dim)
    scale = np.max(np.abs(exact))
    # The spline is C^4, so the O(step^2) truncation error is ~1e-10 relative; round-off
    # ~ eps W(0)/step ~ 1e-9 relative. A wrong factor (e.g. a missing 1/h) is O(1).
    np.testing.assert_allclose(exact, fd, rtol=0, atol=1e-7 * scale)
    assert np.all(exact <= 0.0)
    assert np.all(exact[q >= 3.0] == 0.0)


@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("h", [1.0, 0.05])
def test_f_times_r_is_dwdr(dim, h):
    r = np.linspace(0.002, 3.1, 400) * h
    np.testing.assert_allclose(f_of(r, h, dim) * r, dwdr_of(r, h, dim), rtol=1e-12, atol=1e-14 * abs(f_of(0.0, h, dim)) * h)


@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("h", [1.0, 0.05])
def test_f_at_zero_is_finite_and_equals_the_limit(dim, h):
    f0 = float(f_of(0.0, h, dim))
    assert math.isfinite(f0)
    # The limit is fixed by the spline itself: compare with dW/dr / r at r = 1e-4 h. Near 0,
    # F(q) = α_d/h² (w''(0) + O(q²)) because w'''(0) = −60·9 + 360·4 − 900 = 0, so the
    # relative difference at q = 1e-4 is ~1e-8.
    f_near = float(f_of(1e-4 * h, h, dim))
    assert float(dwdr_of(1e-4 * h, h, dim)) / (1e-4 * h) == pytest.approx(f_near, rel=1e-9)
    assert f0 == pytest.approx(f_near, rel=1e-6)
    # Analytically: w''(q) = 20(3−q)³ − 120(2−q)³ + 300(1−q)³, so w''(0) = 540 − 960 + 300 = −120.
    assert f0 == pytest.approx(-120.0 * ALPHA[dim] / h ** (dim + 2), rel=1e-12)
    # No jump at the internal switch-over to the analytic limit (q = 1e-6).
    assert float(f_of(2e-6 * h, h, dim)) == pytest.approx(f0, rel=1e-6)
    assert float(f_of(5e-7 * h, h, dim)) == pytest.approx(f0, rel=1e-6)


@pytest.mark.parametrize("dim", DIMS)
def test_gradient_of_f_is_finite_at_zero(dim):
    h = 0.05
    g0 = jax.grad(lambda r: kernels.quintic_f(r, h, dim))(jnp.zeros((), jnp.float64))
    assert np.isfinite(float(g0))
    # The gradients of W and dW/dr at the self pair (r = 0) are finite too.
    assert np.isfinite(float(jax.grad(lambda r: kernels.quintic_w(r, h, dim))(jnp.zeros(()))))
    assert np.isfinite(float(jax.grad(lambda r: kernels.quintic_dwdr(r, h, dim))(jnp.zeros(()))))
    # And away from 0 the jax gradient of F is its true derivative.
    r = 0.7 * h
    fd = (float(f_of(r + 1e-6 * h, h, dim)) - float(f_of(r - 1e-6 * h, h, dim))) / (2e-6 * h)
    assert float(jax.grad(lambda x: kernels.quintic_f(x, h, dim))(jnp.asarray(r))) == pytest.approx(fd, rel=1e-6)


# ----------------------------------------------------------------------------- check values


@pytest.mark.parametrize("dim, expected", [(1, 0.55), (2, 0.307655), (3, 0.175070)])
@pytest.mark.parametrize("h", [1.0, 0.05])
def test_central_value(dim, expected, h):
    """W(0) h^d = 66 α_d h^d."""
    assert float(w_of(0.0, h, dim)) * h**dim == pytest.approx(expected, abs=5e-7)


@pytest.mark.parametrize("dim", DIMS)
def test_kernel_support_and_sign(dim):
    h = 0.05
    q = np.linspace(0.0, 4.0, 401)
    w = w_of(q * h, h, dim)
    assert np.all(w[q < 3.0] > 0.0)
    assert np.all(w[q >= 3.0] == 0.0)
    assert np.all(np.diff(w) <= 0.0)  # monotone decreasing


@pytest.mark.parametrize("dim", DIMS)
@pytest.mark.parametrize("h", [1.0, 0.05])
def test_minimum_of_wprime(dim, h):
    """Dimensionless w'(q) = (h/α_d) dW/dr: minimum at q = 0.75930 with w' = −55.204; w'(0) = 0."""
    alpha = ALPHA[dim] / h**dim

    def wprime(q):
        return float(dwdr_of(q * h, h, dim)) * h / alpha

    res = optimize.minimize_scalar(wprime, bounds=(0.3, 1.5), method="bounded", options={"xatol": 1e-10})
    assert res.x == pytest.approx(0.75930, abs=5e-5)
    assert res.fun == pytest.approx(-55.204, abs=5e-4)
    assert wprime(0.0) == pytest.approx(0.0, abs=1e-10)
    assert float(w_of(0.0, h, dim)) / alpha == pytest.approx(66.0, rel=1e-13)


# ----------------------------------------------------------------------------- lattice sums


@pytest.mark.parametrize("dim, h_factor, expected", [
    (1, 1.0, 1.000000), (2, 1.0, 1.000063), (3, 1.0, 0.999980),
    (1, 1.3, 1.000126), (2, 1.3, 0.999955), (3, 1.3, 0.999876),
])
def test_lattice_sum(dim, h_factor, expected):
    """Δx^d Σ_j W(|x_j|) over an infinite square/cubic lattice (the origin included)."""
    dx = 0.1
    h = h_factor * dx
    n = int(math.ceil(3.0 * h_factor)) + 1  # every lattice point inside the support
    offsets = np.array(list(itertools.product(range(-n, n + 1), repeat=dim)), dtype=np.float64)
    r = np.linalg.norm(offsets * dx, axis=1)
    total = dx**dim * float(np.sum(w_of(r, h, dim)))
    assert total == pytest.approx(expected, abs=2e-6)


# ----------------------------------------------------------------------------- Wendland C4

WENDLAND_DIMS = (2, 3)


def wendland_w(r, h, dim):
    return np.asarray(kernels.wendland_c4_w(np.asarray(r, dtype=np.float64), h, dim))


def wendland_f(r, h, dim):
    return np.asarray(kernels.wendland_c4_f(np.asarray(r, dtype=np.float64), h, dim))


@pytest.mark.parametrize("dim", WENDLAND_DIMS)
@pytest.mark.parametrize("h", [1.0, 0.037])
def test_wendland_c4_normalisation_integral_is_one(dim, h):
    value, _ = integrate.quad(lambda r: SPHERE[dim] * r ** (dim - 1) * float(wendland_w(r, h, dim)),
                              0.0, 3.0 * h, epsabs=0.0, epsrel=1e-12, limit=200)
    assert value == pytest.approx(1.0, rel=1e-9)


@pytest.mark.parametrize("dim", WENDLAND_DIMS)
@pytest.mark.parametrize("h", [1.0, 0.05])
def test_wendland_c4_f_times_r_is_the_derivative_of_w(dim, h):
    """F r = dW/dr by central differences of W (a wrong factor in F's closed form is O(1));
    F is finite at r = 0 and W, F vanish from r = 3h on."""
    r = np.linspace(0.01, 3.2, 320) * h
    step = 1e-5 * h
    fd = (wendland_w(r + step, h, dim) - wendland_w(r - step, h, dim)) / (2.0 * step)
    f = wendland_f(r, h, dim)
    np.testing.assert_allclose(f * r, fd, rtol=0, atol=1e-7 * np.max(np.abs(fd)))
    assert np.all(f[r < 3.0 * h] < 0.0) and np.all(f[r >= 3.0 * h] == 0.0)
    assert np.all(wendland_w(r[r >= 3.0 * h], h, dim) == 0.0)
    assert np.isfinite(float(wendland_f(0.0, h, dim)))
    w0 = kernels.kernel_functions("wendland_c4")[2](h, dim)
    assert w0 == pytest.approx(float(wendland_w(0.0, h, dim)), rel=1e-14)


def test_kernel_choice_errors_name_the_parameter():
    with pytest.raises(ValueError, match="kernel must be one of"):
        kernels.kernel_functions("cubic")
    with pytest.raises(ValueError, match="dim 2 or 3"):
        kernels.wendland_c4_normalisation(1, 1.0)
