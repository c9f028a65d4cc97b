"""Contact-line pinning: does the discrete wall hold a contact line away from Young's angle?

The 90° drop starts as its equilibrium cap (`sessile_drop(start="cap")`, σ¹ʷ = σ²ʷ = 0) and, from
t = 0, feels wall tensions whose Young angle θ_Y is 80°, 85°, 95° or 100°
(cos θ_Y = σ²ʷ − σ¹ʷ, one of the two zero). A contact line that is free to move goes from 90° to
θ_Y; one that the particle lattice pins stays near 90°. Run on the square lattice with the quintic
spline (the defaults) and on the hexagonal lattice with the Wendland C4 kernel, Δx = 1/20, t = 20,
the default 2 × 1 box. The angle (the circle fit above 3h) and the base width are averaged over
the last quarter; the fraction of the way from 90° to θ_Y is the angle's.

    python experiments/contact_line_pinning.py            # 8 runs, two at a time (~10 min on 2 cores)
    python experiments/contact_line_pinning.py --plot     # results/contact_line_pinning.png

Writes results/contact_line_pinning.json.
"""
from __future__ import annotations

import argparse
import json
import math
import pathlib
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

HERE = pathlib.Path(__file__).parent
OUT = HERE / "results" / "contact_line_pinning.json"
INV_DX, T_END = 20, 20.0
LATTICES = {"square_quintic": {}, "hexagonal_c4": {"lattice": "hexagonal", "kernel": "wendland_c4"}}
YOUNG = (80, 85, 95, 100)
CASES = {f"{name}_{young}": (kw, young) for name, kw in LATTICES.items() for young in YOUNG}


def wall_tensions(young: float) -> dict:
    """σ¹ʷ, σ²ʷ (σ¹² = 1) with cos θ_Y = σ²ʷ − σ¹ʷ, the smaller of the two zero."""
    c = math.cos(math.radians(young))
    return {"sigma_1w": max(-c, 0.0), "sigma_2w": max(c, 0.0)}


def run_case(name: str) -> dict:
    import sphjax
    kw, young = CASES[name]
    scene = sphjax.scenes.sessile_drop(dx=1 / INV_DX, start="cap", **kw)  # the 90° cap, at rest
    tensions = wall_tensions(young)
    scene = scene.replace(params=scene.params.replace(**tensions))
    started = time.time()
    result = sphjax.simulate(scene, T_END, n_records=int(10 * T_END), progress=False)
    h = {k: np.asarray(v) for k, v in result.history.items()}
    t, angle, base, ke = h["t"], h["contact_angle"], h["base_width"], h["kinetic_energy"][:, 0]
    late = t >= 0.75 * T_END
    mean = float(angle[late].mean())
    start = float(angle[0])
    return {"keywords": kw, "young": young, **tensions, "inv_dx": INV_DX, "t_end": T_END,
            "wall_s": time.time() - started, "angle_start": start, "angle_last_quarter": mean,
            "angle_last_quarter_std": float(angle[late].std()), "fraction_of_the_way": (mean - start) / (young - start),
            "base_start": float(base[0]), "base_last_quarter": float(base[late].mean()),
            "ke_last_quarter": float(ke[late].mean()), "t": t.tolist(), "angle": angle.tolist(),
            "base_width": base.tolist(), "ke": ke.tolist()}


def plot(cases: dict):
    """results/contact_line_pinning.png: the angle against t, one panel per lattice, with θ_Y."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(LATTICES), figsize=(5.5 * len(LATTICES), 4), sharey=True)
    colours = dict(zip(YOUNG, ("tab:blue", "tab:cyan", "tab:orange", "tab:red")))
    for ax, lattice in zip(axes, LATTICES):
        for young in YOUNG:
            c = cases.get(f"{lattice}_{young}")
            if c is None:
                continue
            ax.plot(c["t"], c["angle"], color=colours[young],
                    label=f"θ_Y = {young}°: {c['angle_last_quarter']:.1f}° ({100 * c['fraction_of_the_way']:.0f} %)")
            ax.axhline(young, color=colours[young], lw=0.8, ls=":")
        ax.axhline(90, color="k", lw=0.6)
        ax.set(title=lattice.replace("_", ", "), xlabel="t", ylim=(75, 105))
        ax.legend(fontsize=7)
    axes[0].set_ylabel("contact angle (deg); dotted: Young")
    fig.suptitle(f"90° cap at t = 0, wall tensions of θ_Y; Δx = 1/{INV_DX}, 2 × 1 box "
                 "(in brackets: the fraction of the way from 90° to θ_Y over the last quarter)", fontsize=9)
    fig.tight_layout()
    fig.savefig(OUT.with_suffix(".png"), dpi=110)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--case", choices=sorted(CASES), help="run one case in this process and print its JSON")
    parser.add_argument("--cases", nargs="+", choices=sorted(CASES), default=sorted(CASES))
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--plot", action="store_true", help="only draw the PNG from the JSON")
    args = parser.parse_args()
    if args.plot:
        return plot(json.loads(OUT.read_text())["cases"])
    if args.case:
        print(json.dumps(run_case(args.case)))
        return
    from _machine import machine_info, write_results
    machine, done = machine_info(), {}

    def one(name):
        out = subprocess.run([sys.executable, __file__, "--case", name], capture_output=True, text=True, check=True)
        return name, json.loads(out.stdout.strip().splitlines()[-1])

    with ThreadPoolExecutor(args.jobs) as pool:
        for name, case in pool.map(one, args.cases):
            done[name] = dict(case, machine=machine)
            print(f"{name:20s} θ_Y {case['young']}°: {case['angle_start']:.2f}° → {case['angle_last_quarter']:.2f}° "
                  f"± {case['angle_last_quarter_std']:.2f} ({100 * case['fraction_of_the_way']:.0f} % of the way), "
                  f"base {case['base_start']:.3f} → {case['base_last_quarter']:.3f}, KE {case['ke_last_quarter']:.1e}, "
                  f"{case['wall_s']:.0f} s", flush=True)
    old = json.loads(OUT.read_text()) if OUT.exists() else {}
    write_results(OUT, {"what": __doc__.split("\n")[0], "cases": {**old.get("cases", {}), **done}})
    plot({**old.get("cases", {}), **done})


if __name__ == "__main__":
    main()
