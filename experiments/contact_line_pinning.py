"""Contact-line pinning: does the discrete wall hold a contact line away from Young's angle?

The 90° drop starts as its equilibrium cap (`sessile_drop(start="cap")`, σ¹ʷ = σ²ʷ = 0) and, from
t = 0, feels wall tensions whose Young angle θ_Y is 80°, 85°, 95° or 100°
(cos θ_Y = σ²ʷ − σ¹ʷ, one of the two zero). A contact line that is free to move goes from 90° to
θ_Y; one that the particle lattice pins stays near 90°. Run on the square lattice with the quintic
spline (the defaults) and on the hexagonal lattice with the Wendland C4 kernel, Δx = 1/20, t = 20,
the default 2 × 1 box. The angle (the circle fit above 3h) and the base width are averaged over
the last quarter. The θ_Y = 90° run, the same cap with its own tensions, is the control: the
lattice cap's angle is not exactly 90° (the circle fit on the 1/20 lattice reads 92.5° at t = 0),
so the fraction of the way to θ_Y is (θ − θ₉₀)/(θ_Y − 90°), θ₉₀ the control's final angle.

    python experiments/contact_line_pinning.py            # 10 runs, two at a time (~9 min on 2 cores)
    python experiments/contact_line_pinning.py --plot     # results/contact_line_pinning.png

Writes results/contact_line_pinning.json.
"""
from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)  # the scenes are float64 (sphjax leaves the choice to the program)

import argparse
import json
import math
import pathlib
import time

import numpy as np

from _processes import add_case_arguments, run_cases

HERE = pathlib.Path(__file__).parent
OUT = HERE / "results" / "contact_line_pinning.json"
INV_DX, T_END = 20, 20.0
LATTICES = {"square_quintic": {}, "hexagonal_c4": {"lattice": "hexagonal", "kernel": "wendland_c4"}}
YOUNG = (80, 85, 90, 95, 100)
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
    return {"keywords": kw, "young": young, **tensions, "inv_dx": INV_DX, "t_end": T_END,
            "wall_s": time.time() - started, "angle_start": float(angle[0]),
            "angle_last_quarter": float(angle[late].mean()), "angle_last_quarter_std": float(angle[late].std()),
            "base_start": float(base[0]), "base_last_quarter": float(base[late].mean()),
            "ke_last_quarter": float(ke[late].mean()), "t": t.tolist(), "angle": angle.tolist(),
            "base_width": base.tolist(), "ke": ke.tolist()}


def fraction_of_the_way(cases: dict, name: str) -> float | None:
    """(θ − θ₉₀)/(θ_Y − 90°): 1 for a contact line that reaches Young's angle, 0 for one held at
    the control's angle θ₉₀ (None for the control itself, or without it)."""
    c, control = cases[name], cases.get(name.rsplit("_", 1)[0] + "_90")
    if control is None or c["young"] == 90:
        return None
    return (c["angle_last_quarter"] - control["angle_last_quarter"]) / (c["young"] - 90.0)


def plot(cases: dict):
    """results/contact_line_pinning.png: the angle against t, one panel per lattice, with θ_Y."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(LATTICES), figsize=(5.5 * len(LATTICES), 4), sharey=True)
    colours = dict(zip(YOUNG, ("tab:blue", "tab:cyan", "k", "tab:orange", "tab:red")))
    for ax, lattice in zip(axes, LATTICES):
        for young in YOUNG:
            name = f"{lattice}_{young}"
            if name not in cases:
                continue
            c, fraction = cases[name], fraction_of_the_way(cases, name)
            share = "" if fraction is None else f" ({100 * fraction:.0f} %)"
            ax.plot(c["t"], c["angle"], color=colours[young],
                    label=f"θ_Y = {young}°: {c['angle_last_quarter']:.1f}°{share}")
            ax.axhline(young, color=colours[young], lw=0.8, ls=":")
        ax.set(title=lattice.replace("_", ", "), xlabel="t", ylim=(75, 105))
        ax.legend(fontsize=7)
    axes[0].set_ylabel("contact angle (deg); dotted: Young")
    fig.suptitle(f"90° cap at t = 0, wall tensions of θ_Y; Δx = 1/{INV_DX}, 2 × 1 box "
                 "(in brackets: the fraction of the way from the 90° control to θ_Y, last quarter)", fontsize=9)
    fig.tight_layout()
    fig.savefig(OUT.with_suffix(".png"), dpi=110)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_case_arguments(parser, CASES)
    parser.add_argument("--plot", action="store_true", help="only draw the PNG from the JSON")
    args = parser.parse_args()
    if args.plot:
        return plot(json.loads(OUT.read_text())["cases"])
    if args.case:
        print(json.dumps(run_case(args.case)))
        return
    from _machine import machine_info, write_results
    machine = machine_info()
    done = {name: dict(case, machine=machine) for name, case in run_cases(__file__, args.cases, args.jobs)}
    old = json.loads(OUT.read_text()) if OUT.exists() else {}
    cases = {**old.get("cases", {}), **done}
    write_results(OUT, {"what": __doc__.split("\n")[0], "cases": cases})
    for name in sorted(done):
        c, fraction = cases[name], fraction_of_the_way(cases, name)
        share = "control" if fraction is None else f"{100 * fraction:.0f} % of the way"
        print(f"{name:20s} θ_Y {c['young']}°: {c['angle_start']:.2f}° → {c['angle_last_quarter']:.2f}° "
              f"± {c['angle_last_quarter_std']:.2f} ({share}), base {c['base_start']:.3f} → "
              f"{c['base_last_quarter']:.3f}, KE {c['ke_last_quarter']:.1e}, {c['wall_s']:.0f} s")
    plot(cases)


if __name__ == "__main__":
    main()
