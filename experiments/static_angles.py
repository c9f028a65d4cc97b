"""Static contact angles of the sessile drop: wall treatments, starting shapes, resolution.

For each case the drop relaxes from a rectangle (or a tall / flat patch of the same area) and the
contact angle (circle fit above 3h, `sphjax.observables.contact_angle`) is averaged over the last
quarter of the run. Writes experiments/results/static_angles.json (appending/overwriting by case).

    python experiments/static_angles.py --dx 20 30 40 --angles 60 120 --contact-lines smooth_image image
    python experiments/static_angles.py --dx 20 30 --angles 120 60 --t-end 30   # equilibria
    python experiments/static_angles.py --dx 20 --angles 120 60 --t-end 30 --chi-factor 8
    python experiments/static_angles.py --plot      # results/static_angles_long.png from the JSON
    python experiments/static_angles.py --plot-dx   # results/static_angles_dx.png: the angles against Δx
    python experiments/static_angles.py --dx 20 30 --angles 120 60 --starts cap rectangle other \
        --t-end 30 --lattice hexagonal --kernel wendland_c4
    python experiments/static_angles.py --plot-hexagonal   # results/static_angles_hexagonal.png

The committed cases made before the wall treatments were named record the former switches
(wall-stress "variant", "wall_pressure", "wall_average"); a new case records its treatment and,
for comparison with them, the switches it amounts to (`FORMER_SWITCHES`).
"""
from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)  # the scenes are float64 (sphjax leaves the choice to the program)

import argparse
import json
import pathlib
import platform

import numpy as np

import sphjax
from _runs import simulate_kept
from sphjax.kernels import KERNELS
from sphjax.model import CONTACT_LINE_TREATMENTS
from sphjax.scenes.base import LATTICES

OUT = pathlib.Path(__file__).parent / "results" / "static_angles.json"
WALL_TENSIONS = {60: (0.5, 1.0), 90: (0.0, 0.0), 120: (1.0, 0.5)}  # (σ¹ʷ, σ²ʷ), σ¹² = 1
OTHER_START = {60: "flat", 90: "tall", 120: "tall"}
CHI_FACTOR = 4.0  # the scenes' default background-pressure rule (cases made with 2.0 before it changed)
# what each treatment (Model.contact_line) is in the former switches' terms: (variant, wall_average), traction pressure
FORMER_SWITCHES = {"original": ("A", "shepard"), "image": ("C", "shepard"), "smooth_image": ("S", "mirror")}


def _key(case: dict) -> tuple:
    """What identifies a case in the JSON (cases from before a field existed get its old value)."""
    return (case["angle_young"], case["variant"], case["start"], round(1 / case["dx"]), case["contact_line"],
            case.get("no_slip", True), case.get("chi_factor", 2.0), case.get("wall_pressure", "adami"),
            round(case["t_end"]), case.get("h_factor", 1.0),  # t = 10 and t = 30 runs are both kept
            case.get("wall_average", "shepard"), case.get("lattice", "square"), case.get("kernel", "quintic"))


def _default_lattice(case: dict) -> bool:
    """Whether the case is on the square lattice with the quintic spline (the scenes' defaults)."""
    return case.get("lattice", "square") == "square" and case.get("kernel", "quintic") == "quintic"


def run_case(angle: int, start: str, dx: float, t_end: float, contact_line: str = "smooth_image",
             no_slip: bool = True, h_factor: float = 1.0, chi_factor: float = CHI_FACTOR, lattice: str = "square",
             kernel: str = "quintic") -> dict:
    s1w, s2w = WALL_TENSIONS[angle]
    variant, wall_average = FORMER_SWITCHES[contact_line]
    scene = sphjax.scenes.sessile_drop(sigma_1w=s1w, sigma_2w=s2w, dx=dx, start=start, chi_factor=chi_factor,
                                       contact_line=contact_line, no_slip=no_slip, h_factor=h_factor,
                                       lattice=lattice, kernel=kernel,
                                       box_width=3.0, box_height=1.5)  # room for the tall and flat starts
    result, failed, wall = simulate_kept(scene, t_end, n_records=40, progress=False)
    h = result.history
    late = h["t"] >= 0.75 * h["t"][-1]
    ke = h["kinetic_energy"][:, 0]
    return {
        "angle_young": angle, "variant": variant, "contact_line": contact_line, "start": start,
        "no_slip": no_slip, "chi_factor": chi_factor, "wall_pressure": "traction", "h_factor": h_factor,
        "wall_average": wall_average, "lattice": lattice, "kernel": kernel,
        "dx": dx, "t_end": float(h["t"][-1]), "failed": failed,
        "angle": float(np.mean(h["contact_angle"][late])), "angle_std": float(np.std(h["contact_angle"][late])),
        "angle_final": float(h["contact_angle"][-1]), "height": float(np.mean(h["drop_height"][late])),
        "base": float(np.mean(h["base_width"][late])), "ke_drop_late": float(np.mean(ke[late])),
        "max_density_error": float(np.max(h["density_error"])), "min_pressure": float(np.min(h["min_pressure"])),
        "n_particles": scene.particles.n, "steps": result.stats["steps"], "wall_time_s": wall,
        "history": {"t": h["t"].tolist(), "angle": h["contact_angle"].tolist(), "ke_drop": ke.tolist()},
    }


