"""Colour gradient, CSS stress and surface force on the planar interfaces of the periodic
two-phase lattice (docs/method.md §5; `planar_lattice`): row values, tracelessness, locality and
the force balance across a flat interface."""
import numpy as np
import pytest

from planar_lattice import DIST, DX, NX, PHASE, Y, Y_INTERFACES, force_scale, planar_scene, prepared, surface_parts


@pytest.fixture(scope="module")
def rest_sigma():
    """Density jump ρ = 1 | 10 at rest with σ¹² = 1."""
    return prepared(planar_scene(sigma=1.0))


@pytest.fixture(scope="module")
def surface_at_rest(rest_sigma):
    scene, state, nbrs = rest_sigma
    out = surface_parts(state.position, nbrs, scene.particles, scene.params, model=scene.model)
    return tuple(np.asarray(o) for o in out)


# ----------------------------------------------------------------------------- §5 planar interface


def test_planar_colour_gradient(surface_at_rest):
    """Σ over one side's particle rows of |∇C| Δx = 0.5004 (rows: 0.4629, 0.0375, 0).

    METHOD quotes these for V = Δx²; with V = 1/σ_i = Δx²/1.000063 (library) the rows are
    0.462833 and 0.037533, inside the 1e-4 tolerance, which still catches a missing V or Δx.
    """
    grads, _, _, _ = surface_at_rest
    other = 1 - PHASE
    g = grads[np.arange(len(PHASE)), other]  # ∇C towards the other phase, [N, 2]
    mag = np.linalg.norm(g, axis=-1) * DX
    for phase in (0, 1):
        for y_int in Y_INTERFACES:
            side = (PHASE == phase) & (np.abs(Y - y_int) < 5 * DX)
            rows = {d: mag[side & np.isclose(DIST, d)] for d in (0.5, 1.5, 2.5, 3.5)}
            assert all(len(v) == NX for v in rows.values())
            np.testing.assert_allclose(rows[0.5], 0.4629, atol=1e-4)
            np.testing.assert_allclose(rows[1.5], 0.0375, atol=1e-4)
            np.testing.assert_allclose(rows[2.5], 0.0, atol=1e-12)
            assert np.all(rows[3.5] == 0.0)
            assert rows[0.5].mean() + rows[1.5].mean() == pytest.approx(0.5004, abs=1e-4)
            # ∇C points from i into the other phase, normal to the interface.
            gy = g[side & (DIST < 2), 1]
            sign = np.sign(y_int - Y[side & (DIST < 2)])
            assert np.all(gy * sign > 0)
            assert np.max(np.abs(g[side, 0])) <= 1e-12 / DX


def test_planar_stress_is_traceless_css(surface_at_rest):
    """Π = σ|g|(I/d − n n): traceless, symmetric; on a flat interface (n = ±y) in 2-D,
    Π_xx = +σ|g|/2 (tension along the interface) and Π_yy = −σ|g|/2."""
    grads, pi, _, _ = surface_at_rest
    g = np.linalg.norm(grads[np.arange(len(PHASE)), 1 - PHASE], axis=-1)
    sigma = 1.0
    scale = sigma / DX
    np.testing.assert_allclose(np.trace(pi, axis1=1, axis2=2), 0.0, atol=1e-12 * scale)
    np.testing.assert_allclose(pi, np.swapaxes(pi, 1, 2), atol=1e-12 * scale)
    np.testing.assert_allclose(pi[:, 0, 0], 0.5 * sigma * g, rtol=1e-12, atol=1e-12 * scale)
    np.testing.assert_allclose(pi[:, 1, 1], -0.5 * sigma * g, rtol=1e-12, atol=1e-12 * scale)
    np.testing.assert_allclose(pi[:, 0, 1], 0.0, atol=1e-12 * scale)
    assert np.all(pi[:, 0, 0][DIST < 2] > 0)


def test_surface_stress_and_force_are_local(surface_at_rest, rest_sigma):
    """Π_i needs a neighbour of the other phase, so Π = 0 exactly farther than r_c = 3h from
    the interface; ∇·Π at i also sees the Π_j of its neighbours, so the surface force is
    exactly zero only farther than 2 r_c = 6h (on this lattice it is already zero beyond 4h;
    the row at 3.5h still feels the stress of the row at 1.5h: |a| ≈ 0.28 against ≈ 43 on the
    interface rows)."""
    _, pi, f_surf, _ = surface_at_rest
    assert np.all(pi[DIST > 3.0] == 0.0)
    assert np.all(f_surf[DIST > 6.0] == 0.0)
    assert np.max(np.abs(f_surf[DIST > 4.0])) <= 1e-12 * 1.0 / (1.0 * DX**2)
    assert np.max(np.abs(f_surf[DIST < 2])) > 1.0  # the test is not vacuous
    scene, state, _ = rest_sigma
    # Far from the interfaces the total acceleration is the at-rest one: zero.
    assert np.max(np.abs(np.asarray(state.acceleration)[DIST > 6.0])) <= 1e-13 * force_scale(scene)


def test_flat_interface_forces(surface_at_rest, rest_sigma):
    """No tangential force on any particle of a flat periodic interface; the normal surface
    force pulls each side away from the interface (it is balanced by the pressure dip of the
    interface layer, METHOD §3) and the two sides cancel."""
    scene, state, _ = rest_sigma
    acc = np.asarray(state.acceleration)
    assert np.max(np.abs(acc[:, 0])) <= 1e-13 * force_scale(scene)
    _, _, f_surf, _ = surface_at_rest
    assert np.max(np.abs(f_surf[:, 0])) <= 1e-12 / DX**2
    m = np.asarray(scene.particles.mass)
    force_y = m * f_surf[:, 1]
    sigma = 1.0
    for y_int in Y_INTERFACES:
        near = np.abs(Y - y_int) < 8 * DX
        below, above = near & (Y < y_int), near & (Y > y_int)
        per_column_below = force_y[below].sum() / NX
        per_column_above = force_y[above].sum() / NX
        # Continuum: ∂_y Π_yy = −(σ/2) δ'(y) integrates to ∓(σ/2) δ(0) Δx per column and side,
        # δ(0) Δx ≈ 0.46–0.5; the discrete value is 0.2156 σ. A sign error or a factor 2 fails.
        assert -0.26 * sigma < per_column_below < -0.18 * sigma
        assert per_column_above == pytest.approx(-per_column_below, rel=1e-10)
    assert abs(force_y.sum()) <= 1e-12 * np.abs(force_y).sum()
