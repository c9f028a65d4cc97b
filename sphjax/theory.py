"""Analytical references for the verification cases (docs/method.md §7.1 and §10).

Pure numpy/scipy: plain floats in, floats (or numpy arrays where noted) out. Angles are in
degrees and measured inside the drop (phase 1). Every function checks its inputs and raises
``ValueError`` naming the parameter and the allowed range.
"""
from __future__ import annotations

import math

import numpy as np
from scipy import integrate, optimize

# ----------------------------------------------------------------------------- validation


def _positive(name, value):
    value = float(value)
    if not (value > 0.0 and math.isfinite(value)):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return value


def _non_negative(name, value):
    value = float(value)
    if not (value >= 0.0 and math.isfinite(value)):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return value


def _angle(theta_deg):
    theta_deg = float(theta_deg)
    if not (0.0 < theta_deg < 180.0):
        raise ValueError(f"theta_deg must lie in the open interval (0, 180) degrees, got {theta_deg!r}")
    return math.radians(theta_deg)


def _dim(dim):
    if dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")
    return dim


def _mode(n):
    if int(n) != n or n < 2:
        raise ValueError(f"mode n must be an integer >= 2 (n = 0, 1 are volume/translation modes), got {n!r}")
    return int(n)


# ----------------------------------------------------------------------------- Laplace, Young


def laplace_jump(sigma, radius, dim=2):
    """Laplace pressure jump Δp = p_in − p_out of a circle / sphere (docs/method.md §10.5).

    2-D: Δp = σ/R ;  3-D: Δp = 2σ/R.
    """
    sigma = _non_negative("sigma", sigma)
    radius = _positive("radius", radius)
    return (_dim(dim) - 1) * sigma / radius


def _young_cosine(sigma_12, sigma_1w, sigma_2w):
    sigma_12 = float(sigma_12)
    if not sigma_12 > 0.0:
        raise ValueError(f"sigma_12 must be > 0, got {sigma_12!r}")
    diff = float(sigma_2w) - float(sigma_1w)
    if abs(diff) > sigma_12:
        raise ValueError(
            "no equilibrium contact angle: need |sigma_2w - sigma_1w| <= sigma_12, got "
            f"|{sigma_2w!r} - {sigma_1w!r}| = {abs(diff)!r} > sigma_12 = {sigma_12!r}")
    return sigma_12, diff / sigma_12


def young_angle(sigma_12, sigma_1w, sigma_2w):
    """Young contact angle in degrees, measured inside the drop (phase 1) (docs/method.md §7.1, §10.1).

    σ²ʷ = σ¹ʷ + σ¹² cos θ   ⇒   cos θ = (σ²ʷ − σ¹ʷ)/σ¹²,  requires |σ²ʷ − σ¹ʷ| ≤ σ¹², σ¹² > 0.
    """
    _, cos_theta = _young_cosine(sigma_12, sigma_1w, sigma_2w)
    return math.degrees(math.acos(cos_theta))


def young_angle_derivatives(sigma_12, sigma_1w, sigma_2w):
    """Sensitivities of the Young angle, in degrees per unit σ (docs/method.md §10.1).

    With c = cos θ = (σ²ʷ − σ¹ʷ)/σ¹² and dθ/dc = −1/sin θ, in radians per unit σ:
    dθ/dσ¹ʷ = 1/(σ¹² sin θ),  dθ/dσ²ʷ = −1/(σ¹² sin θ),  dθ/dσ¹² = cos θ/(σ¹² sin θ);
    returned times 180/π. Keys: sigma_1w, sigma_2w, sigma_12.
    Undefined (infinite) at θ = 0° or 180°.
    """
    sigma_12, c = _young_cosine(sigma_12, sigma_1w, sigma_2w)
    sin_theta = math.sqrt(max(0.0, 1.0 - c * c))
    if sin_theta == 0.0:
        raise ValueError("Young angle derivatives are infinite at theta = 0 or 180 degrees "
                         "(|sigma_2w - sigma_1w| == sigma_12); need a strict inequality")
    unit = math.degrees(1.0) / (sigma_12 * sin_theta)
    return {"sigma_1w": unit, "sigma_2w": -unit, "sigma_12": c * unit}


# ----------------------------------------------------------------------------- caps (no gravity)


def _cap_dict(radius, theta, laplace):
    a = radius * math.sin(theta)
    return {
        "R": radius,
        "height": radius * (1.0 - math.cos(theta)),
        "base": 2.0 * a,
        "half_width": a,
        "max_width": 2.0 * radius if theta >= math.pi / 2 else 2.0 * a,
        "centre_height": -radius * math.cos(theta),
        "laplace": laplace,
    }


