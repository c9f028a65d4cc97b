"""A lead, not a method: the wall's colour, stress and pressure taken from each wall particle's mirror point.

Wall stress S gives the wall an image colour (`contact_line.smooth_image_colour`), a reflected
stress (`walls.mirrored_wall_stress`) and a pressure (`walls.wall_pressure`), each a Shepard
average over the wall particle's fluid neighbours, so each a copy of the fluid's field blurred
along the wall (experiments/README.md, "What S's kinetic energy at 90° is"). Here any of the
three is replaced by a quintic-weighted mean over the fluid around the wall particle's mirror
point x_m = x_w + 2 d_w n_w (h_m = 0.5 Δx), the wall's stress then reflected as in S. Flat walls
only: the bottom wall's surface is y = 0, the lid's y = info["lid_y"]. The wall pressure is eq. 27
with its weights moved to the mirror point; the traction correction is left out, since for S it
vanishes with Shepard weights. No gravity.

The replacement patches sphjax's functions in this process, and sphjax caches compiled code per
model, so every case runs in its own process (``--case``); the default runs them all, two at a
time, and writes results/mirror_point.json.

    python experiments/mirror_point.py                 # ~45 minutes on 2 cores
    python experiments/mirror_point.py --cases all_90_dx30 S_90_dx30   # some, merged into the JSON
    python experiments/mirror_point.py --case all_90   # one case in this process, printed
"""
from __future__ import annotations

import argparse
import json
import pathlib
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

HERE = pathlib.Path(__file__).parent
H_M = 0.5  # kernel h around the mirror point, in Δx
ALL = ("colour", "stress", "pressure")
# name: (parts from the mirror point, sigma_1w, sigma_2w, box (w, h), t_end, 1/dx[, scene keywords]);
# no parts: the scene's own averages (S unless the keywords say otherwise), for comparison. The wall
# pressure is eq. 27 ("adami") unless the keywords say otherwise; for S it equals the traction rule.
CASES = {
    "colour_90": (("colour",), 0.0, 0.0, (2.0, 1.0), 16.0, 20),
    "stress_pressure_90": (("stress", "pressure"), 0.0, 0.0, (2.0, 1.0), 16.0, 20),
    "colour_pressure_90": (("colour", "pressure"), 0.0, 0.0, (2.0, 1.0), 16.0, 20),
    "all_90": (ALL, 0.0, 0.0, (2.0, 1.0), 16.0, 20),
    "all_120": (ALL, 1.0, 0.5, (3.0, 1.5), 30.0, 20),
    "all_60": (ALL, 0.5, 1.0, (3.0, 1.5), 30.0, 20),
    "all_90_dx30": (ALL, 0.0, 0.0, (2.0, 1.0), 16.0, 30),
    "S_90_dx30": ((), 0.0, 0.0, (2.0, 1.0), 16.0, 30),
    "C_90_dx30": ((), 0.0, 0.0, (2.0, 1.0), 16.0, 30, {"wall_stress": "C", "wall_pressure": "traction"}),
    "none_90_dx30": ((), 0.0, 0.0, (2.0, 1.0), 16.0, 30, {"contact_line": "none", "wall_pressure": "traction"}),
}


