"""Generalized wall boundary condition of Adami, Hu & Adams (2012), docs/method.md §6.

Wall particles are fixed. At each force evaluation each wall particle w takes a pressure and a
ghost velocity extrapolated from its fluid neighbours f (sums over fluid only):

    Σ_W = Σ_f W_wf
    p_w = [ Σ_f p_f W_wf + (g − a_w) · Σ_f ρ_f (x_w − x_f) W_wf ] / Σ_W        (Adami 2012 eq. 27)
    ṽ_w = Σ_f v_f W_wf / Σ_W                                                  (eq. 22)
    v_w = 2 v_prescribed − ṽ_w = −ṽ_w   for a fixed no-slip wall              (eq. 23)

A wall particle without fluid neighbours gets p_w = χ and ṽ_w = 0. With a surface stress the
pressure is then corrected so that the normal traction, not the pressure alone, is continuous
(`traction_wall_pressure`, every wall treatment).

The weights W_wf are those of `wall_neighbours`, one set for every wall average (pressure,
velocity, mirrored stress, image colour). The treatments "original" and "image"
(`Model.contact_line`) take the kernel W(|x_w − x_f|, h) itself (Shepard averages).
"smooth_image" moves the weights to the wall particle's mirror point x_m = x_w + 2 d_w n_w (d_w
its depth below the wall surface, n_w the normal into the fluid; the scene builder supplies
2 d_w n_w as ``particles.wall_mirror``) with a narrower kernel, W(|x_m − x_f|, h_m),
h_m = `MIRROR_H` Δx, of the model's kernel: each wall particle then carries the fluid's fields
at the point it mirrors, not a copy blurred along the wall over its 3h disc, and the wall's
colour, stress and pressure are blurred alike (experiments/README.md, "The mirror point"). Its
limits: the mean sees only the fluid the pair list holds for every wall particle, that within
cutoff + skin/2 (3.25 Δx at h = Δx) of the wall particle itself. So the second wall row sees
the lower part of its mirror disc (out to 3.25 Δx, its mirror point being 3 Δx away), and the
third row, 5 Δx from its mirror point, none (it keeps p_w = χ, ṽ_w = 0 and no stress; it is
out of reach of fluid above y = Δx/2). The first row's disc reaches into the wall, where there
is no fluid, so its mean lies a little above the mirror point.

Every sum runs over the wall particles' rows of the pair list only (``particles.wall_ids``),
and the results are written into the wall entries of the per-particle arrays.
"""
from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp

from ..kernels import kernel_functions
from ..model import Model, Params, Particles
from ..neighbours import Pairs, safe_sqrt

MIRROR_H = 0.5  # h_m / Δx of the mirror-point weights ("smooth_image"; experiments/README.md, "The mirror point")


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class WallNeighbours:
    """The wall particles' rows of the pair list and the weights of every wall average:
    ``rows`` (`Pairs` of the wall rows), ``w[N_w, K]`` (zero for wall neighbours), ``total[N_w]``
    = Σ_f w, and ``normal[N_w, d]``, the unit normal into the fluid (zero without fluid in reach)."""

    rows: Pairs
    w: jax.Array
    total: jax.Array
    normal: jax.Array

    @property
    def has_fluid(self):
        return self.total > 0

    def average(self, values, empty=0.0):
        """Σ_f a_f w_wf / Σ_f w_wf of per-particle ``values[N, ...]`` at each wall particle,
        ``[N_w, ...]``; ``empty`` where no fluid is in reach."""
        extra = (1,) * (values.ndim - 1)
        num = self.rows.sum(self.w.reshape(self.w.shape + extra) * self.rows.gather(values))
        present = self.has_fluid.reshape(self.total.shape + extra)
        return jnp.where(present, num / jnp.where(present, self.total.reshape(present.shape), 1.0), empty)


def wall_neighbours(pairs: Pairs, particles: Particles, model: Model) -> WallNeighbours:
    """The weights of the model's wall average (module docstring) on the wall rows.

    Shepard ("original", "image"): w_wf = W(|x_w − x_f|, h) and n_w ∝ Σ_f ∇_w W_wf (the
    gradient points from w towards its fluid neighbours). Mirror point ("smooth_image"):
    w_wf = W(|x_w + m_w − x_f|, h_m) for fluid within cutoff + skin/2 of w,
    m_w = ``particles.wall_mirror``, and n_w = m_w/|m_w|. W is the model's kernel."""
    rows = pairs.rows(particles.wall_ids)
    fluid = ~rows.gather(particles.is_wall)
    if model.mirror_average:
        # the pairs the list holds at every step: walls are fixed and the list is rebuilt before
        # any particle moves skin/2, so every pair within cutoff + skin/2 is listed
        reach = rows.listed & (rows.r < model.cutoff + 0.5 * model.skin * model.dx)
        mirror = particles.wall_mirror.astype(rows.x_ij.dtype)
        # x_ij = x_w − x_f; safe at r_m = 0, where the initial lattice puts the first rows' particles
        r_m = safe_sqrt(jnp.sum((rows.x_ij + mirror[:, None, :]) ** 2, axis=-1))
        kernel_w = kernel_functions(model.kernel)[0]
        w = jnp.where(fluid & reach, kernel_w(r_m, MIRROR_H * model.dx, model.dim), 0.0)
        total = rows.sum(w)
        g = jnp.where((total > 0)[:, None], mirror, 0.0)
    else:
        fluid = fluid & rows.mask
        w = jnp.where(fluid, rows.w, 0.0)
        total = rows.sum(w)
        g = rows.sum(jnp.where(fluid[..., None], rows.grad_w(), 0.0))
    norm2 = jnp.sum(g**2, axis=-1, keepdims=True)
    present = norm2 > 0
    normal = jnp.where(present, g / jnp.sqrt(jnp.where(present, norm2, 1.0)), 0.0)
    return WallNeighbours(rows=rows, w=w, total=total, normal=normal)