def circular_cap(area, theta_deg):
    """2-D circular cap of area A on a flat wall, contact angle θ (docs/method.md §10.2).

    A = R²(θ − sin θ cos θ)  ⇒  R = sqrt(A/(θ − sin θ cos θ));  height e = R(1 − cos θ);
    contact half-width a = R sin θ, base = 2a; max width = 2R if θ ≥ 90° else 2a;
    centre height above the wall y_c − y_w = −R cos θ;  laplace = Δp/σ = 1/R.
    Keys: R, height, base, half_width, max_width, centre_height, laplace.
    """
    area = _positive("area", area)
    theta = _angle(theta_deg)
    radius = math.sqrt(area / (theta - math.sin(theta) * math.cos(theta)))
    return _cap_dict(radius, theta, 1.0 / radius)


def spherical_cap(volume, theta_deg):
    """3-D spherical cap of volume V on a flat wall, contact angle θ (docs/method.md §10.2).

    V = (π/3) R³ (1 − cos θ)² (2 + cos θ);  e = R(1 − cos θ);  a = R sin θ;  laplace = Δp/σ = 2/R.
    Same keys as :func:`circular_cap` (base and max_width are diameters).
    """
    volume = _positive("volume", volume)
    theta = _angle(theta_deg)
    c = math.cos(theta)
    radius = (3.0 * volume / (math.pi * (1.0 - c) ** 2 * (2.0 + c))) ** (1.0 / 3.0)
    return _cap_dict(radius, theta, 2.0 / radius)


# ----------------------------------------------------------------------------- drops on a circular wall
#
# Frame: the wall circle of radius R_c centred at the origin, the drop's middle on the +y axis,
# the contact points at (±R_c sin β, R_c cos β) (β the half wetted angle seen from the wall's
# centre), the chord between them of half-length c = R_c sin β. s = +1 on a fibre (the drop
# outside the circle), s = −1 in a pipe (inside it). The interface is the arc of half-angle γ over
# the chord, γ > 0 when it bulges away from the wall (into the ambient): with g(γ) = (γ − sin γ cos γ)/sin² γ
# (odd; c² g(γ) is the signed area between the chord and the arc), the angle inside the drop
# between the two arcs is θ = γ − s β and the drop's area A = c² [g(θ + s β) − g(s β)].


def _segment_ratio(gamma):
    """g(γ) = (γ − sin γ cos γ)/sin² γ, the area between a chord of half-length 1 and its arc of
    half-angle γ ∈ (−π, π), signed like γ; for |γ| < 0.01 (cancellation) its Taylor series
    2γ/3 + 4γ³/45 + 4γ⁵/315 + 8γ⁷/4725."""
    if abs(gamma) < 1e-2:
        g2 = gamma * gamma
        return gamma * (2.0 / 3.0 + g2 * (4.0 / 45.0 + g2 * (4.0 / 315.0 + g2 * 8.0 / 4725.0)))
    return (gamma - math.sin(gamma) * math.cos(gamma)) / math.sin(gamma) ** 2


def _lens_area(beta, theta, wall_radius, s):
    c = wall_radius * math.sin(beta)
    return c * c * (_segment_ratio(theta + s * beta) - _segment_ratio(s * beta))


