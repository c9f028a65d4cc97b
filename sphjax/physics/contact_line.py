"""The contact-line stress condition of Adami, Hu & Adams: wall particles take an image phase.

`image_phase` gives every wall particle the phase of its nearest fluid particle; the fluid–fluid
colour gradient then counts wall particles of image phase l as phase l, which continues the
fluid–fluid interface through the wall and balances the stress at the triple point
(paper §III; METHOD.md §7.2). `smooth_image_colour` is the continuous alternative: the
kernel-weighted mean colour of the fluid neighbours. `image_colour` gives either as a colour
matrix ``[N, P]`` and `stress_coefficients` assembles who feels which stress.
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

from ..kernels import CUTOFF_RATIO, quintic_w

from ..model import Model, Params, Particles
from ..neighbours import Pairs

NO_IMAGE = -1


def image_phase(pairs: Pairs, particles: Particles, search_radius: float):
    """Phase of the nearest fluid neighbour (within ``search_radius``) of each wall particle.

    Fluid particles keep their own phase; a wall particle with no fluid particle in reach gets
    `NO_IMAGE`. Ties in distance go to the first neighbour in list order (deterministic).
    The search reaches a little beyond the kernel cutoff (``search_radius`` = cutoff + skin/2,
    which the skin list holds exactly) so that the deepest wall row still finds the fluid.
    """
    rows = pairs.rows(particles.wall_ids)
    fluid_j = rows.listed & ~rows.gather(particles.is_wall) & (rows.r < search_radius)
    distance = jnp.where(fluid_j, rows.r, jnp.inf)
    nearest = jnp.argmin(distance, axis=1)
    nearest_phase = particles.phase[jnp.take_along_axis(rows.idx, nearest[:, None], axis=1)[:, 0]]
    wall_image = jnp.where(jnp.any(fluid_j, axis=1), nearest_phase, NO_IMAGE)
    return particles.phase.at[particles.wall_ids].set(wall_image)


def smooth_image_colour(pairs: Pairs, particles: Particles, search_radius: float, n_phases: int, dim: int):
    """Image colour of each wall particle w as the Shepard mean of its fluid neighbours' colours,

        C̃_w^l = Σ_f W̃_wf [phase_f = l] / Σ_f W̃_wf ,

    with the quintic kernel W̃ of support ``search_radius`` (cutoff + skin/2, so that the deepest
    wall row still sees fluid). Unlike the nearest-neighbour `image_phase` it changes
    continuously as fluid particles move past the wall, so a contact line has no lattice-sized
    steps to pin on and the colour has a derivative. ``[N, P]``: rows of fluid particles and of
    walls without fluid in reach are zero."""
    rows = pairs.rows(particles.wall_ids)
    fluid_j = rows.listed & ~rows.gather(particles.is_wall) & (rows.r < search_radius)
    w = jnp.where(fluid_j, quintic_w(rows.r, search_radius / CUTOFF_RATIO, dim), 0.0)
    colour = jax.nn.one_hot(rows.gather(particles.phase), n_phases, dtype=w.dtype)  # walls (P): 0
    total = jnp.sum(w, axis=1)
    mean = jnp.sum(w[..., None] * colour, axis=1) / jnp.where(total > 0, total, 1.0)[:, None]
    return jnp.zeros((particles.n, n_phases), w.dtype).at[particles.wall_ids].set(mean)


def image_colour(pairs: Pairs, particles: Particles, model: Model, dtype, wall=None):
    """C̃_w^l of the model's contact-line treatment, ``[N, P]`` (zero on fluid rows): the one-hot
    `image_phase` ("image"), `smooth_image_colour` ("smooth_image"), or zero ("none": wall
    particles count in no fluid–fluid colour and carry no fluid–fluid stress). With
    ``model.wall_average == "mirror"`` the smooth image colour is the mean colour around the
    mirror point instead, ``wall.average`` of the one-hot phases (``wall``: the model's
    `walls.wall_neighbours`); the paper's image phase stays the wall particle's own nearest
    fluid neighbour."""
    P = model.n_phases
    radius = model.cutoff + 0.5 * model.skin * model.dx
    if model.contact_line == "image":
        image = image_phase(pairs, particles, radius)
        return jax.nn.one_hot(jnp.where(particles.is_wall, image, NO_IMAGE), P, dtype=dtype)
    if model.contact_line == "smooth_image" and model.wall_average == "mirror":
        colour = jax.nn.one_hot(particles.phase, P, dtype=dtype)  # walls (phase P): 0
        return jnp.zeros((particles.n, P), dtype).at[particles.wall_ids].set(wall.average(colour))
    if model.contact_line == "smooth_image":
        return smooth_image_colour(pairs, particles, radius, P, model.dim).astype(dtype)
    return jnp.zeros((particles.n, P), dtype)


def colour_channels(particles: Particles, image, model: Model):
    """C_j^t for the colour channels the model's stress uses, ``[N, T]``; ``image`` is
    `image_colour`. A colour gradient is linear in the colour, so each stress gets one channel:

    * l < P: the fluid–fluid colour of phase l: real phase-l fluid, plus the image colour l of
      wall particles with an image treatment;
    * with an image treatment and wall stress "A" or "B": the real fluid of each phase l, P more
      channels (the wall's fluid–wall interfaces); "C": all real fluid, one channel (the wall's
      single fluid–wall interface). Without an image ("none") the fluid–fluid channels are the
      real fluid already, and the wall rows' fluid–wall stresses use them;
    * walls: every wall particle (last channel, the fluid's fluid–wall interface).
    """
    P = model.n_phases
    fluid = ~particles.is_wall
    real = jax.nn.one_hot(jnp.where(fluid, particles.phase, NO_IMAGE), P, dtype=image.dtype)
    if model.contact_line == "none":
        channels = [real]
    else:  # an image treatment implies walls (`Model`)
        channels = [real + image]
        if model.wall_stress in ("A", "B"):
            channels.append(real)
        elif model.wall_stress == "C":
            channels.append(fluid[:, None].astype(image.dtype))
    if model.walls:
        channels.append(particles.is_wall[:, None].astype(image.dtype))
    return jnp.concatenate(channels, axis=1)


def stress_coefficients(particles: Particles, image, params: Params, model: Model):
    """σ-weights c_it of the `colour_channels` t such that Π_i = Σ_t c_it S(∇C_i^t), per METHOD.md §7.2.

    Fluid particle of phase k:  Σ_l σ^{kl} S(∇C^{l}_ff) + σ^{kw} S(∇C^{w}),
    where ∇C_ff^l counts real phase-l fluid plus (image treatments) the image colour l of walls.
    Wall particle, variant "A": Σ_l σ^{wl} S(∇C^l_real); "B": A + Σ_{m,l} C̃_w^m σ^{ml} S(∇C^l_ff)
    (for the one-hot image phase m: σ^{ml}); "C": the wall takes its image phase for the
    fluid–wall interface too, (Σ_m C̃_w^m σ^{mw}) S(Σ_l ∇C^l_real) + Σ_{m,l} C̃_w^m σ^{ml} S(∇C^l_ff);
    "0": no stress; "S": no stress of its own (the mirrored fluid stress is added in `forces`)
    and twice the one-sided fluid–wall stress on fluid particles. ``image`` is `image_colour`;
    without an image treatment (contact_line "none") B and C are A. Returns ``[N, T]``; the
    first P columns are the fluid–fluid part.

    Why C: Young's law depends on σ²ʷ − σ¹ʷ only, so a common shift of both wall tensions must
    not act on the contact line. A's wall sees each fluid phase as its own interface, and where
    the two meet |∇C¹| + |∇C²| > |∇C¹ + ∇C²|: its tension rises at the contact line. C's wall
    sees one fluid–wall interface whose tension is that of the image phase, so the shift is
    neutral to round-off (tests/test_wetting.py; the static drops in experiments/README.md).
    """
    P = model.n_phases
    row = params.sigma[particles.phase]  # [N, P+1]: σ^{k,·} for fluid, σ^{w,·} for walls
    if not model.walls:
        return row[:, :P]
    fluid = ~particles.is_wall[:, None]
    if model.wall_stress == "0":
        return jnp.where(fluid, row, 0.0)
    coeff_ff = jnp.where(fluid, row[:, :P], 0.0)
    coeff_wall = jnp.where(fluid, row[:, P:], 0.0)
    if model.wall_stress == "S":
        # The wall is rigid: a stress carried by wall particles acts on the wall, not on the
        # fluid. So the whole fluid–wall stress sits on the fluid side, whose colour gradient
        # holds half of the smoothed surface delta (the two sides of a planar interface are
        # mirror images): σ^{kw} S(2 ∇C^{kw}) = 2 σ^{kw} S(∇C^{kw}).
        return jnp.concatenate([coeff_ff, 2.0 * coeff_wall], 1)
    coeff_real = jnp.where(fluid, 0.0, row[:, :P])  # the wall's fluid–wall tensions (A, B)
    if model.contact_line == "none":  # B and C are A; fluid and wall rows share the real channels
        return jnp.concatenate([coeff_ff + coeff_real, coeff_wall], 1)
    if model.wall_stress in ("B", "C"):
        coeff_ff = coeff_ff + image @ params.sigma[:P, :P]  # image is zero on fluid rows
    if model.wall_stress == "C":
        coeff_real = jnp.sum(image * row[:, :P], axis=1, keepdims=True)  # of the image phase's σ
    return jnp.concatenate([coeff_ff, coeff_real, coeff_wall], 1)
