"""Shape of a drop on a wall of any shape from particle positions: contact angles, contact points,
wetted length, height, base width (2-D).

All functions take ``(state, scene)`` like the other observables; the drop is fluid phase 0
(user phase 1) and the ambient fluid phase 1. The wall is read from ``scene.walls`` (a
`sphjax.geometry.Shape`): the drop sits on *the substrate*, the member of
`geometry.components` (a channel's floor or lid, a fibre, a pipe) with the largest signed
distance φ_k at the drop's centroid. Its signed distance φ_s and normal n_s into the fluid give

    z = −φ_s(x)   the height above the wall,

and at the base point b (the surface point nearest the centroid, `geometry.Shape.project`) the
Cartesian base frame (`wall_frame`, `drop_coordinates`)

    s = (x − b)·t   along the wall,     u = (x − b)·n   across it,

n = n_s(b), t = (n_y, −n_x) (for the floor of the channel, n = (0, 1): s = x − b_x, u = y). On
a plane u = z, so every quantity is the same for a flat wall at any angle. The interface
points are pair midpoints across the 1–2 interface faded out within 3h of the wall by z; a
circle is fitted to them (`interface_circle`); its two intersections with the wall surface
φ_s = 0 nearest b are the contact points (`contact_points`), where the angle inside the drop
between the interface and the wall is taken against the local wall normal (`contact_angles`).

The functions are jittable with the scene closed over
(``jax.jit(functools.partial(fn, scene=scene))``, as `sphjax.simulate` does for the scene's
observables): which particle is drop, ambient or wall and the wall's shape are static (taken
from ``scene`` on the host), only the positions are traced. They are differentiable in the
positions wherever a maximum, a row membership, the choice of the substrate or of the circle's
crossings does not switch.

Periodic axes: positions are unwrapped around the drop's circular-mean centroid first, so a
drop that straddles the periodic boundary is measured correctly (as long as it is narrower
than the box); the centroid is taken in [lo, hi), so a substrate that is not invariant along a
periodic axis (a fibre in a periodic box) is measured in the box's own image.

* `wall_frame` — the base point b, the normal n and the tangent t of the substrate there.
* `drop_coordinates` — drop and ambient positions in the base frame (s, u).
* `interface_points` — points on the 1–2 interface with smooth weights, in the base frame.
* `interface_circle` — weighted circle fit to those points (Kåsa, then Gauss–Newton).
* `contact_points` — the fitted circle's crossings of the wall surface, Newton-refined.
* `contact_angles`, `contact_angle` — θ at each contact point (degrees, inside the drop) and
  their mean, docs/method.md §10.2.
* `wetted_length` — the length along the wall surface between the contact points.
* `contact_angle_simple` — the paper's cruder estimate from the wall-closest drop particles.
* `contact_angle_from_shape` — 2 arctan(2 e/base), the circular-cap cross-check.
* `drop_height`, `base_width` — e and 2a for comparison with `theory.circular_cap`.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .geometry import components
from .model import Scene, State

# Softness of the maxima, in units of dx: a neighbour dx below the top enters with e^-20.
_SOFT_MAX_TEMPERATURE = 1.0 / 20.0
# Angles sampled on the fitted circle to bracket its crossings of the wall, and Newton steps then.
_CIRCLE_SAMPLES = 720
_CROSSING_NEWTON = 4
# Segments of each half (contact point to base point) of the polyline along the wall.
_SURFACE_SEGMENTS = 64


# ----------------------------------------------------------------------------- helpers


def _indices(scene: Scene):
    """Static (host) index arrays of drop (phase 0) and ambient (phase 1) fluid particles."""
    phase = np.asarray(scene.particles.phase)
    fluid = ~np.asarray(scene.particles.is_wall)
    drop = np.flatnonzero(fluid & (phase == 0))
    ambient = np.flatnonzero(fluid & (phase == 1))
    if drop.size == 0:
        raise ValueError(f"scene '{scene.name}' has no drop particles (fluid phase 0)")
    return drop, ambient


def _wrap(d, domain):
    """Minimum-image difference on periodic axes (``d`` is ``[..., dim]``)."""
    length = jnp.asarray(domain.length, dtype=d.dtype)
    periodic = jnp.asarray(domain.periodic)
    return jnp.where(periodic, d - length * jnp.round(jax.lax.stop_gradient(d) / length), d)


def _drop_reference(x_drop, domain):
    """Centroid of the drop particles: circular mean on periodic axes (in [lo, hi), so that a
    substrate that is not invariant along the axis, a fibre in a periodic box, is measured
    in the box's own image), plain mean otherwise."""
    lo = jnp.asarray(domain.lo, dtype=x_drop.dtype)
    length = jnp.asarray(domain.length, dtype=x_drop.dtype)
    ang = 2 * jnp.pi * (x_drop - lo) / length
    circ = lo + length * (jnp.arctan2(jnp.mean(jnp.sin(ang), 0), jnp.mean(jnp.cos(ang), 0)) % (2 * jnp.pi)) / (2 * jnp.pi)
    return jnp.where(jnp.asarray(domain.periodic), circ, jnp.mean(x_drop, 0))


def _substrate_members(scene: Scene):
    """`geometry.components` of ``scene.walls`` (ValueError without walls or in 3-D)."""
    if scene.walls is None:
        raise ValueError(f"scene '{scene.name}' has no walls (scene.walls is None): the drop-shape observables "
                         f"measure a drop on a wall")
    if scene.model.dim != 2:
        raise ValueError(f"scene '{scene.name}': the drop-shape observables are 2-D, got dim={scene.model.dim}")
    return components(scene.walls)


def _on(members, k, method: str, x):
    """``members[k].method(x)`` for a traced index ``k`` (`jax.lax.switch`: only the chosen
    member is evaluated and differentiated)."""
    if len(members) == 1:
        return getattr(members[0], method)(x)
    return jax.lax.switch(k, [lambda x, m=m: getattr(m, method)(x) for m in members], x)


class _Substrate:
    """The member ``k`` of ``members`` the drop sits on: φ_s, n_s and the nearest surface point."""

    def __init__(self, members, ref):
        self.members = members
        ref = jax.lax.stop_gradient(ref)
        self.k = jnp.argmax(jnp.stack([m.signed_distance(ref) for m in members]))

    def phi(self, x):
        return _on(self.members, self.k, "signed_distance", x)

    def normal(self, x):
        return _on(self.members, self.k, "normal", x)

    def project(self, x):
        return _on(self.members, self.k, "project", x)


def _setup(state: State, scene: Scene):
    """``(substrate, b, axes, x_drop, x_ambient)``: the substrate, the base point b ``[2]``, the
    base frame ``axes = [t, n]`` as columns ``[2, 2]`` and the drop and ambient positions
    unwrapped around the drop's centroid (global coordinates). The frame is not differentiated."""
    members = _substrate_members(scene)
    drop, ambient = _indices(scene)
    domain = scene.model.domain
    x = state.position
    ref = _drop_reference(x[drop], domain)
    substrate = _Substrate(members, ref)
    b = jax.lax.stop_gradient(substrate.project(ref))
    n = jax.lax.stop_gradient(substrate.normal(b))
    axes = jnp.stack([jnp.stack([n[1], -n[0]]), n], axis=1)
    return substrate, b, axes, ref + _wrap(x[drop] - ref, domain), ref + _wrap(x[ambient] - ref, domain)


def wall_frame(state: State, scene: Scene):
    """``(b, n, t)`` ``[2]`` each: the base point (the surface point of the substrate nearest the
    drop's centroid), the substrate's unit normal into the fluid there and the tangent
    t = (n_y, −n_x) (module docstring)."""
    _, b, axes, _, _ = _setup(state, scene)
    return b, axes[:, 1], axes[:, 0]


def drop_coordinates(state: State, scene: Scene):
    """Drop and ambient positions in the base frame: ``(drop[N1, 2], ambient[N2, 2])``, columns
    (s, u) = ((x − b)·t, (x − b)·n) (module docstring; on a plane u is the height z above it),
    positions first unwrapped around the drop's centroid on periodic axes. 2-D scenes only."""
    _, b, axes, x_drop, x_amb = _setup(state, scene)
    return (x_drop - b) @ axes, (x_amb - b) @ axes


def _soft_extreme(values, mask, temperature, sign=1.0, carry=None):
    """Soft arg-max mean of ``values`` over ``mask`` (sign=-1: arg-min).

    Σ_i m_i e^{s(v_i − v_max)/τ} v_i / Σ_i m_i e^{...}: exactly the maximum when it is attained
    by several particles (no log-sum-exp bias for ties), within ~τ of it otherwise. ``carry``
    (same leading shape as ``values``) is averaged with the same weights and returned too.
    """
    s = sign * values
    top = jax.lax.stop_gradient(jnp.max(jnp.where(mask, s, -jnp.inf)))
    weight = jnp.where(mask, jnp.exp(jnp.where(mask, s - top, 0.0) / temperature), 0.0)
    total = jnp.sum(weight)
    mean = jnp.sum(weight * values) / total
    if carry is None:
        return mean
    return mean, jnp.sum(weight * carry) / total


def _smoothstep(s):
    s = jnp.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def _nearest_ambient(x_drop, x_ambient, k: int, chunk: int = 128):
    """Indices ``[N1, k]`` of the k ambient particles nearest to each drop particle (not differentiated).

    A dense [chunk, N2] distance block at a time (lax.map), so memory stays ~chunk·N2 floats.
    Positions are already unwrapped around the drop, so plain differences are used.
    """
    xd = jax.lax.stop_gradient(x_drop)
    xa = jax.lax.stop_gradient(x_ambient)
    n1 = xd.shape[0]
    n_chunks = -(-n1 // chunk)
    pad = n_chunks * chunk - n1
    xd = jnp.concatenate([xd, jnp.broadcast_to(xd[:1], (pad, xd.shape[1]))]).reshape(n_chunks, chunk, -1)

    def block(xb):
        r2 = jnp.sum((xb[:, None, :] - xa[None, :, :]) ** 2, axis=-1)
        return jax.lax.top_k(-r2, k)[1]

    return jax.lax.map(block, xd).reshape(n_chunks * chunk, k)[:n1]


# ----------------------------------------------------------------------------- interface and fit


def _pairs(state: State, scene: Scene, reach: float, k: int):
    """``(setup, mid[N1, k, 2], w[N1, k], x_drop, x_ambient_of_pair[N1, k, 2])`` of
    `interface_points`, in global (unwrapped) coordinates."""
    m = scene.model
    dx, h = m.dx, m.h
    setup = _setup(state, scene)
    substrate, _, _, x_drop, x_amb = setup
    k = int(min(k, x_amb.shape[0]))
    if k == 0:
        raise ValueError(f"scene '{scene.name}' has no ambient particles (fluid phase 1)")
    idx = _nearest_ambient(x_drop, x_amb, k)
    partner = x_amb[idx]  # [N1, k, dim]
    d = partner - x_drop[:, None, :]
    r2 = jnp.sum(d**2, axis=-1)
    q2 = r2 / (reach * dx) ** 2
    w = jnp.where(q2 < 1.0, (1.0 - q2) ** 2, 0.0)
    mid = x_drop[:, None, :] + 0.5 * d
    w = w * _smoothstep((-substrate.phi(mid) - 3.0 * h) / dx)
    return setup, mid, w, x_drop, partner


def interface_points(state: State, scene: Scene, reach: float = 1.5, k: int = 12):
    """Points on the 1–2 interface and their weights: ``(points[M, 2], weights[M])``, M = N_drop·k,
    the points in the base frame (s, u) of `drop_coordinates`.

    For every drop particle i and each of its k nearest ambient particles j the point is the
    pair midpoint (x_i + x_j)/2 with weight

        w_ij = (1 − (r_ij/r_c)²)²  for r_ij < r_c = ``reach``·dx, else 0
             × S((z_ij − 3h)/dx),   S = smoothstep (0 below 3h, 1 above 3h + dx)

    with z_ij = −φ_s the midpoint's height above the wall, so that pairs across the interface
    (r ≈ dx, √2 dx on a lattice) count and points within 3h of the wall are faded out smoothly
    (the fit stays differentiable). Both factors are smooth in the positions; the choice of the
    k nearest is not differentiated (k = 12 covers every neighbour within 1.5 dx of a
    lattice-like arrangement). Points are unwrapped around the drop centroid on periodic axes.
    """
    (_, b, axes, _, _), mid, w, _, _ = _pairs(state, scene, reach, k)
    return ((mid - b) @ axes).reshape(-1, scene.model.dim), w.reshape(-1)


def _fit_circle(points, weights, n_newton: int = 5):
    """Weighted circle fit: algebraic (Kåsa) start, then Gauss–Newton on the geometric distance.

    Kåsa: minimise Σ w (u² + v² + D u + E v + F)² (linear least squares) in centred, scaled
    coordinates; centre (−D/2, −E/2), R² = (D² + E²)/4 − F. The geometric refinement minimises
    Σ w (|p − c| − R)², removing Kåsa's bias towards small circles on short arcs. Returns (c, R).
    """
    wsum = jnp.sum(weights)
    mean = jnp.sum(weights[:, None] * points, 0) / wsum
    scale = jnp.sqrt(jnp.sum(weights * jnp.sum((points - mean) ** 2, -1)) / wsum)
    u = (points - mean) / scale
    a = jnp.concatenate([u, jnp.ones_like(u[:, :1])], axis=1)
    b = -jnp.sum(u**2, axis=1)
    aw = a * weights[:, None]
    sol = jnp.linalg.solve(aw.T @ a, aw.T @ b)
    c = -0.5 * sol[:2]
    r = jnp.sqrt(jnp.sum(c**2) - sol[2])

    def newton(carry, _):
        c, r = carry
        d = u - c
        dist = jnp.sqrt(jnp.sum(d**2, -1))
        res = dist - r
        jac = jnp.concatenate([-d / dist[:, None], -jnp.ones_like(dist[:, None])], axis=1)
        jw = jac * weights[:, None]
        step = jnp.linalg.solve(jw.T @ jac, -(jw.T @ res))
        return (c + step[:2], r + step[2]), None

    (c, r), _ = jax.lax.scan(newton, (c, r), None, length=n_newton)
    return mean + scale * c, scale * r


def interface_circle(state: State, scene: Scene):
    """Centre ``[2]`` (base frame (s, u), `drop_coordinates`) and radius of the circle fitted to
    `interface_points` (see `_fit_circle`)."""
    points, weights = interface_points(state, scene)
    return _fit_circle(points, weights)


def _circle(state: State, scene: Scene):
    """``(substrate, b, axes, c[2], R, side)``: the fitted circle in global coordinates and the
    side of the drop, +1 inside the circle, −1 outside (the sign of Σ w_ij (|x_j − c| − |x_i − c|)
    over the interface pairs, drop particle i, ambient j; not differentiated)."""
    setup, mid, w, x_drop, partner = _pairs(state, scene, 1.5, 12)
    substrate, b, axes, _, _ = setup
    centre, radius = _fit_circle(((mid - b) @ axes).reshape(-1, 2), w.reshape(-1))
    c = b + axes @ centre
    cs = jax.lax.stop_gradient(c)
    outward = jnp.sqrt(jnp.sum((partner - cs) ** 2, -1)) - jnp.sqrt(jnp.sum((x_drop[:, None, :] - cs) ** 2, -1))
    side = jnp.sign(jax.lax.stop_gradient(jnp.sum(w * outward)))
    return substrate, b, axes, c, radius, side


def _crossings(substrate, b, axes, c, radius):
    """The two crossings ``[2, 2]`` of the circle (c, R) with φ_s = 0 nearest the base point b,
    ordered by s (module docstring); NaN where the circle crosses the wall fewer than twice.

    The circle x(α) = c + R (cos α, sin α) is sampled at `_CIRCLE_SAMPLES` angles (not
    differentiated); each sign change of g(α) = φ_s(x(α)) gives a start by linear
    interpolation, the two nearest b are refined by `_CROSSING_NEWTON` Newton steps
    α ← α − g/g' in the traced c and R, so the result is differentiable (the implicit
    derivative of g(α) = 0)."""
    cs, rs = jax.lax.stop_gradient(c), jax.lax.stop_gradient(radius)
    step = 2.0 * jnp.pi / _CIRCLE_SAMPLES
    alpha = step * jnp.arange(_CIRCLE_SAMPLES, dtype=c.dtype)

    def on_circle(centre, r, a):
        return centre + r * jnp.stack([jnp.cos(a), jnp.sin(a)], axis=-1)

    g = substrate.phi(on_circle(cs, rs, alpha))
    g_next = jnp.roll(g, -1)
    cross = (g > 0) != (g_next > 0)
    start = alpha + step * jnp.where(cross, g / jnp.where(cross, g - g_next, 1.0), 0.5)
    distance = jnp.where(cross, jnp.sqrt(jnp.sum((on_circle(cs, rs, start) - b) ** 2, -1)), jnp.inf)
    nearest, pick = jax.lax.top_k(-distance, 2)
    a = start[pick]

    def g_of(a):
        return substrate.phi(on_circle(c, radius, a))

    for _ in range(_CROSSING_NEWTON):
        value, slope = jax.jvp(g_of, (a,), (jnp.ones_like(a),))
        a = a - value / slope
    points = on_circle(c, radius, a)
    points = jnp.where(jnp.isfinite(nearest)[:, None], points, jnp.nan)
    order = jnp.argsort(jax.lax.stop_gradient((points - b) @ axes[:, 0]))
    return points[order]


def contact_points(state: State, scene: Scene):
    """The two contact points ``[2, 2]`` (global coordinates, the first at the smaller s): the
    intersections of the fitted interface circle (`interface_circle`) with the substrate's
    surface φ_s = 0 nearest the base point, Newton-refined and differentiable (`_crossings`).
    NaN if the circle does not cross the wall twice."""
    substrate, b, axes, c, radius, _ = _circle(state, scene)
    return _crossings(substrate, b, axes, c, radius)


def contact_angles(state: State, scene: Scene):
    """Contact angles ``[2]`` in degrees, inside the drop, at the two `contact_points` against
    the local wall normal (docs/method.md §10.2):

        cos θ = n_i·n_s,   n_i = ±(x_c − c)/R,

    n_s the substrate's normal into the fluid at the contact point x_c and n_i the interface
    normal out of the drop, + when the drop lies inside its fitted circle, − outside (a drop on
    a concave wall can lie outside it; the side from the interface pairs, `_circle`). On a flat
    wall cos θ = −z_c/R, z_c the circle centre's height: the centre below the wall gives
    θ < 90°, above it θ > 90°. Valid for caps (θ from ~20° to ~160°; the arc above 3h must hold
    enough points, so very flat caps need a fine dx). NaN without interface points or crossings.
    """
    substrate, b, axes, c, radius, side = _circle(state, scene)
    points = _crossings(substrate, b, axes, c, radius)
    n_i = side * (points - c) / radius
    cos_theta = jnp.clip(jnp.sum(n_i * substrate.normal(points), axis=-1), -1.0 + 1e-12, 1.0 - 1e-12)
    return jnp.degrees(jnp.arccos(cos_theta))


def contact_angle(state: State, scene: Scene):
    """Contact angle in degrees, measured inside the drop: the mean of the two `contact_angles`
    (the circle fit to the interface points more than 3h above the wall, its crossings of the
    wall and the angle against the local normal there)."""
    return jnp.mean(contact_angles(state, scene))


def _surface_length(substrate, a, b):
    """Length along the surface from a to b ``[2]``: the polyline through the surface points
    nearest `_SURFACE_SEGMENTS` + 1 equally spaced points of the chord (`Shape.project`),
    exact on a plane, within (Δα/K)²/24 of an arc Δα of a circle."""
    f = jnp.linspace(0.0, 1.0, _SURFACE_SEGMENTS + 1, dtype=a.dtype)[:, None]
    points = substrate.project(a + f * (b - a))
    return jnp.sum(jnp.sqrt(jnp.sum(jnp.diff(points, axis=0) ** 2, -1)))


def wetted_length(state: State, scene: Scene):
    """Length of the wetted wall between the two `contact_points`, along the surface: the
    surface distance from each contact point to the base point b (`wall_frame`), summed
    (`_surface_length`; right as long as b lies on the wetted part, as it does under a drop's
    centroid). On a plane |x_1 − x_2|, on a circle wall the arc R_w Δα."""
    substrate, b, axes, c, radius, _ = _circle(state, scene)
    points = _crossings(substrate, b, axes, c, radius)
    return _surface_length(substrate, points[0], b) + _surface_length(substrate, b, points[1])


def _drop_s_z(state: State, scene: Scene):
    """s of the base frame and the height z = −φ_s above the substrate ``[N1]`` of the drop particles."""
    substrate, b, axes, x_drop, _ = _setup(state, scene)
    return (x_drop - b) @ axes[:, 0], -substrate.phi(x_drop)


def _rows(z, dx, n_rows):
    """Hard membership of the fluid rows r = 0..n_rows−1: r dx <= z < (r + 1) dx."""
    return [(z >= r * dx) & (z < (r + 1) * dx) for r in range(n_rows)]


def contact_angle_simple(state: State, scene: Scene, n_rows: int = 2):
    """The paper's cruder estimate from the wall-closest interface particles, in degrees.

    Exactly, with s of the base frame (`drop_coordinates`) and z the height above the wall: the
    drop particles are sorted into fluid rows by height, row r = {r dx <= z < (r + 1) dx}, r = 0..n_rows−1
    (default: the first two rows). In each row the outermost drop particle on the right and on
    the left are located by a soft arg-max / arg-min of s (temperature dx/20; exact for a unique
    or tied maximum), giving points (s_r, z_r). On each side a straight line s = a + b z is
    fitted through these points (for two rows: the line through the two outermost particles)
    and the angle inside the drop between the wall and that line is taken:
        right side  θ_R = atan2(1, −b_R),   left side  θ_L = atan2(1, b_L),
    (b = ds/dz of the interface; a drop that widens towards the wall, b_R < 0, has θ < 90°).
    The result is (θ_L + θ_R)/2. On a perfect lattice the outermost s jump by whole dx, so
    with two rows this resolves only 90°, 45° (±), 26.6°, ... — it is the paper's "simple
    estimation", useful as a cross-check of `contact_angle`, not as a precise measurement.
    Row membership is piecewise constant (no gradient through it); the gradient with respect
    to the outermost particles' positions is exact. A flat-wall estimate: on a curved wall s
    runs along the tangent at the base point, not along the surface.
    """
    if n_rows < 2:
        raise ValueError(f"n_rows must be >= 2 (a slope needs two rows), got {n_rows}")
    dx = scene.model.dx
    s, z = _drop_s_z(state, scene)
    tau = _SOFT_MAX_TEMPERATURE * dx
    rows = _rows(z, dx, n_rows)
    right = [_soft_extreme(s, m, tau, 1.0, carry=z) for m in rows]
    left = [_soft_extreme(s, m, tau, -1.0, carry=z) for m in rows]

    def slope(points):
        ss = jnp.stack([p[0] for p in points])
        zs = jnp.stack([p[1] for p in points])
        zm, sm = jnp.mean(zs), jnp.mean(ss)
        return jnp.sum((zs - zm) * (ss - sm)) / jnp.sum((zs - zm) ** 2)

    theta_r = jnp.arctan2(1.0, -slope(right))
    theta_l = jnp.arctan2(1.0, slope(left))
    return jnp.degrees(0.5 * (theta_r + theta_l))


# ----------------------------------------------------------------------------- height, base


def drop_height(state: State, scene: Scene):
    """Height e of the drop above the wall: (soft) max of the drop particles' z = −φ_s, + dx/2.

    The soft maximum (temperature dx/20, see `_soft_extreme`) equals the maximum when the top
    is a row of tied particles and is differentiable in the positions. Compare with
    ``theory.circular_cap(area, θ)["height"]`` (lattice caps agree to within dx/2).
    """
    dx = scene.model.dx
    _, z = _drop_s_z(state, scene)
    top = _soft_extreme(z, jnp.ones(z.shape[0], bool), _SOFT_MAX_TEMPERATURE * dx)
    return top + 0.5 * dx


def base_width(state: State, scene: Scene):
    """Contact base 2a: s-extent of the drop particles of the first fluid row (z < dx), + dx.

    Soft max minus soft min (temperature dx/20). Row membership is piecewise constant. For
    θ > 90° the first row (at dx/2) is up to ~dx|cot θ| wider than the contact base itself.
    On a curved wall s runs along the tangent at the base point: this is the chord of the
    first layer, not the length along the surface (`wetted_length`).
    """
    dx = scene.model.dx
    s, z = _drop_s_z(state, scene)
    first = _rows(z, dx, 1)[0]
    tau = _SOFT_MAX_TEMPERATURE * dx
    return _soft_extreme(s, first, tau, 1.0) - _soft_extreme(s, first, tau, -1.0) + dx


def contact_angle_from_shape(state: State, scene: Scene):
    """Circular-cap cross-check θ = 2 arctan(2 e/base) in degrees (docs/method.md §10.2), from
    `drop_height` and `base_width`. Exact for a circular cap; biased by gravity or a non-cap shape."""
    return jnp.degrees(2.0 * jnp.arctan(2.0 * drop_height(state, scene) / base_width(state, scene)))


__all__ = ["wall_frame", "drop_coordinates", "interface_points", "interface_circle", "contact_points", "contact_angles",
           "contact_angle", "wetted_length", "contact_angle_simple", "contact_angle_from_shape", "drop_height", "base_width"]