def drop_on_circle(area, theta_deg, wall_radius, concave=False):
    """2-D drop of area A on a circular wall of radius R_c, outside it (a fibre, ``concave=False``)
    or inside it (a pipe, ``concave=True``), no gravity: the interface is a circular arc meeting the
    wall circle at the contact angle θ (inside the drop, against the local wall normal).

    With the wall's centre at the origin, the drop's middle on the +y axis, the contact points at
    (±R_c sin β, R_c cos β) (β the half wetted angle), the chord half-length c = R_c sin β,
    s = +1 (fibre) or −1 (pipe), and the interface arc's half-angle over the chord γ = θ + s β
    (> 0: the arc bulges away from the wall):

        A = c² [g(γ) − g(s β)],   g(x) = (x − sin x cos x)/sin² x,

    solved for β by Brent's method (A grows monotonically from 0 as β goes from 0 to π − θ on a fibre,
    to π in a pipe, where A → π R_c²). Then the interface curvature κ = sin γ/c (Δp/σ, > 0 when the
    drop's pressure is the higher), R = 1/|κ|, the arc's centre at y_C = R_c cos β − s c cot γ, the
    apex at y_a = R_c cos β + s c tan(γ/2), the height s (y_a − R_c) (the interface's distance from the
    wall along the normal through the drop's middle) and the wetted arc length 2 R_c β.
    R_c → ∞ gives `circular_cap` (γ → θ, κ → 1/R). The drop must fit in the pipe: A < π R_c².
    Keys: R, laplace (κ), centre_distance (|y_C|), centre (0, y_C), height, wetted_length, half_angle
    (β in degrees), arc_half_angle (γ in degrees), contact_point (the one at x > 0), area, concave.
    Lengths in the units of R_c.
    """
    area = _positive("area", area)
    theta = _angle(theta_deg)
    wall_radius = _positive("wall_radius", wall_radius)
    if not isinstance(concave, (bool, np.bool_)):
        raise ValueError(f"concave must be True (a drop inside a pipe) or False (on a fibre), got {concave!r}")
    s = -1.0 if concave else 1.0
    beta_max = math.pi if concave else math.pi - theta
    if concave and not area < math.pi * wall_radius**2:
        raise ValueError(f"area must be < pi wall_radius^2 = {math.pi * wall_radius**2:.6g} for a drop inside a "
                         f"pipe of wall_radius={wall_radius}, got {area!r}")

    def residual(beta):  # log A(β) − log A, A(β) spans decades
        return math.log(_lens_area(beta, theta, wall_radius, s)) - math.log(area)

    lo, hi = 0.5 * beta_max, 0.5 * beta_max
    while residual(lo) > 0.0:
        lo *= 0.5
        if lo < 1e-150:
            raise ValueError(f"area={area!r} is too small to resolve on wall_radius={wall_radius!r}")
    while residual(hi) < 0.0:
        hi = 0.5 * (hi + beta_max)
        if beta_max - hi < 1e-15 * beta_max:
            raise ValueError(f"area={area!r} is too large for wall_radius={wall_radius!r} at theta_deg={theta_deg!r}")
    beta = optimize.brentq(residual, lo, hi, xtol=1e-15, rtol=4.0 * np.finfo(float).eps, maxiter=200)
    c, gamma = wall_radius * math.sin(beta), theta + s * beta
    laplace = math.sin(gamma) / c
    chord_y = wall_radius * math.cos(beta)
    centre_y = chord_y - s * c / math.tan(gamma) if gamma != 0.0 else math.inf
    apex_y = chord_y + s * c * math.tan(gamma / 2.0)
    return {
        "R": 1.0 / abs(laplace) if laplace != 0.0 else math.inf,
        "laplace": laplace,
        "centre_distance": abs(centre_y),
        "centre": (0.0, centre_y),
        "height": s * (apex_y - wall_radius),
        "wetted_length": 2.0 * wall_radius * beta,
        "half_angle": math.degrees(beta),
        "arc_half_angle": math.degrees(gamma),
        "contact_point": (c, chord_y),
        "area": _lens_area(beta, theta, wall_radius, s),
        "concave": bool(concave),
    }


# ----------------------------------------------------------------------------- paper eqs. 10-11


def cap_height_small_eotvos(R0, theta_deg):
    """Paper eq. 10: height of the circular cap of area π R0²/2 (Eo ≪ 1; docs/method.md §10.3).

    e0 = R0 (1 − cos θ) sqrt(π / (2(θ − sin θ cos θ))).
    """
    R0 = _positive("R0", R0)
    theta = _angle(theta_deg)
    return R0 * (1.0 - math.cos(theta)) * math.sqrt(
        math.pi / (2.0 * (theta - math.sin(theta) * math.cos(theta))))


def capillary_length(sigma, delta_rho, g):
    """Capillary length l_c = sqrt(σ/(Δρ g)) (docs/method.md §10.3)."""
    return math.sqrt(_positive("sigma", sigma) / (_positive("delta_rho", delta_rho) * _positive("g", g)))


def puddle_height(sigma, delta_rho, g, theta_deg):
    """Paper eq. 11: height of a large 2-D puddle (Eo ≫ 1), e_inf = 2 l_c sin(θ/2), l_c = sqrt(σ/(Δρ g))
    (docs/method.md §10.3)."""
    return 2.0 * capillary_length(sigma, delta_rho, g) * math.sin(_angle(theta_deg) / 2.0)


