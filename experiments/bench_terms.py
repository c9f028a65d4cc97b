"""What each part of the step costs, and proof that a term a scene does not use costs nothing.

1. Terms. On one state of the full scene (spreading_drop: walls, image contact-line condition,
   CSS stress, gravity; ~16k particles at Δx = 1/30) each part of the force evaluation is jitted
   on its own, with its inputs precomputed, and timed (best of repeats, wall and process CPU):
   pair geometry, density + EOS, wall extrapolation (pressure with gravity, ghost velocity),
   image phase, colour gradient + CSS stress, forces (stress divergence, viscous, body force),
   the Verlet updates + failure checks, the neighbour-list check and one forced rebuild. A real
   run (`sphjax.simulate`) gives the rebuild frequency, stats["rebuilds"] / stats["steps"]. The
   sum of the parts (rebuild amortised) is compared with the measured step. XLA fuses across
   the parts inside the step, so the sum is an estimate, not an identity.
2. Variants. The same particles compiled with gravity, the image condition, walls, or surface
   tension switched off (`Model.replace`; Model is static, so each variant is its own compiled
   step). Each is cheaper than the full step by about what its terms cost; the compiled
   programs are smaller (HLO instruction counts are in the JSON: an absent term is absent, not
   multiplied by zero).
3. Locality. The same particles in lattice (cell) order and randomly permuted.

    python experiments/bench_terms.py                     # ~16k particles
    python experiments/bench_terms.py --inv-dx 20 --repeats 9
"""
from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)  # the scenes are float64 (sphjax leaves the choice to the program)

import argparse
import dataclasses
import importlib
import pathlib
import sys

HERE = pathlib.Path(__file__).parent
sys.path.insert(0, str(HERE))
from _machine import machine_info, timer, write_results  # noqa: E402

RESULTS = HERE / "results"


def hlo_size(jitted, *args) -> int:
    txt = jitted.lower(*args).compile().as_text()
    return sum(1 for line in txt.splitlines() if " = " in line and not line.lstrip().startswith("ROOT"))


# ----------------------------------------------------------------------------- main