def plot_long_runs(data: dict, t_min: float = 25.0):
    """results/static_angles_long.png: the angle against time of every run to t >= ``t_min``
    (both starts of each case, one panel per Young angle), and the equilibrium error (mean of
    the two starts over the last quarter) against the run's wall time."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    cases = [c for c in data["cases"] if c["t_end"] >= t_min and c["contact_line"] == "smooth_image"
             and c.get("wall_pressure") == "traction" and _default_lattice(c)]
    angles = sorted({c["angle_young"] for c in cases})
    fig, axes = plt.subplots(1, len(angles) + 1, figsize=(4.2 * (len(angles) + 1), 3.6))
    colours = {"S": "tab:blue", "C": "tab:red", "B": "tab:orange", "S mirror": "tab:green"}
    pairs = {}
    for c in cases:
        ax = axes[angles.index(c["angle_young"])]
        inv, h = round(1 / c["dx"]), c.get("h_factor", 1.0)
        kernel = "" if h == 1.0 else f" h={h:g}Δx"
        mirror = " mirror" if c.get("wall_average") == "mirror" else ""
        kernel += "" if c["chi_factor"] == CHI_FACTOR else f" χ×{c['chi_factor'] / CHI_FACTOR:g}"
        ax.plot(c["history"]["t"][1:], c["history"]["angle"][1:], color=colours.get(c["variant"] + mirror, "k"),
                ls="--" if kernel else {20: ":", 30: "-."}.get(inv, "-"), lw=1.2,
                label=f"{c['variant']} 1/{inv}{kernel}{mirror} {c['start']}")
        pairs.setdefault((c["angle_young"], c["variant"], inv, kernel, mirror), []).append(c)
    for ax, young in zip(axes, angles):
        ax.axhline(young, color="k", lw=0.8)
        ax.set(xlabel="t", ylabel="contact angle (deg)", title=f"Young {young}°",
               ylim=(young - 15, young + 15))
        ax.legend(fontsize=6)
    ax = axes[-1]
    for (young, variant, inv, kernel, mirror), both in sorted(pairs.items()):
        if len(both) == 2:
            error = np.mean([c["angle"] for c in both]) - young
            cost = np.mean([c["wall_time_s"] for c in both])
            ax.scatter(cost, error, color=colours.get(variant + mirror, "k"), marker="o" if young > 90 else "s",
                       facecolors="none" if kernel else None)
            ax.annotate(f"{variant} {young}° 1/{inv}{kernel}{mirror}", (cost, error), fontsize=7)
    ax.axhspan(-2, 2, color="0.9", zorder=0)  # the 2° goal
    ax.set(xscale="log", xlabel="wall time of one run to t = 30 (s, one core)",
           ylabel="equilibrium angle − Young (deg)", title="error against cost")
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())  # decades only: no overlapping labels
    fig.tight_layout()
    fig.savefig(OUT.with_name("static_angles_long.png"), dpi=120)


def plot_resolution(data: dict, t_min: float = 25.0):
    """results/static_angles_dx.png and a Markdown table on stdout: for each Young angle and wall
    average (variant S), the last-quarter angle of the two starts against Δx. The midpoint is the
    equilibrium estimate, the gap between the starts the band in which the drop can still rest
    (how far the run is from one equilibrium, or how much the discrete wall pins the line)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = {}
    for c in data["cases"]:
        if (c["t_end"] >= t_min and c["variant"] == "S" and c["contact_line"] == "smooth_image"
                and c.get("wall_pressure") == "traction" and c.get("h_factor", 1.0) == 1.0 and c["failed"] is None
                and _default_lattice(c)):
            key = (c["angle_young"], c.get("wall_average", "shepard"), c["chi_factor"], round(1 / c["dx"]))
            groups.setdefault(key, {})[c["start"]] = c
    angles = sorted({k[0] for k in groups})
    fig, axes = plt.subplots(1, len(angles), figsize=(3.6 * len(angles), 3.4), sharey=True)
    styles = {("mirror", CHI_FACTOR): ("tab:green", 0.0006, "mirror point (default)"),  # colour, Δx shift, label
              ("shepard", CHI_FACTOR): ("tab:blue", -0.0006, "Shepard"),
              ("mirror", 2 * CHI_FACTOR): ("tab:purple", 0.0012, "mirror point, χ × 2"),
              ("mirror", 4 * CHI_FACTOR): ("tab:orange", 0.0018, "mirror point, χ × 4")}

    def chi_suffix(chi_factor):
        return "" if chi_factor == CHI_FACTOR else f", χ × {chi_factor / CHI_FACTOR:g}"

    print("| Young | wall average | 1/Δx | rectangle | other start | midpoint − Young | gap | wall time per run |")
    print("|---|---|---|---|---|---|---|---|")
    for (young, average, chi_factor, inv), starts in sorted(groups.items()):
        if len(starts) != 2:
            continue
        lo, hi = sorted(c["angle"] - young for c in starts.values())
        other = next(c for k, c in starts.items() if k != "rectangle")
        mid = (lo + hi) / 2
        colour, shift, label = styles[(average, chi_factor)]
        ax = axes[angles.index(young)]
        ax.errorbar(1 / inv + shift, mid, yerr=[[mid - lo], [hi - mid]], color=colour, marker="o", capsize=3,
                    label=label if inv == 20 else None)
        average += chi_suffix(chi_factor)
        cost = np.mean([c["wall_time_s"] for c in starts.values()])
        print(f"| {young}° | {average} | {inv} | {starts['rectangle']['angle']:.2f}° | {other['angle']:.2f}° "
              f"({other['start']}) | {mid:+.2f}° | {hi - lo:.2f}° | {cost:.0f} s |")
    quiet = OUT.with_name("mirror_point.json")  # the 90° mirror drops: one start, the 2 × 1 box, t = 16
    if quiet.exists() and 90 in angles:
        from mirror_point import MIRROR, MIRROR_CHI8, MIRROR_CHI16, T_END  # the keywords and end time its cases record
        cases = [c for c in json.loads(quiet.read_text())["cases"].values() if c["t_end"] == T_END]
        for keywords in (MIRROR, MIRROR_CHI8, MIRROR_CHI16):
            chi_factor = keywords.get("chi_factor", CHI_FACTOR)
            colour, name = styles[("mirror", chi_factor)][0], "mirror" + chi_suffix(chi_factor)
            runs = sorted((c for c in cases if c["scene_keywords"] == keywords), key=lambda c: c["inv_dx"])
            for i, c in enumerate(runs):
                axes[angles.index(90)].scatter(1 / c["inv_dx"], c["angle_last_quarter"] - 90, color=colour, marker="^",
                                               label=f"{name}, 2 × 1 box, t = 16" if i == 0 else None)
                print(f"| 90° | {name}, 2 × 1 box, t = 16 | {c['inv_dx']} | {c['angle_last_quarter']:.2f}° | – | "
                      f"{c['angle_last_quarter'] - 90:+.2f}° (one start) | – | {c['wall_s']:.0f} s |")
    for ax, young in zip(axes, angles):
        ax.axhline(0, color="k", lw=0.8)
        ax.axhspan(-2, 2, color="0.92", zorder=0)  # the 2° goal
        ax.set(xlabel="Δx", title=f"Young {young}°", xlim=(0, 0.06))
        ax.legend(fontsize=7)
    axes[0].set_ylabel("θ − θ_Young (deg)")
    fig.suptitle("static angles, wall stress S: midpoint of the two starts (bar: the two starts), "
                 "last quarter of t = 30, 3 × 1.5 box", fontsize=9)
    fig.tight_layout()
    fig.savefig(OUT.with_name("static_angles_dx.png"), dpi=120)


