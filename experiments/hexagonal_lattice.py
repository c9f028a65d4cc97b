"""The 90° drop cut from the hexagonal lattice, with the Wendland C4 kernel (``lattice="hexagonal"``,
``kernel="wendland_c4"``), against the default square lattice and quintic spline.

`sphjax.linear_modes` finds the square lattice a saddle under the background pressure with either
kernel, and the hexagonal one stable with C4 only (experiments/README.md, "Linear stability").
This script runs what that predicts for the drops, to t = 40 at Δx = 1/20 and 1/30: the free drop
of Fig. 5 (`scenes.symmetric_reference`, its KE halved; the circle, and the paper's mirrored
rectangle, ``free_mirror*``) and the sessile drop with the mirror point
(the image method) and with the original method, each on both lattices and kernels where it
says something, from the paper's rectangle and from the equilibrium semicircle (``*_cap``,
``start="cap"``). It records what `mirror_point.py` records (the KE and its window means, the
angle, the base width, the mean velocity that the start's symmetry makes zero).

Each case runs in a process of its own, two at a time; results/hexagonal_lattice.json keeps the
cases of earlier invocations (``--cases`` merges), and ``--plot`` draws results/hexagonal_lattice.png.

    python experiments/hexagonal_lattice.py                                # ~1 hour on 2 cores
    python experiments/hexagonal_lattice.py --cases free_hex_c4 mirror_hex_c4 none_hex_c4
    python experiments/hexagonal_lattice.py --plot
"""
from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)  # the scenes are float64 (sphjax leaves the choice to the program)

import argparse
import json
import pathlib

import numpy as np

from _processes import add_case_arguments, run_cases
from mirror_point import run_free_drop, run_sessile_drop

HERE = pathlib.Path(__file__).parent
T_END = 40.0
HEX = {"lattice": "hexagonal"}
C4 = {"kernel": "wendland_c4"}
ORIGINAL = {"contact_line": "original"}  # the committed none_* cases: contact_line "none" with wall stress S
# name: (1/dx, "free", "free_mirror" or "sessile", scene keywords); the sessile drops have the mirror point (the
# sessile_drop default) unless "none" (the original method)
CAP = {"start": "cap"}  # the 90° drop started as its equilibrium semicircle instead of the rectangle
CASES = {}
for inv_dx, suffix in ((20, ""), (30, "_dx30")):
    CASES.update({f"free_hex_c4{suffix}": (inv_dx, "free", dict(HEX, **C4)),
                  f"mirror_hex_c4{suffix}": (inv_dx, "sessile", dict(HEX, **C4)),
                  f"none_hex_c4{suffix}": (inv_dx, "sessile", dict(ORIGINAL, **HEX, **C4)),
                  f"mirror_hex_c4_cap{suffix}": (inv_dx, "sessile", dict(HEX, **C4, **CAP)),
                  f"none_hex_c4_cap{suffix}": (inv_dx, "sessile", dict(ORIGINAL, **HEX, **C4, **CAP)),
                  f"mirror_cap{suffix}": (inv_dx, "sessile", CAP),
                  f"none_cap{suffix}": (inv_dx, "sessile", dict(ORIGINAL, **CAP))})
    # the paper's reference: the rectangle with its mirror image, relaxing as the sessile drop does
    CASES.update({f"free_mirror_hex_c4{suffix}": (inv_dx, "free_mirror", dict(HEX, **C4)),
                  f"free_mirror{suffix}": (inv_dx, "free_mirror", {})})
CASES.update({"free_hex": (20, "free", HEX), "free_c4": (20, "free", C4), "mirror_hex": (20, "sessile", HEX)})


def run_case(name: str) -> dict:
    inv_dx, kind, kw = CASES[name]
    if kind == "sessile":
        return dict(run_sessile_drop(inv_dx, T_END, **kw), scene_kind=kind, keywords=kw)
    reference = "mirror" if kind == "free_mirror" else "circle"
    return dict(run_free_drop(inv_dx, T_END, reference=reference, **kw), scene_kind=kind, keywords=kw)