def build(inv_dx: int, dtype: str):
    import sphjax
    return sphjax.scenes.spreading_drop(dx=1.0 / inv_dx, dtype=dtype)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--inv-dx", type=int, default=30, help="1/Δx of spreading_drop (8 × 2 box): 30 -> 15 840 particles")
    ap.add_argument("--dtype", default="float64")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--steps", type=int, default=10, help="steps per timed chunk")
    ap.add_argument("--rebuild-steps", type=int, default=400, help="steps of the real run that counts rebuilds")
    ap.add_argument("--out", default=str(RESULTS / "bench_terms.json"))
    args = ap.parse_args()

    import jax
    import jax.numpy as jnp

    sim = importlib.import_module("sphjax.engine")
    import sphjax
    from sphjax import failures, neighbours
    from sphjax.integrate import verlet_step
    from sphjax.physics import contact_line, density, forces, walls

    data = {"machine": machine_info(), "args": vars(args)}
    scene = build(args.inv_dx, args.dtype)
    m, P, prm = scene.model, scene.particles, scene.params
    state, nbrs = sim.prepare(scene)
    n = P.n
    print(f"spreading_drop 1/dx={args.inv_dx}: N={n} ({scene.info['n_wall']} wall), K={nbrs.idx.shape[1]}, "
          f"{m}", flush=True)
    data["scene"] = {"name": scene.name, "inv_dx": args.inv_dx, "n_particles": n, "n_wall": scene.info["n_wall"],
                     "capacity_K": int(nbrs.idx.shape[1]), "model": repr(m)}
    # a state from a few steps in (not the lattice at rest)
    bounds = failures.bounds(scene, failures.Limits(), 1e30)
    bounds["enabled"] = jnp.asarray(False)  # never freeze a timed chunk
    out = sim.compiled_chunk(m, args.steps, scene.walls)(state, nbrs, P, prm, bounds)
    state, nbrs = out["state"], out["nbrs"]
    x, v, p_prev = state.position, state.velocity, state.pressure
    search = sim.search(m)  # the cached search whose list functions simulate uses

    # ---- 1. the terms, each jitted with its inputs precomputed
    pairs = jax.jit(lambda x, nb: neighbours.pair_geometry(x, nb, m))(x, nbrs)
    weight = density.wall_compression(p_prev, P, prm, m)

    def t_density(pairs, weight):
        sigma_n = density.number_density(pairs, m, weight)
        volume = density.particle_volume(sigma_n, P, m, weight)
        rho = density.density_summation(sigma_n, P)
        p = density.tait_pressure(rho, density.phase_reference_density(P, prm), prm, m)
        return volume, rho, p, density.wall_compression(p, P, prm, m)

    volume, rho, p, _ = jax.jit(t_density)(pairs, weight)

    def t_walls(pairs, p, rho, v):
        wall = walls.wall_neighbours(pairs, P, m)
        return walls.wall_pressure(wall, p, rho, P, prm, m.gravity), walls.wall_velocity(wall, v, P), wall

    p, v_eff, wall = jax.jit(t_walls)(pairs, p, rho, v)

    def t_image(pairs, wall):
        return contact_line.image_colour(pairs, P, m, x.dtype, wall)

    image = jax.jit(t_image)(pairs, wall)

    def t_colour(pairs, volume, image, wall):
        return forces.particle_surface_stress(pairs, volume, image, P, prm, m, wall)

    pi = jax.jit(t_colour)(pairs, volume, image, wall)
    eta = prm.eta[jnp.clip(P.phase, 0, m.n_phases - 1)]

    def t_forces(pairs, p, pi, volume, v_eff):
        stress = -p[:, None, None] * jnp.eye(m.dim, dtype=p.dtype) + pi
        pair_force = (forces.stress_pair_force(pairs, stress, volume)
                      + forces.viscous_pair_force(pairs, v_eff, volume, eta, P.is_wall))
        acc = pairs.sum(pair_force) / P.mass[:, None] + prm.gravity
        return jnp.where(P.is_wall[:, None], 0.0, acc)

    acc = jax.jit(t_forces)(pairs, p, pi, volume, v_eff)

    def t_integrate(state, acc):  # the Verlet updates around the force evaluation + the failure checks
        dt = prm.dt
        v_half = state.velocity + 0.5 * dt * state.acceleration
        xn = neighbours.shift_fn(m.domain)(state.position, dt * v_half)
        new = state.replace(position=xn, velocity=v_half + 0.5 * dt * acc, acceleration=acc, time=state.time + dt)
        flags, ke = failures.step_flags(new, P, prm, m, bounds, scene.walls)
        return new, flags, ke

    def t_update(x, nb):
        return search.update(x, nb)

    def t_rebuild(x, nb):  # force a rebuild: pretend every particle moved by 10 dx
        return search.update(x, dataclasses.replace(nb, reference_position=nb.reference_position + 10 * m.dx))

    def t_accel(x, v, nb, p_prev):
        return forces.acceleration(x, v, nb, P, prm, m, p_prev)

    terms = {"geometry": (lambda x, nb: neighbours.pair_geometry(x, nb, m), (x, nbrs)),
             "density_eos": (t_density, (pairs, weight)),
             "wall_extrapolation": (t_walls, (pairs, p, rho, v)),
             "image_phase": (t_image, (pairs, wall)),
             "colour_gradient_css": (t_colour, (pairs, volume, image, wall)),
             "forces": (t_forces, (pairs, p, pi, volume, v_eff)),
             "verlet_and_checks": (t_integrate, (state, acc)),
             "neighbour_check": (t_update, (x, nbrs)),
             "neighbour_rebuild": (t_rebuild, (x, nbrs)),
             "acceleration_fused": (t_accel, (x, v, nbrs, p_prev))}
    step = verlet_step(search)
    k = args.steps

    def chunk_of(model):
        c = sim.compiled_chunk(model, k, scene.walls)
        return lambda s, nb: c(s, nb, P, prm, bounds)

    fns = {name: jax.jit(f) for name, (f, _) in terms.items()}
    argv = {name: a for name, (_, a) in terms.items()}
    fns["step"] = jax.jit(lambda s, nb: step(s, nb, P, prm))
    argv["step"] = (state, nbrs)
    fns["chunk_per_step"] = chunk_of(m)
    argv["chunk_per_step"] = (state, nbrs)
    res = timer(fns, argv, args.repeats)
    res["chunk_per_step"] = {key: val / k for key, val in res["chunk_per_step"].items()}

    # rebuild frequency of a real run of this scene
    steps_run = args.rebuild_steps
    t_end = float(state.time) + steps_run * float(prm.dt)
    run = sphjax.simulate(scene, t_end, n_records=4, progress=False, check=False)
    freq = run.stats["rebuilds"] / max(1, run.stats["steps"])
    data["rebuilds"] = {"steps": run.stats["steps"], "rebuilds": run.stats["rebuilds"], "per_step": freq,
                        "skin_dx": m.skin, "reallocations": run.stats["reallocations"]}
    parts = ["geometry", "density_eos", "wall_extrapolation", "image_phase", "colour_gradient_css", "forces",
             "verlet_and_checks", "neighbour_check"]
    for unit in ("wall_ms", "cpu_ms", "user_ms"):
        total = sum(res[q][unit] for q in parts) + freq * res["neighbour_rebuild"][unit]
        res.setdefault("sum_of_parts", {})[unit] = total
    data["terms"] = res
    print(f"\nterms (ms; best of {args.repeats}; rebuild every {1 / freq if freq else float('inf'):.0f} steps):")
    for q, r in res.items():
        print(f"  {q:22s} wall {r['wall_ms']:9.2f}   cpu {r['cpu_ms']:9.2f}   user {r['user_ms']:9.2f}")

    # ---- 2. variants: the same particles without gravity / image / surface tension; and for walls
    # the same number of particles in a periodic box without wall particles (periodic_drop):
    # switching walls off but keeping wall particles would leave them as unphysical fluid that
    # blows up (and rebuilds the neighbour list every step), which times a different flow.
    inv_p = round(n ** 0.5)
    ps = sphjax.scenes.periodic_drop(dx=1.0 / inv_p, dtype=args.dtype)
    ps_state, ps_nbrs = sim.prepare(ps)
    ps_bounds = failures.bounds(ps, failures.Limits(), 1e30)
    ps_bounds["enabled"] = jnp.asarray(False)
    ps_out = sim.compiled_chunk(ps.model, k)(ps_state, ps_nbrs, ps.particles, ps.params, ps_bounds)
    ps_state, ps_nbrs = ps_out["state"], ps_out["nbrs"]
    variants = {"full": (m, scene, state, nbrs, bounds),
                "no_gravity": (m.replace(gravity=False), scene, state, nbrs, bounds),
                "no_image": (m.replace(contact_line="original"), scene, state, nbrs, bounds),
                "no_surface_tension": (m.replace(surface_tension=False), scene, state, nbrs, bounds),
                "no_walls_periodic_same_n": (ps.model, ps, ps_state, ps_nbrs, ps_bounds)}

    def variant_chunk(mv, sc, b):
        c = sim.compiled_chunk(mv, k, sc.walls)
        return lambda s, nb: c(s, nb, sc.particles, sc.params, b)

    vf = {name: variant_chunk(mv, sc, b) for name, (mv, sc, _, _, b) in variants.items()}
    vres = timer(vf, {name: (st, nb) for name, (_, _, st, nb, _) in variants.items()}, args.repeats)
    for name, (mv, sc, st, nb, _) in variants.items():
        vres[name] = {key: val / k for key, val in vres[name].items()}
        vres[name]["n_particles"] = sc.particles.n
        vres[name]["capacity_K"] = int(nb.idx.shape[1])
        vres[name]["cpu_us_per_particle"] = 1e3 * vres[name]["cpu_ms"] / sc.particles.n
        vres[name]["hlo_instructions"] = hlo_size(jax.jit(lambda x, v, nb, pp, mv=mv, sc=sc: forces.acceleration(
            x, v, nb, sc.particles, sc.params, mv, pp)), st.position, st.velocity, nb, st.pressure)
    data["variants"] = vres
    full = vres["full"]
    print("\nvariants (per step, ms; saving vs full; HLO instructions of the force evaluation):")
    for name, r in vres.items():
        print(f"  {name:26s} N={r['n_particles']:7d} K={r['capacity_K']:3d} wall {r['wall_ms']:9.2f}  cpu {r['cpu_ms']:9.2f}"
              f"  user {r['user_ms']:9.2f}"
              f"  ({r['cpu_us_per_particle']:.2f} us/particle)  saves cpu {full['cpu_ms'] - r['cpu_ms']:8.2f}"
              f"  HLO {r['hlo_instructions']}")
    expect = {"no_gravity": "the gravity term of the wall pressure (one pair sum) and the body force",
              "no_image": "image_phase + the image colour channels",
              "no_walls_periodic_same_n": "wall_extrapolation + image_phase + the wall colour channels and weights",
              "no_surface_tension": "colour_gradient_css + image_phase"}
    data["variant_expectation"] = expect

    # ---- 3. memory locality: the same particles in lattice (cell) order and randomly permuted
    import numpy as np
    perm = np.random.default_rng(0).permutation(n)
    wall_row = np.full(n, -1)
    wall_row[np.asarray(P.wall_ids)] = np.arange(len(P.wall_ids))

    def per_wall(values):  # the wall rows of `values` in the order of the permuted wall particles
        return np.asarray(values)[wall_row[perm[np.asarray(P.is_wall)[perm]]]]
    shuffled = scene.replace(state=jax.tree.map(lambda a: a[perm] if a.ndim else a, scene.state),
                             particles=sphjax.Particles.of(P.phase[perm], P.mass[perm], P.is_wall[perm],
                                                           wall_mirror=per_wall(P.wall_mirror),
                                                           wall_weight=per_wall(P.wall_weight)))
    sh_state, sh_nbrs = sim.prepare(shuffled)
    sh_chunk = sim.compiled_chunk(m, k, scene.walls)
    loc = timer({"lattice_order": fns["chunk_per_step"],
                 "random_order": lambda s, nb: sh_chunk(s, nb, shuffled.particles, shuffled.params, bounds)},
                {"lattice_order": (state, nbrs), "random_order": (sh_state, sh_nbrs)}, args.repeats)
    data["locality"] = {key: {u: val / k for u, val in r.items()} for key, r in loc.items()}
    data["locality"]["note"] = ("per step; lattice order = the builders' row-major order, which is cell order; "
                                "random order = the same particles shuffled (what a well-mixed long run "
                                "without re-sorting would approach)")
    print("\nlocality (per step, ms):", data["locality"])
    write_results(args.out, data)


if __name__ == "__main__":
    main()