def plot_hexagonal(data: dict, t_min: float = 25.0):
    """results/static_angles_hexagonal.png and a Markdown table on stdout: the runs on the
    hexagonal lattice with the Wendland C4 kernel, the angle against time of each start (one
    panel per Young angle and Δx), and per start the last-quarter angle and drop KE."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = [c for c in data["cases"] if c["t_end"] >= t_min and c.get("lattice") == "hexagonal"
             and c.get("kernel") == "wendland_c4"]
    panels = sorted({(c["angle_young"], round(1 / c["dx"])) for c in cases})
    fig, axes = plt.subplots(1, len(panels), figsize=(3.6 * len(panels), 3.4), squeeze=False)
    colours = {"cap": "k", "rectangle": "tab:blue", "flat": "tab:red", "tall": "tab:red"}
    print("| Young | 1/Δx | start | angle (last quarter) | − Young | std | drop KE (last quarter) | wall time |")
    print("|---|---|---|---|---|---|---|---|")
    for ax, (young, inv) in zip(axes[0], panels):
        for c in sorted((c for c in cases if (c["angle_young"], round(1 / c["dx"])) == (young, inv)),
                        key=lambda c: c["start"]):
            ax.plot(c["history"]["t"][1:], c["history"]["angle"][1:], color=colours.get(c["start"], "tab:green"),
                    lw=1.2, label=f"{c['start']}: {c['angle']:.2f}°")
            print(f"| {young}° | {inv} | {c['start']} | {c['angle']:.2f}° | {c['angle'] - young:+.2f}° | "
                  f"{c['angle_std']:.2f}° | {c['ke_drop_late']:.1e} | {c['wall_time_s']:.0f} s |")
        ax.axhline(young, color="k", lw=0.8, ls=":")
        ax.axhspan(young - 2, young + 2, color="0.92", zorder=0)  # the 2° goal
        ax.set(xlabel="t", title=f"Young {young}°, Δx = 1/{inv}", ylim=(young - 10, young + 10))
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel("contact angle (deg)")
    fig.suptitle("hexagonal lattice, Wendland C4, wall stress S, mirror point, 3 × 1.5 box", fontsize=9)
    fig.tight_layout()
    fig.savefig(OUT.with_name("static_angles_hexagonal.png"), dpi=120)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dx", type=int, nargs="+", default=[20], help="1/dx values")
    ap.add_argument("--angles", type=int, nargs="+", default=[60, 90, 120])
    ap.add_argument("--starts", nargs="+", default=["rectangle", "other"])
    ap.add_argument("--t-end", type=float, default=8.0)
    ap.add_argument("--contact-lines", nargs="+", default=["smooth_image"], choices=CONTACT_LINE_TREATMENTS)
    ap.add_argument("--free-slip", action="store_true", help="free-slip walls (default no-slip)")
    ap.add_argument("--h-factor", type=float, default=1.0, help="h/dx (default 1, the paper's; the Laplace "
                    "jump is 3–5 %% low there, experiments/README.md)")
    ap.add_argument("--chi-factor", type=float, default=CHI_FACTOR,
                    help=f"background pressure χ as a multiple of the flat interface's dip (default {CHI_FACTOR:g})")
    ap.add_argument("--lattice", default="square", choices=LATTICES)
    ap.add_argument("--kernel", default="quintic", choices=KERNELS)
    ap.add_argument("--plot", action="store_true", help="only draw results/static_angles_long.png from the JSON")
    ap.add_argument("--plot-hexagonal", action="store_true", help="only draw results/static_angles_hexagonal.png "
                    "from the JSON and print its table")
    ap.add_argument("--plot-dx", action="store_true", help="only draw results/static_angles_dx.png from the JSON and "
                    "print its table")
    args = ap.parse_args()
    data = json.loads(OUT.read_text()) if OUT.exists() else {"cases": []}
    if args.plot:
        return plot_long_runs(data)
    if args.plot_dx:
        return plot_resolution(data)
    if args.plot_hexagonal:
        return plot_hexagonal(data)
    data["machine"] = f"{platform.processor() or platform.machine()}, {platform.system()}"
    for inv, contact_line in ((i, c) for i in args.dx for c in args.contact_lines):
        for angle in args.angles:
            for start in args.starts:
                start = OTHER_START[angle] if start == "other" else start
                case = run_case(angle, start, 1.0 / inv, args.t_end, contact_line, not args.free_slip,
                                args.h_factor, args.chi_factor, args.lattice, args.kernel)
                data = json.loads(OUT.read_text()) if OUT.exists() else data  # other runs may have written
                data["cases"] = [c for c in data["cases"] if _key(c) != _key(case)] + [case]
                OUT.write_text(json.dumps(data, indent=1))
                print(f"1/dx={inv} {args.lattice} {args.kernel} h/dx={args.h_factor:g} χ_factor={args.chi_factor:g} "
                      f"{contact_line} {'free' if args.free_slip else 'no'}-slip θ_Y={angle} start={start}: "
                      f"θ = {case['angle']:.2f} ± {case['angle_std']:.2f}  KE={case['ke_drop_late']:.2e}  "
                      f"({case['wall_time_s']:.0f} s){'  FAILED' if case['failed'] else ''}", flush=True)


if __name__ == "__main__":
    main()