# ----------------------------------------------------------------------------- exact 2-D sessile drop
#
# Lengths in units of R0 (l_c = 1/sqrt(Eo)).  With the first integral 1 − cos φ = κ0 z + Eo z²/2
# the local curvature is K = κ0 + Eo z = sqrt(κ0² + 4 Eo sin²(φ/2)).  The substitution
# 2 sqrt(Eo) sin(φ/2) = κ0 sinh t gives K = κ0 cosh t, z = κ0 (cosh t − 1)/Eo and
# dx/dt = cos φ / (sqrt(Eo) cos(φ/2)).  κ0 is handled through ln κ0 so that κ0 ~ 1e-30 is harmless.


def _k0_sinh(log_k0, t):
    """κ0 sinh t, computed without overflow for tiny κ0 and large t."""
    return 0.5 * math.exp(log_k0 + t) * -math.expm1(-2.0 * t)


def _k0_cosh_minus_1(log_k0, t):
    """κ0 (cosh t − 1) = 2 κ0 sinh²(t/2), computed without overflow or cancellation."""
    return 0.5 * math.exp(log_k0 + t) * math.expm1(-t) ** 2


def _sessile_profile(log_k0, eotvos, theta):
    """Return (height e, contact half-width a, area A) in units of R0 for apex curvature κ0.

    A = 2∫ x dz = 2 a e − 2∫ z dx.  For φ ≤ min(θ, 90°) integrate in t:
    dx/dt = cos φ/(√Eo cos(φ/2)), T = asinh(2√Eo sin(φ_T/2)/κ0); beyond 90° (where
    K ≥ √(2 Eo) is safely positive) integrate in φ: dx/dφ = cos φ/K, z = 4 sin²(φ/2)/(κ0 + K).
    """
    k0 = math.exp(log_k0)
    root_eo = math.sqrt(eotvos)
    phi_t = min(theta, math.pi / 2.0)
    log_y = math.log(2.0 * root_eo * math.sin(phi_t / 2.0)) - log_k0  # T = asinh(exp(log_y))
    t_end = math.asinh(math.exp(log_y)) if log_y < 30.0 else log_y + math.log(2.0)

    def dx_dt(t):
        s = min(_k0_sinh(log_k0, t) / (2.0 * root_eo), 1.0)  # sin(φ/2)
        return (1.0 - 2.0 * s * s) / (root_eo * math.sqrt(1.0 - s * s))

    def z_dx_dt(t):
        return _k0_cosh_minus_1(log_k0, t) / eotvos * dx_dt(t)

    def curvature(phi):  # K = κ0 + Eo z
        return math.sqrt(k0 * k0 + 4.0 * eotvos * math.sin(phi / 2.0) ** 2)

    def depth(phi):  # z(φ) from the first integral, rationalised
        return 4.0 * math.sin(phi / 2.0) ** 2 / (k0 + curvature(phi))

    def quad(f, cuts):
        return sum(integrate.quad(f, lo, hi, epsabs=1e-14, epsrel=1e-12, limit=400)[0]
                   for lo, hi in zip(cuts[:-1], cuts[1:]))

    # φ grows like e^(t − T): split off the flat apex region [0, T − 40] of a wide puddle.
    cuts = [0.0, t_end - 40.0, t_end] if t_end > 80.0 else [0.0, t_end]
    a, z_dx = quad(dx_dt, cuts), quad(z_dx_dt, cuts)
    if theta > phi_t:
        a += quad(lambda p: math.cos(p) / curvature(p), [phi_t, theta])
        z_dx += quad(lambda p: depth(p) * math.cos(p) / curvature(p), [phi_t, theta])
    e = depth(theta)
    return e, a, 2.0 * a * e - 2.0 * z_dx


def sessile_drop_2d(eotvos, theta_deg=90.0, R0=1.0):
    """Exact 2-D sessile drop under gravity of area A = π R0²/2 (docs/method.md §10.4).

    Apex at the origin, z downwards, arc length s:  dx/ds = cos φ, dz/ds = sin φ,
    dφ/ds = κ0 + z/l_c², stop at φ = θ;  e = z_end, a = x_end, A = 2∫ x sin φ ds;
    l_c = R0/sqrt(Eo), Eo = Δρ g R0²/σ.  First integral ⇒ e = l_c²[−κ0 + sqrt(κ0² + 2(1 − cos θ)/l_c²)].
    The apex curvature κ0 is found by Brent's method on ln κ0 so that A(κ0) = π R0²/2
    (A decreases monotonically with κ0).  Eo → 0 tends to circular_cap(π R0²/2, θ),
    Eo → ∞ to the puddle height 2 l_c sin(θ/2).
    Returns {"height": e, "half_width": a (contact half-width), "apex_curvature": κ0, "area": A}.
    """
    eotvos = _positive("eotvos", eotvos)
    theta = _angle(theta_deg)
    R0 = _positive("R0", R0)
    target = math.pi / 2.0

    def residual(log_k0):
        return _sessile_profile(log_k0, eotvos, theta)[2] - target

    # Bracket around the zero-gravity cap curvature (gravity flattens the apex: κ0 < 1/R_cap).
    hi = -math.log(circular_cap(target, theta_deg)["R"]) + 0.5
    while residual(hi) > 0.0:
        hi += 2.0
    lo, step = hi - 2.0, 2.0
    while residual(lo) < 0.0:
        hi, lo, step = lo, lo - step, 2.0 * step
        if lo < -1e7:
            raise RuntimeError("sessile_drop_2d: could not bracket the apex curvature")
    log_k0 = optimize.brentq(residual, lo, hi, xtol=1e-14, rtol=1e-15, maxiter=200)
    e, a, area = _sessile_profile(log_k0, eotvos, theta)
    return {"height": e * R0, "half_width": a * R0,
            "apex_curvature": math.exp(log_k0) / R0, "area": area * R0 ** 2}