def install(scene, parts, h_m=H_M):
    """Replace the named Shepard averages of sphjax (in this process) by mirror-point means."""
    import jax
    import jax.numpy as jnp
    from sphjax.kernels import quintic_w
    from sphjax.physics import contact_line, walls

    ids = np.asarray(scene.particles.wall_ids)
    y_w = np.asarray(scene.state.position)[ids, 1]
    lid = float(scene.info["lid_y"])
    offset = jnp.asarray(np.stack([np.zeros_like(y_w), np.where(y_w < 0, -2.0 * y_w, 2.0 * (lid - y_w))], -1))
    dim, h = scene.model.dim, h_m * scene.model.dx

    def mirror_weights(pairs, particles):
        rows = pairs.rows(particles.wall_ids)
        r = jnp.sqrt(jnp.sum((-rows.x_ij - offset[:, None, :]) ** 2, axis=-1))  # |x_f − x_m|
        return rows, jnp.where(rows.listed & ~rows.gather(particles.is_wall), quintic_w(r, h, dim), 0.0)

    def mirror_mean(pairs, particles, values, empty=0.0):
        """Σ_f a_f W(|x_f − x_m|) / Σ_f W(|x_f − x_m|) on wall rows; ``empty`` where no fluid is near x_m."""
        rows, w = mirror_weights(pairs, particles)
        total = rows.sum(w)
        extra = (1,) * (values.ndim - 1)
        num = rows.sum(w.reshape(w.shape + extra) * rows.gather(values))
        return jnp.where((total > 0).reshape(total.shape + extra),
                         num / jnp.where(total > 0, total, 1.0).reshape(total.shape + extra), empty)

    def image_colour(pairs, particles, search_radius, n_phases, dim_):
        colour = jax.nn.one_hot(particles.phase, n_phases, dtype=pairs.w.dtype)  # walls (P): 0
        return jnp.zeros((particles.n, n_phases), pairs.w.dtype).at[particles.wall_ids].set(
            mirror_mean(pairs, particles, colour))

    def wall_stress(pairs, stress, particles):
        mirrored = walls.reflected_in_wall(mirror_mean(pairs, particles, stress), walls.wall_normal(pairs, particles))
        return jnp.zeros_like(stress).at[particles.wall_ids].set(mirrored)

    def wall_pressure(pairs, pressure, density, particles, params, gravity):
        if gravity:
            raise NotImplementedError("the mirror-point pressure has no gravity term")
        p_w = mirror_mean(pairs, particles, pressure, empty=params.chi)  # eq. 27's fallback
        return pressure.at[particles.wall_ids].set(p_w)

    if "colour" in parts:
        contact_line.smooth_image_colour = image_colour
    if "stress" in parts:
        walls.mirrored_wall_stress = wall_stress
    if "pressure" in parts:
        walls.wall_pressure = wall_pressure


def run_case(name: str) -> dict:
    import sphjax
    parts, s1, s2, (bw, bh), t_end, inv_dx, *extra = CASES[name]
    kw = {"wall_pressure": "adami", **(extra[0] if extra else {})}
    scene = sphjax.scenes.sessile_drop(dx=1 / inv_dx, box_width=bw, box_height=bh, sigma_1w=s1, sigma_2w=s2, **kw)
    install(scene, parts)
    started = time.time()
    result = sphjax.simulate(scene, t_end, n_records=int(20 * t_end), progress=False)
    h = {k: np.asarray(v) for k, v in result.history.items()}
    t, ke, a, b = h["t"], h["kinetic_energy"][:, 0], h["contact_angle"], h["base_width"]
    steps = np.flatnonzero(np.diff(b) < -0.5 * scene.model.dx)
    last = t >= 0.75 * t_end
    return {"parts": list(parts), "young_angle": scene.info["young_angle"], "box": [bw, bh], "t_end": t_end,
            "inv_dx": inv_dx, "scene_keywords": kw,
            "wall_s": time.time() - started, "base_steps": [float(t[i + 1]) for i in steps],
            "ke_t5_8": float(ke[(t >= 5) & (t <= 8)].mean()), "ke_t_ge_10": float(ke[t >= 10].mean()),
            "angle_last_quarter": float(a[last].mean()), "angle_last_quarter_std": float(a[last].std()),
            "ke_last_quarter": float(ke[last].mean()), "t": t.tolist(), "ke": ke.tolist(),
            "contact_angle": a.tolist(), "base_width": b.tolist()}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--case", choices=sorted(CASES), help="run one case in this process and print its JSON")
    parser.add_argument("--cases", nargs="+", choices=sorted(CASES), default=sorted(CASES),
                        help="run these (default: all) and merge them into the existing JSON")
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    if args.case:
        print(json.dumps(run_case(args.case)))
        return
    from _machine import machine_info, write_results
    path = HERE / "results" / "mirror_point.json"
    cases = json.loads(path.read_text())["cases"] if path.exists() else {}
    out = {"what": __doc__.split("\n")[0], "h_m_over_dx": H_M, "machine": machine_info(), "cases": cases}

    def one(name):
        done = subprocess.run([sys.executable, __file__, "--case", name], capture_output=True, text=True, check=True)
        return name, json.loads(done.stdout.strip().splitlines()[-1])

    with ThreadPoolExecutor(args.jobs) as pool:
        for name, case in pool.map(one, sorted(args.cases, key=lambda n: -CASES[n][4] * CASES[n][5])):
            out["cases"][name] = case
            print(f"{name:20s} steps {len(case['base_steps'])}, KE t∈[5,8] {case['ke_t5_8']:.1e}, t≥10 "
                  f"{case['ke_t_ge_10']:.1e}, angle {case['angle_last_quarter']:.2f}° (Young {case['young_angle']:.0f}°), "
                  f"{case['wall_s']:.0f} s", flush=True)
    write_results(path, out)


if __name__ == "__main__":
    main()
