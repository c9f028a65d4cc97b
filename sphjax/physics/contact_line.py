"""The wall's colour and who carries which surface stress, for the three wall treatments
(`Model.contact_line`; docs/method.md §7.2).

`image_colour` gives each wall particle its image colour C̃_w^l: the one-hot phase of its nearest
fluid particle (`image_phase`, "image", the paper's condition, which continues the fluid–fluid
interface through the wall and balances the stress at the triple point), the mean colour around
its mirror point ("smooth_image", continuous in the particle positions), or none ("original").
`colour_channels` and `stress_coefficients` then assemble Π_i = Σ_t c_it S(∇C_i^t).
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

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


def image_colour(pairs: Pairs, particles: Particles, model: Model, dtype, wall=None):
    """C̃_w^l of the model's treatment, ``[N, P]`` (zero on fluid rows):

    * "image": the one-hot `image_phase` (the nearest fluid particle within cutoff + skin/2);
    * "smooth_image": the mean colour around the mirror point, C̃_w^l = Σ_f w_wf [phase_f = l] /
      Σ_f w_wf with the mirror-point weights of ``wall`` (`walls.wall_neighbours`);
    * "original": zero (wall particles count in no fluid–fluid colour)."""
    P = model.n_phases
    if model.contact_line == "image":
        image = image_phase(pairs, particles, model.cutoff + 0.5 * model.skin * model.dx)
        return jax.nn.one_hot(jnp.where(particles.is_wall, image, NO_IMAGE), P, dtype=dtype)
    if model.contact_line == "smooth_image":
        colour = jax.nn.one_hot(particles.phase, P, dtype=dtype)  # walls (phase P): 0
        return jnp.zeros((particles.n, P), dtype).at[particles.wall_ids].set(wall.average(colour))
    return jnp.zeros((particles.n, P), dtype)


def colour_channels(particles: Particles, image, model: Model):
    """C_j^t for the colour channels the model's stress uses, ``[N, T]``; ``image`` is
    `image_colour`. A colour gradient is linear in the colour, so each stress gets one channel:

    * l < P: the fluid–fluid colour of phase l: real phase-l fluid, plus the image colour l of
      wall particles ("image", "smooth_image"). For "original" the real fluid only, whose
      gradients the wall rows' fluid–wall stresses use as well;
    * "image": all real fluid, one channel (the wall particle's single fluid–wall interface);
    * with walls, every wall particle (last channel, the fluid's fluid–wall interface).
    """
    P = model.n_phases
    fluid = ~particles.is_wall
    real = jax.nn.one_hot(jnp.where(fluid, particles.phase, NO_IMAGE), P, dtype=image.dtype)
    if not model.walls:
        return real
    channels = [real] if model.contact_line == "original" else [real + image]
    if model.contact_line == "image":
        channels.append(fluid[:, None].astype(image.dtype))
    channels.append(particles.is_wall[:, None].astype(image.dtype))
    return jnp.concatenate(channels, axis=1)


def stress_coefficients(particles: Particles, image, params: Params, model: Model):
    """σ-weights c_it of the `colour_channels` t such that Π_i = Σ_t c_it S(∇C_i^t)
    (docs/method.md §7.2). ``image`` is `image_colour`. Returns ``[N, T]``; the first P columns
    are the fluid–fluid part.

    Fluid particle of phase k, every treatment: Σ_l σ^{kl} S(∇C^l_ff) + σ^{kw} S(∇C^w), where
    ∇C_ff^l counts real phase-l fluid plus the walls' image colour l. Wall particle w:

    * "original": Σ_l σ^{wl} S(∇C^l_real), the wall an ordinary phase;
    * "image": (Σ_m C̃_w^m σ^{mw}) S(Σ_l ∇C^l_real) + Σ_{m,l} C̃_w^m σ^{ml} S(∇C^l_ff): the
      image phase's fluid–fluid stress continued into the wall, and one fluid–wall interface
      whose tension is that of the image phase. Young's law depends on σ²ʷ − σ¹ʷ only, so a
      common shift of both wall tensions must not act on the contact line; a wall that saw each
      fluid phase as its own interface would feel |∇C¹| + |∇C²| > |∇C¹ + ∇C²| where they meet;
    * "smooth_image": no stress of its own (the fluid's stress mirrored in the wall is added in
      `forces.particle_surface_stress`) and twice the one-sided fluid–wall stress on fluid
      particles: the wall is rigid, so a stress carried by wall particles acts on the wall, not
      on the fluid; the whole fluid–wall stress sits on the fluid side, whose colour gradient
      holds half of the smoothed surface delta, σ^{kw} S(2 ∇C^{kw}) = 2 σ^{kw} S(∇C^{kw}).
    """
    P = model.n_phases
    row = params.sigma[particles.phase]  # [N, P+1]: σ^{k,·} for fluid, σ^{w,·} for walls
    if not model.walls:
        return row[:, :P]
    fluid = ~particles.is_wall[:, None]
    coeff_ff = jnp.where(fluid, row[:, :P], 0.0)
    coeff_wall = jnp.where(fluid, row[:, P:], 0.0)
    if model.contact_line == "smooth_image":
        return jnp.concatenate([coeff_ff, 2.0 * coeff_wall], 1)
    if model.contact_line == "original":  # fluid and wall rows share the real channels
        return jnp.concatenate([coeff_ff + jnp.where(fluid, 0.0, row[:, :P]), coeff_wall], 1)
    coeff_ff = coeff_ff + image @ params.sigma[:P, :P]  # image is zero on fluid rows
    coeff_real = jnp.sum(image * row[:, :P], axis=1, keepdims=True)  # the image phase's σ^{mw}
    return jnp.concatenate([coeff_ff, coeff_real, coeff_wall], 1)