def sessile_drop_2d_profile(eotvos, theta_deg=90.0, R0=1.0, n=200):
    """Right half of the exact 2-D sessile-drop outline of `sessile_drop_2d`: arrays ``(x, y)``.

    The same arc-length equations, dx/ds = cos φ, dz/ds = sin φ, dφ/ds = κ0 + z/l_c², integrated
    (scipy ``solve_ivp``, rtol 1e-10) from the apex (x = 0) to the contact point (φ = θ), with κ0
    from `sessile_drop_2d`; returned at ``n`` arc-length points, x from the symmetry axis and
    y = e − z the height above the wall (y[0] = e at the apex, y[-1] = 0 at the contact line).
    """
    drop = sessile_drop_2d(eotvos, theta_deg, R0)
    theta = _angle(theta_deg)
    n = int(n)
    if n < 2:
        raise ValueError(f"n must be an integer >= 2, got {n}")
    k0, inv_lc2 = drop["apex_curvature"], eotvos / R0**2

    def rhs(_, u):
        return [math.cos(u[2]), math.sin(u[2]), k0 + inv_lc2 * u[1]]

    def contact(_, u):
        return u[2] - theta
    contact.terminal = True

    # the arc is shorter than the base plus the height, each below R0 + the puddle's width
    s_max = 4.0 * (R0 + math.pi * R0**2 / (2.0 * drop["height"]))
    sol = integrate.solve_ivp(rhs, (0.0, s_max), [0.0, 0.0, 0.0], events=contact, dense_output=True,
                              rtol=1e-10, atol=1e-12)
    x, z, _ = sol.sol(np.linspace(0.0, sol.t_events[0][0], n))
    return x, drop["height"] - z


def sessile_drop_height_ratio(eotvos, theta_deg=90.0):
    """e/e0: the exact sessile-drop height e of `sessile_drop_2d` over the cap height e0 of paper eq. 10
    (`cap_height_small_eotvos` with R0 = 1), the ordinate of the paper's Fig. 7."""
    return sessile_drop_2d(eotvos, theta_deg)["height"] / cap_height_small_eotvos(1.0, theta_deg)


# ----------------------------------------------------------------------------- oscillations, waves


def lamb_frequency(n, sigma, radius, rho_in, rho_out, dim=2):
    """Inviscid angular frequency ω (rad/time) of mode n of a drop (docs/method.md §10.6).

    2-D: ω² = n(n² − 1) σ / ((ρi + ρo) R³)
    3-D: ω² = n(n − 1)(n + 1)(n + 2) σ / (R³ [(n + 1) ρi + n ρo])   (ρo = 0: Rayleigh)
    """
    n, dim = _mode(n), _dim(dim)
    sigma, radius = _non_negative("sigma", sigma), _positive("radius", radius)
    rho_in, rho_out = _non_negative("rho_in", rho_in), _non_negative("rho_out", rho_out)
    if dim == 2:
        inertia = rho_in + rho_out
        stiffness = n * (n * n - 1)
    else:
        inertia = (n + 1) * rho_in + n * rho_out
        stiffness = n * (n - 1) * (n + 1) * (n + 2)
    if not inertia > 0.0:
        raise ValueError("rho_in and rho_out must not both be zero")
    return math.sqrt(stiffness * sigma / (inertia * radius ** 3))