def wall_pressure(wall: WallNeighbours, pressure, density, particles: Particles, params: Params, gravity: bool):
    """Extrapolated wall pressure p_w (Adami 2012 eq. 27); fluid entries are returned unchanged."""
    p_w = wall.average(pressure, empty=params.chi)
    if gravity:
        rho_x = wall.rows.sum((wall.w * wall.rows.gather(density))[..., None] * wall.rows.x_ij)
        p_w = p_w + (rho_x @ params.gravity) / jnp.where(wall.has_fluid, wall.total, 1.0)
    return pressure.at[particles.wall_ids].set(p_w)


def traction_wall_pressure(wall: WallNeighbours, pressure, surface_stress, particles: Particles):
    """Wall pressure that makes the normal traction −p + Π_nn continuous across the wall,

        p_w ← p_w + Π_w,nn − Σ_f Π_f,nn W_wf / Σ_f W_wf ,   Π_nn = n_w · Π · n_w ,

    for surface stresses ``surface_stress[N, d, d]`` (wall rows: the wall particles' own stress)
    and the Adami pressure p_w already in ``pressure``; fluid entries are returned unchanged.

    Why: Adami's p_w (eq. 27) extrapolates the momentum balance ∇p = ρ(g − a), which holds
    for the pressure alone only where there is no surface stress. In a fluid–wall layer the
    fluid's normal balance lowers p by the isotropic part of the CSS stress (Π_nn = −σ|∇C|/2 in
    2-D), and eq. 27 copies that dip into every wall row, whose own |∇C| decays into the wall:
    the wall half of the layer then carries more than σ/2 of tangential tension, and the wall
    tensions act too strongly on the contact line. The same balance with the full stress,
    ∇·(−p I + Π) = ρ(g − a) along n_w, gives the correction above; on a flat wall each half of
    the layer then carries σ/2 (tests/test_wetting.py; experiments/README.md, "Wall pressure").
    For "smooth_image" the wall's own Π_nn is the mirrored average's, so the correction vanishes.
    Walls without fluid in reach (zero normal) are unchanged."""
    n = wall.normal
    nn = n[:, :, None] * n[:, None, :]
    own = jnp.sum(surface_stress[particles.wall_ids] * nn, axis=(1, 2))
    fluid = jnp.sum(wall.average(surface_stress) * nn, axis=(1, 2))
    return pressure.at[particles.wall_ids].add(own - fluid)


def wall_velocity(wall: WallNeighbours, velocity, particles: Particles):
    """Ghost velocity of wall particles for the no-slip viscous term: −ṽ_w (eq. 22–23)."""
    return velocity.at[particles.wall_ids].set(-wall.average(velocity))


def mirrored_wall_stress(wall: WallNeighbours, stress, particles: Particles):
    """Symmetry condition for a stress at the wall ("smooth_image"), zero on fluid rows:

        Π_w = R Π̃_w R,   R = I − 2 n_w n_w,   Π̃_w = Σ_f Π_f W_wf / Σ_f W_wf

    the fluid stress extrapolated into the wall and reflected in its surface. The normal
    traction (Π_nn) is continuous across the wall, the shear traction (Π_nt) is odd, so the pair
    sum passes the fluid no tangential force from the fluid–fluid stress at the wall (a plain
    extrapolation, without the reflection, would cancel the interface's pull on the contact line).
    """
    mirrored = reflected_in_wall(wall.average(stress), wall.normal)
    return jnp.zeros_like(stress).at[particles.wall_ids].set(mirrored)


def reflected_in_wall(stress, normal):
    """R Π R with R = I − 2 n n, for wall-row stresses ``stress[N_w, d, d]`` and unit normals
    ``normal[N_w, d]``: the normal traction Π_nn is kept, the shear traction Π_nt changes sign."""
    d = normal.shape[-1]
    reflect = jnp.eye(d, dtype=normal.dtype) - 2.0 * normal[:, :, None] * normal[:, None, :]
    return jnp.einsum("nab,nbc,ncd->nad", reflect, stress, reflect)
