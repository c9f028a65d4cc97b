"""Shape of a drop on a flat wall from particle positions: contact angle, height, base width (2-D).

All functions take ``(state, scene)`` like the other observables; the drop is fluid phase 0
(user phase 1) and the ambient fluid phase 1. The wall is read from ``scene.walls``
(`sphjax.geometry.Walls`): the drop sits on *the plane whose surface is nearest the drop's
centroid* (the largest signed distance φ_k there, `geometry.Walls.nearest`), and every quantity
is measured in that plane's frame (`drop_coordinates`):

    s = (x − p)·t   along the wall,     z = (x − p)·n   the height above it,

with p the plane's point, n its unit normal into the fluid and t = (n_y, −n_x) the tangent (for
the floor of the channel, n = (0, 1): s = x, z = y). The results are therefore the same for a
wall at any angle. They are jittable with the scene closed over
(``jax.jit(functools.partial(fn, scene=scene))``, as `sphjax.simulate` does for the scene's
observables): which particle is drop, ambient or wall is static (taken from ``scene.particles``
on the host), only the positions are traced. They are differentiable in the positions wherever
a maximum, a row membership or the choice of the nearest plane does not switch.

Periodic axes: positions are unwrapped around the drop's circular-mean centroid first, so a
drop that straddles the periodic boundary is measured correctly (as long as it is narrower
than the box); the wall's planes must then run along the periodic axes (as the channel's do).

* `wall_frame` — the plane the drop sits on: its point, normal and tangent.
* `drop_coordinates` — drop and ambient positions in the wall frame (s, z).
* `interface_points` — points on the 1–2 interface with smooth weights, in the wall frame.
* `interface_circle` — weighted circle fit to those points (Kåsa, then Gauss–Newton).
* `contact_angle` — θ (degrees, inside the drop) from the fitted circle, docs/method.md §10.2.
* `contact_angle_simple` — the paper's cruder estimate from the wall-closest drop particles.
* `contact_angle_from_shape` — 2 arctan(2 e/base), the circular-cap cross-check.
* `drop_height`, `base_width` — e and 2a for comparison with `theory.circular_cap`.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from .model import Scene, State

# Softness of the maxima, in units of dx: a neighbour dx below the top enters with e^-20.
_SOFT_MAX_TEMPERATURE = 1.0 / 20.0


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
    """Centroid of the drop particles: circular mean on periodic axes, plain mean otherwise."""
    lo = jnp.asarray(domain.lo, dtype=x_drop.dtype)
    length = jnp.asarray(domain.length, dtype=x_drop.dtype)
    ang = 2 * jnp.pi * (x_drop - lo) / length
    circ = lo + length * jnp.arctan2(jnp.mean(jnp.sin(ang), 0), jnp.mean(jnp.cos(ang), 0)) / (2 * jnp.pi)
    return jnp.where(jnp.asarray(domain.periodic), circ, jnp.mean(x_drop, 0))


def _wall_frame(ref, scene: Scene):
    """Point p, unit normal n into the fluid and tangent t = (n_y, −n_x) ``[2]`` each of the plane
    of ``scene.walls`` whose surface is nearest the point ``ref`` (the drop's centroid)."""
    walls = scene.walls
    if walls is None:
        raise ValueError(f"scene '{scene.name}' has no walls (scene.walls is None): the drop-shape observables "
                         f"measure a drop on a wall")
    points = jnp.asarray([p.point for p in walls.planes], ref.dtype)
    normals = jnp.asarray([p.normal for p in walls.planes], ref.dtype)
    k = walls.nearest(jax.lax.stop_gradient(ref))
    n = normals[k]
    return points[k], n, jnp.stack([n[1], -n[0]])


def wall_frame(state: State, scene: Scene):
    """``(p, n, t)`` ``[2]`` each: a point, the unit normal into the fluid and the tangent
    t = (n_y, −n_x) of the plane the drop sits on, the plane of ``scene.walls`` whose surface is
    nearest the drop's centroid."""
    drop, _ = _indices(scene)
    return _wall_frame(_drop_reference(state.position[drop], scene.model.domain), scene)


def drop_coordinates(state: State, scene: Scene):
    """Drop and ambient positions in the frame of the wall the drop sits on: ``(drop[N1, 2],
    ambient[N2, 2])``, columns (s, z) = ((x − p)·t, (x − p)·n) (module docstring), positions first
    unwrapped around the drop's centroid on periodic axes. 2-D scenes only."""
    if scene.model.dim != 2:
        raise ValueError(f"scene '{scene.name}': the drop-shape observables are 2-D, got dim={scene.model.dim}")
    drop, ambient = _indices(scene)
    domain = scene.model.domain
    x = state.position
    ref = _drop_reference(x[drop], domain)
    p, n, t = _wall_frame(ref, scene)
    axes = jnp.stack([t, n], axis=1)  # [2, 2]: (x − p) @ axes = (s, z)
    return (ref + _wrap(x[drop] - ref, domain) - p) @ axes, (ref + _wrap(x[ambient] - ref, domain) - p) @ axes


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


def interface_points(state: State, scene: Scene, reach: float = 1.5, k: int = 12):
    """Points on the 1–2 interface and their weights: ``(points[M, 2], weights[M])``, M = N_drop·k,
    the points in the wall frame (s, z) of `drop_coordinates`.

    For every drop particle i and each of its k nearest ambient particles j the point is the
    pair midpoint (x_i + x_j)/2 with weight

        w_ij = (1 − (r_ij/r_c)²)²  for r_ij < r_c = ``reach``·dx, else 0
             × S((z_ij − 3h)/dx),   S = smoothstep (0 below 3h, 1 above 3h + dx)

    with z_ij the midpoint's height above the wall, so that pairs across the interface (r ≈ dx,
    √2 dx on a lattice) count and points within 3h of the wall are faded out smoothly (the fit
    stays differentiable). Both factors are smooth in the positions; the choice of the k nearest
    is not differentiated (k = 12 covers every neighbour within 1.5 dx of a lattice-like
    arrangement). Points are unwrapped around the drop centroid on periodic axes.
    """
    m = scene.model
    dx, h = m.dx, m.h
    x_drop, x_amb = drop_coordinates(state, scene)
    k = int(min(k, x_amb.shape[0]))
    if k == 0:
        raise ValueError(f"scene '{scene.name}' has no ambient particles (fluid phase 1)")
    idx = _nearest_ambient(x_drop, x_amb, k)
    d = x_amb[idx] - x_drop[:, None, :]  # [N1, k, dim]
    r2 = jnp.sum(d**2, axis=-1)
    q2 = r2 / (reach * dx) ** 2
    w = jnp.where(q2 < 1.0, (1.0 - q2) ** 2, 0.0)
    mid = x_drop[:, None, :] + 0.5 * d
    w = w * _smoothstep((mid[..., 1] - 3.0 * h) / dx)
    return mid.reshape(-1, m.dim), w.reshape(-1)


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
    """Centre ``[2]`` (wall frame (s, z), `drop_coordinates`) and radius of the circle fitted to
    `interface_points` (see `_fit_circle`)."""
    points, weights = interface_points(state, scene)
    return _fit_circle(points, weights)


def contact_angle(state: State, scene: Scene):
    """Contact angle in degrees, measured inside the drop (docs/method.md §10.2).

    Circle fit to the interface points more than 3h above the wall (`interface_points`,
    `interface_circle`), then θ = arccos(−z_c/R_fit), z_c the centre's height above the wall
    (`drop_coordinates`): the centre below the wall gives
    θ < 90°, above it θ > 90°. Valid for caps (θ from ~20° to ~160°; the arc above 3h must
    hold enough points, so very flat caps need a fine dx). NaN if there are no interface points.
    """
    centre, radius = interface_circle(state, scene)
    cos_theta = jnp.clip(-centre[1] / radius, -1.0 + 1e-12, 1.0 - 1e-12)
    return jnp.degrees(jnp.arccos(cos_theta))


def _rows(z, dx, n_rows):
    """Hard membership of the fluid rows r = 0..n_rows−1: r dx <= z < (r + 1) dx."""
    return [(z >= r * dx) & (z < (r + 1) * dx) for r in range(n_rows)]


def contact_angle_simple(state: State, scene: Scene, n_rows: int = 2):
    """The paper's cruder estimate from the wall-closest interface particles, in degrees.

    Exactly, in the wall frame (s, z) of `drop_coordinates`: the drop particles are sorted into
    fluid rows by height above the wall, row r = {r dx <= z < (r + 1) dx}, r = 0..n_rows−1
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
    to the outermost particles' positions is exact.
    """
    if n_rows < 2:
        raise ValueError(f"n_rows must be >= 2 (a slope needs two rows), got {n_rows}")
    dx = scene.model.dx
    drop, _ = drop_coordinates(state, scene)
    s, z = drop[:, 0], drop[:, 1]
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
    """Height e of the drop above the wall: (soft) max of the drop particles' z, + dx/2.

    The soft maximum (temperature dx/20, see `_soft_extreme`) equals the maximum when the top
    is a row of tied particles and is differentiable in the positions. Compare with
    ``theory.circular_cap(area, θ)["height"]`` (lattice caps agree to within dx/2).
    """
    dx = scene.model.dx
    drop, _ = drop_coordinates(state, scene)
    top = _soft_extreme(drop[:, 1], jnp.ones(drop.shape[0], bool), _SOFT_MAX_TEMPERATURE * dx)
    return top + 0.5 * dx


def base_width(state: State, scene: Scene):
    """Contact base 2a: s-extent of the drop particles of the first fluid row (z < dx), + dx.

    Soft max minus soft min (temperature dx/20). Row membership is piecewise constant. For
    θ > 90° the first row (at dx/2) is up to ~dx|cot θ| wider than the contact base itself.
    """
    dx = scene.model.dx
    drop, _ = drop_coordinates(state, scene)
    s, z = drop[:, 0], drop[:, 1]
    first = _rows(z, dx, 1)[0]
    tau = _SOFT_MAX_TEMPERATURE * dx
    return _soft_extreme(s, first, tau, 1.0) - _soft_extreme(s, first, tau, -1.0) + dx


def contact_angle_from_shape(state: State, scene: Scene):
    """Circular-cap cross-check θ = 2 arctan(2 e/base) in degrees (docs/method.md §10.2), from
    `drop_height` and `base_width`. Exact for a circular cap; biased by gravity or a non-cap shape."""
    return jnp.degrees(2.0 * jnp.arctan(2.0 * drop_height(state, scene) / base_width(state, scene)))


__all__ = ["wall_frame", "drop_coordinates", "interface_points", "interface_circle", "contact_angle", "contact_angle_simple",
           "contact_angle_from_shape", "drop_height", "base_width"]