def plot(cases: dict):
    """results/hexagonal_lattice.png: the drop KE against t, one panel per resolution, with the
    mirror-point runs of the square lattice (results/mirror_point.json, dotted) for comparison;
    solid: hexagonal + C4 (sessile: from the cap), dash-dot: hexagonal + C4 from the rectangle,
    dashed: one of the two changes only; purple: the free drop from the mirrored rectangle."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    square = json.loads((HERE / "results" / "mirror_point.json").read_text())["cases"]
    reference = {20: {"free, square, quintic": square.get("free_t40"), "mirror, square, quintic": square.get("mirror_90_t40"),
                      "none, square, quintic": square.get("none_90_t40")},
                 30: {"free, square, quintic": square.get("free_dx30_t40"),
                      "mirror, square, quintic": square.get("mirror_90_dx30_t40"),
                      "none, square, quintic": square.get("none_90_dx30_t40")}}
    colours = {"free": "k", "mirror": "tab:green", "none": "tab:red"}
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
    for ax, inv in zip(axes, (20, 30)):
        for label, c in reference[inv].items():
            if c:
                ax.semilogy(c["t"][1:], c["ke"][1:], color=colours[label.split(",")[0]], lw=0.7, ls=":",
                            label=f"{label}{'' if label.startswith('free') else ', rectangle'}: t≥30 {c['ke_last_quarter']:.1e}")
        for name, c in sorted(cases.items()):
            if c["inv_dx"] != inv:
                continue
            kind = name.split("_")[0]
            kw = c["keywords"]
            mirrored = c.get("reference") == "mirror"
            if kind == "free":
                start = ", mirrored rectangle" if mirrored else ""
            else:
                start = ", " + kw.get("start", "rectangle")
            label = f"{kind}, {kw.get('lattice', 'square')}, {kw.get('kernel', 'quintic')}{start}"
            hex_c4 = kw.get("kernel") == "wendland_c4" and kw.get("lattice") == "hexagonal"
            at_rest_start = kw.get("start") == "cap" or (kind == "free" and not mirrored)
            line = ("-" if at_rest_start else "-.") if hex_c4 else (":" if not kw else "--")
            ke = np.maximum(np.asarray(c["ke"][1:]), 1e-30)
            colour = "tab:purple" if mirrored else colours[kind]  # the paper's reference
            ax.semilogy(c["t"][1:], ke, color=colour, lw=1.0, ls=line,
                        label=f"{label}: t≥30 {c['ke_last_quarter']:.1e}")
        ax.set(title=f"90°, Δx = 1/{inv}", xlabel="t")
        ax.legend(fontsize=7)
    axes[0].set_ylabel("drop kinetic energy (free drop: halved)")
    fig.tight_layout()
    fig.savefig(HERE / "results" / "hexagonal_lattice.png", dpi=110)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_case_arguments(parser, CASES)
    parser.add_argument("--plot", action="store_true", help="only draw results/hexagonal_lattice.png from the JSON")
    args = parser.parse_args()
    path = HERE / "results" / "hexagonal_lattice.json"
    if args.plot:
        plot(json.loads(path.read_text())["cases"])
        return
    if args.case:
        print(json.dumps(run_case(args.case)))
        return
    from _machine import machine_info, write_results
    machine, done = machine_info(), {}
    for name, case in run_cases(__file__, sorted(args.cases, key=lambda n: -CASES[n][0]), args.jobs):
        done[name] = dict(case, machine=machine)
        angle = "" if case["angle_last_quarter"] is None else f", angle {case['angle_last_quarter']:.2f}°"
        print(f"{name:20s} KE t∈[5,8] {case['ke_t5_8']:.1e}, t∈[12,16] {case['ke_t12_16']:.1e}, "
              f"t≥30 {case['ke_last_quarter']:.1e}{angle}, {case['wall_s']:.0f} s", flush=True)
    old = json.loads(path.read_text()) if path.exists() else {}  # read late: another invocation may have written
    write_results(path, {"what": __doc__.split("\n")[0], "cases": {**old.get("cases", {}), **done}})


if __name__ == "__main__":
    main()