def lamb_damping(n, nu, radius, dim=2):
    """Viscous amplitude decay rate γ of mode n of a drop in a passive ambient (docs/method.md §10.6).

    2-D: γ = 2n(n − 1) ν/R² ;  3-D: γ = (n − 1)(2n + 1) ν/R².
    """
    n, dim = _mode(n), _dim(dim)
    nu, radius = _non_negative("nu", nu), _positive("radius", radius)
    factor = 2 * n * (n - 1) if dim == 2 else (n - 1) * (2 * n + 1)
    return factor * nu / radius ** 2


def capillary_wave_frequency(k, sigma, rho_1, rho_2, depth_1=math.inf, depth_2=math.inf):
    """Inviscid capillary-wave angular frequency (docs/method.md §10.7); k may be an array.

    ω² = σ k³ / (ρ1 coth(k H1) + ρ2 coth(k H2)),  deep layers (H = ∞): ω² = σ k³/(ρ1 + ρ2).
    """
    k = np.asarray(k, dtype=float)
    if not np.all(k > 0.0):
        raise ValueError("k (wavenumber) must be > 0")
    sigma = _non_negative("sigma", sigma)
    rho_1, rho_2 = _non_negative("rho_1", rho_1), _non_negative("rho_2", rho_2)
    if not rho_1 + rho_2 > 0.0:
        raise ValueError("rho_1 and rho_2 must not both be zero")
    for name, depth in (("depth_1", depth_1), ("depth_2", depth_2)):
        if not float(depth) > 0.0:
            raise ValueError(f"{name} must be > 0 (use math.inf for a deep layer), got {depth!r}")

    def coth(x):
        return 1.0 / np.tanh(x)  # tanh(inf) = 1

    inertia = rho_1 * coth(k * float(depth_1)) + rho_2 * coth(k * float(depth_2))
    omega = np.sqrt(sigma * k ** 3 / inertia)
    return float(omega) if omega.ndim == 0 else omega


def hydrostatic_pressure(y, rho, g, height, chi=0.0):
    """Hydrostatic pressure in a layer of free-surface height H: p(y) = ρ g (H − y) + χ; y may be an array
    (docs/method.md §10.9)."""
    rho, g = _non_negative("rho", rho), _non_negative("g", g)
    p = rho * g * (float(height) - np.asarray(y, dtype=float)) + float(chi)
    return float(p) if p.ndim == 0 else p


# ----------------------------------------------------------------------------- capillary rise in a 2-D slot
#
# A slot of width d between two vertical plates at x = ±d/2 dips into a reservoir of liquid
# (phase 1) under an ambient (phase 2); y is the height above the far, flat reservoir level and
# l_c² = σ/(Δρ g), Δρ = ρ_liquid − ρ_ambient. θ is measured inside the liquid, so the meniscus
# leaves each wall with the tangent angle ψ_w = 90° − θ from the horizontal (rising for θ < 90°).


def capillary_rise_area(sigma, theta_deg, delta_rho, g):
    """Liquid area per unit depth raised in a 2-D slot above the reservoir level.

    A = 2 σ cos θ/(Δρ g) = 2 l_c² cos θ: the weight Δρ g A of the raised liquid balances the
    vertical pull σ cos θ of the interface at each of the two walls, whatever the slot width and
    the meniscus' shape. Negative for θ > 90° (a depression). Units: length².
    """
    sigma, delta_rho, g = _positive("sigma", sigma), _positive("delta_rho", delta_rho), _positive("g", g)
    return 2.0 * sigma * math.cos(_angle(theta_deg)) / (delta_rho * g)


def _half_meniscus(y0, psi_w, lc2, n):
    """Half the symmetric meniscus of centre height y0 > 0 (rising, ψ from 0 to ψ_w > 0).

    With the tangent angle ψ as the independent variable, dψ/ds = κ = y/l_c² gives
    dx/dψ = l_c² cos ψ/y, dy/dψ = l_c² sin ψ/y and the area under the curve dA/dψ = y dx/dψ.
    Returns the `solve_ivp` solution (state x, y, A) on ``n`` ψ points.
    """
    def rhs(psi, u):
        return [lc2 * math.cos(psi) / u[1], lc2 * math.sin(psi) / u[1], lc2 * math.cos(psi)]

    return integrate.solve_ivp(rhs, (0.0, psi_w), [0.0, y0, 0.0], t_eval=np.linspace(0.0, psi_w, n),
                               rtol=1e-11, atol=1e-14 * max(1.0, y0), method="DOP853")


