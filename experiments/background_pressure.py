"""Background pressure χ and the quiet state of a drop: why the rule's factor is 4, not 2.

A free drop (periodic_drop with the area of the paper's 1 × 0.5 rectangle doubled, Δx = 1/20,
h = Δx: the symmetric reference of Fig. 5) is run to t = 10 for several χ factors of the rule
χ = χ_factor · 0.23 σ/h + σ/L (`sphjax.scales.background_pressure`), with half the time step,
and with h = 1.3 Δx. Reported: the drop's kinetic energy over t ∈ [2, 4] and t ∈ [5, 10] (mean
and maximum; the drop starts as a lattice circle at rest, so whatever moves late is spurious),
the minimum pressure, steps and wall time. Writes experiments/results/background_pressure.json.

    python experiments/background_pressure.py            # ~6 minutes on 2 cores
"""
from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)  # the scenes are float64 (sphjax leaves the choice to the program)

import json
import math
import pathlib
import time

import numpy as np

import sphjax

HERE = pathlib.Path(__file__).parent
CASES = {"chi_factor=2": {"chi_factor": 2.0}, "chi_factor=2, dt/2": {"chi_factor": 2.0, "dt_factor": 0.5},
         "chi_factor=2, h=1.3dx": {"chi_factor": 2.0, "h_factor": 1.3}, "chi_factor=4": {"chi_factor": 4.0},
         "chi_factor=8": {"chi_factor": 8.0}, "chi_factor=16": {"chi_factor": 16.0}}


def main():
    out = {"what": __doc__.split("\n")[0], "machine": sphjax.io.versions(), "cases": {}}
    for name, extra in CASES.items():
        scene = sphjax.scenes.periodic_drop(radius=math.sqrt(2 * 0.5 / math.pi), box=2.0, dx=1 / 20, **extra)
        started = time.time()
        result = sphjax.simulate(scene, 10.0, n_records=100, progress=False)
        h = result.history
        t, ke = h["t"], h["kinetic_energy"][:, 0] * 0.5  # half of the full circle, as in Fig. 5
        early, late = (t > 2) & (t < 4), t > 5
        case = {"chi": float(scene.params.chi), "p0": float(scene.params.p0), "dt": float(scene.params.dt),
                "steps": result.stats["steps"], "wall_s": time.time() - started,
                "ke_mean_t2_4": float(ke[early].mean()), "ke_mean_t5_10": float(ke[late].mean()),
                "ke_max_t5_10": float(ke[late].max()), "min_pressure": float(np.min(h["min_pressure"])),
                "t": t.tolist(), "ke": ke.tolist()}
        out["cases"][name] = case
        print(f"{name:24s} χ = {case['chi']:6.2f}: KE t∈[5,10] mean {case['ke_mean_t5_10']:.1e} max "
              f"{case['ke_max_t5_10']:.1e}, t∈[2,4] {case['ke_mean_t2_4']:.1e}, min p {case['min_pressure']:.2f}, "
              f"{case['steps']} steps, {case['wall_s']:.0f} s", flush=True)
        (HERE / "results" / "background_pressure.json").write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