def slot_meniscus(gap, theta_deg, sigma, delta_rho, g, n=201):
    """The static meniscus y(x) in a 2-D slot of width d = ``gap`` (Young–Laplace with gravity).

    σ κ = Δρ g y, κ = y''/(1 + y'²)^(3/2), y(±d/2) meeting the walls at θ: y'(d/2) = cot θ,
    y'(0) = 0. Solved in the tangent angle ψ (`_half_meniscus`, scipy ``solve_ivp``) from the
    centre height y0, which is found by shooting (Brent on ln |y0|) so that the profile reaches
    the wall, x(ψ_w) = d/2; θ > 90° is the mirror image y → −y of 180° − θ, θ = 90° is flat.
    First integral (a check): y_w² = y0² + 2 l_c² (1 − sin θ). The area ∫ y dx equals
    `capillary_rise_area` (force balance); Bo = d²/l_c² → 0 gives the circular arc of radius
    d/(2 cos θ), Bo → ∞ the single-plate wall height l_c (2(1 − sin θ))^½ with y0 → 0.

    Returns {"x": [n] from −d/2 to d/2, "y": [n] (numpy), "centre_height": y0, "wall_height":
    y_w, "area": A (from the integrated profile), "mean_height": A/d, "capillary_length": l_c,
    "bond": Bo}.
    """
    gap = _positive("gap", gap)
    theta = _angle(theta_deg)
    lc2 = _positive("sigma", sigma) / (_positive("delta_rho", delta_rho) * _positive("g", g))
    n = int(n)
    if n < 3 or n % 2 == 0:
        raise ValueError(f"n must be an odd integer >= 3 (a point at the centre), got {n}")
    info = {"capillary_length": math.sqrt(lc2), "bond": gap**2 / lc2}
    sign, psi_w = (1.0, math.pi / 2 - theta) if theta < math.pi / 2 else (-1.0, theta - math.pi / 2)
    half = (n + 1) // 2
    if psi_w == 0.0:
        x = np.linspace(-gap / 2, gap / 2, n)
        return {"x": x, "y": np.zeros(n), "centre_height": 0.0, "wall_height": 0.0, "area": 0.0,
                "mean_height": 0.0, **info}

    def miss(log_y0):  # x at the wall angle minus d/2; decreases as y0 grows
        return _half_meniscus(math.exp(log_y0), psi_w, lc2, 2).y[0, -1] - gap / 2

    # x(ψ_w) <= l_c² sin ψ_w/y0 brackets from above; the small-Bond (Jurin) height 2 l_c² sin ψ_w/d
    # from below, then step down (x → ∞ as y0 → 0)
    hi = math.log(2.0 * lc2 * math.sin(psi_w) / gap)
    lo = hi - 1.0
    while miss(lo) < 0.0:
        lo -= 2.0 * (hi - lo)
        if lo < -700.0:
            raise RuntimeError("slot_meniscus: could not bracket the centre height")
    y0 = math.exp(optimize.brentq(miss, lo, hi, xtol=1e-14, rtol=1e-14, maxiter=200))
    sol = _half_meniscus(y0, psi_w, lc2, half)
    xh, yh, ah = sol.y
    x = np.concatenate([-xh[::-1], xh[1:]])
    y = sign * np.concatenate([yh[::-1], yh[1:]])
    area = sign * 2.0 * ah[-1]
    return {"x": x, "y": y, "centre_height": sign * y0, "wall_height": sign * yh[-1], "area": area,
            "mean_height": area / gap, **info}


def _times(t):
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size == 0 or not np.all(np.isfinite(t)) or np.any(t < 0.0) or np.any(np.diff(t) < 0.0):
        raise ValueError("t must be a non-empty 1-D array of finite times >= 0 in increasing order")
    return t


def bosanquet_slot(t, gap, theta_deg, sigma, rho, eta, g, *, h0=0.0, v0=0.0, depth=0.0, rho_ambient=0.0,
                   eta_ambient=0.0, length=None):
    """Rise h(t) of the liquid in a 2-D slot of width d = ``gap`` from Bosanquet's equation.

    The column (per unit depth) reaches ``depth`` D below the reservoir level, where the slot
    opens, to the mean meniscus height h above it (the raised area over d); the ambient fills
    the slot above it up to the slot's top, ``length`` L above the level. Both move with the
    mean speed ḣ in a plane Poiseuille profile (wall shear 12 η ḣ/d² per unit length); the
    reservoir level stays put and there are no entrance, exit or meniscus losses:

        d/dt[M(h) ḣ] = 2 σ cos θ/d − Δρ g h − 12 [η (D + h) + η_a (L − h)] ḣ/d²,
        M(h) = ρ (D + h) + ρ_a (L − h),   Δρ = ρ − ρ_a,

    which is Bosanquet's d/dt(ρ h ḣ) = 2σ cos θ/d − ρ g h − 12 η h ḣ/d² for D = 0 and no ambient
    (ρ_a = η_a = 0, L unused). Limits: the equilibrium h_eq = 2σ cos θ/(Δρ g d) =
    `capillary_rise_area`/d; without inertia and gravity Lucas–Washburn, (D + h)² grows
    linearly in t (`lucas_washburn_slot`); without viscosity and gravity from rest, h ḣ ∝ t
    (constant speed). Integrated with scipy ``solve_ivp`` (state h and M ḣ) from h(0) = ``h0``,
    ḣ(0) = ``v0``; ValueError if the meniscus leaves the slot (D + h < d/100, or h > L − d/100
    with an ambient) before the last time. Units: t, lengths, σ, ρ, η, g in one
    consistent system. Returns h at the times ``t`` (numpy array).
    """
    t = _times(t)
    gap = _positive("gap", gap)
    cos_theta = math.cos(_angle(theta_deg))
    sigma, rho, eta = _positive("sigma", sigma), _positive("rho", rho), _positive("eta", eta)
    g = _non_negative("g", g)
    depth = _non_negative("depth", depth)
    rho_a, eta_a = _non_negative("rho_ambient", rho_ambient), _non_negative("eta_ambient", eta_ambient)
    h0, v0 = float(h0), float(v0)
    ambient = rho_a > 0.0 or eta_a > 0.0
    if ambient:
        if length is None:
            raise ValueError("length (the slot's top above the reservoir level) is needed with an ambient")
        length = _positive("length", length)
        if not h0 < length:
            raise ValueError(f"h0 must lie below the slot's top, length={length}, got {h0}")
    else:
        length = 0.0
    if not (math.isfinite(h0) and depth + h0 > 0.01 * gap):
        raise ValueError(f"h0 must be finite and depth + h0 > gap/100 (a column in the slot), got h0={h0}, depth={depth}")
    if g > 0.0 and not rho > rho_a:
        raise ValueError(f"rho must exceed rho_ambient under gravity, got rho={rho}, rho_ambient={rho_a}")

    def mass(h):
        return rho * (depth + h) + rho_a * (length - h)

    def rhs(_, u):
        h, p = u
        speed = p / mass(h)
        friction = 12.0 * (eta * (depth + h) + eta_a * (length - h)) * speed / gap**2
        return [speed, 2.0 * sigma * cos_theta / gap - (rho - rho_a) * g * h - friction]

    def out_of_slot(_, u):  # the column is shorter than d/100 (the slot's bottom) or, with an ambient, its top
        bottom = depth + u[0] - 0.01 * gap
        return min(bottom, length - u[0] - 0.01 * gap) if ambient else bottom
    out_of_slot.terminal = True

    sol = integrate.solve_ivp(rhs, (0.0, float(t[-1])), [h0, mass(h0) * v0], t_eval=t, rtol=1e-10,
                              atol=1e-12, method="LSODA", events=out_of_slot)
    if sol.status == 1:
        raise ValueError(f"bosanquet_slot: the meniscus leaves the slot at t = {sol.t_events[0][0]:.6g} "
                         f"(h between -depth = {-depth} and length = {length}, d/100 inside); make depth (or length) larger")
    if not sol.success:
        raise RuntimeError(f"bosanquet_slot: the integration failed: {sol.message}")
    return sol.y[0]


def lucas_washburn_slot(t, gap, theta_deg, sigma, eta, *, h0=0.0, depth=0.0):
    """Lucas–Washburn rise in a 2-D slot: `bosanquet_slot`'s limit without inertia and gravity.

    12 η (D + h) ḣ/d² = 2σ cos θ/d  ⇒  (D + h)² = (D + h0)² + σ cos θ d t/(3 η);
    returns h(t) (numpy array). Valid for θ < 90° (the square root needs a growing column).
    """
    t = _times(t)
    gap, sigma, eta = _positive("gap", gap), _positive("sigma", sigma), _positive("eta", eta)
    theta = _angle(theta_deg)
    if not theta < math.pi / 2:
        raise ValueError(f"theta_deg must be < 90 degrees for a rise, got {theta_deg}")
    depth = _non_negative("depth", depth)
    if not depth + float(h0) >= 0.0:
        raise ValueError(f"depth + h0 must be >= 0, got h0={h0}, depth={depth}")
    return np.sqrt((depth + float(h0)) ** 2 + sigma * math.cos(theta) * gap * t / (3.0 * eta)) - depth
