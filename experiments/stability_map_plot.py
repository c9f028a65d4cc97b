"""The figure of `stability_map.py`: one panel per swept parameter, each run's error over its
accuracy bound (stable, inaccurate) or where it failed (unstable, rejected)."""
from __future__ import annotations

import math
import pathlib

COLOURS = {"stable": "tab:green", "inaccurate": "tab:orange", "unstable": "tab:red", "rejected": "tab:gray"}
MARKERS = {"sessile_image": "o", "sessile_none": "s", "periodic": "^"}
XLABEL = {"dt_factor": "dt / dt_stable", "chi_multiple": "χ / (0.23 σ/Δx)", "density_ratio": "ρ_drop / ρ_ambient",
          "viscosity_ratio": "η_drop / η_ambient", "dx": "1/Δx"}
ZERO_AT = 0.2      # where χ = 0 sits on the log axis
JITTER = {"sessile_image": 0.93, "sessile_none": 1.07, "periodic": 1.0}  # x offsets, so markers do not hide
SHORT = {"wall_penetration": "wall", "density": "ρ", "kinetic_energy": "KE", "nan": "NaN", "left_domain": "out"}
Y_UNSTABLE = 20.0  # where unstable runs sit (y is error/bound otherwise)
Y_REJECTED = 40.0


def _x(rec: dict, param: str) -> float:
    """The run's value of ``param`` (default runs sit at the default's value in every panel)."""
    if param == "chi_multiple":
        v = rec.get("chi_multiple", rec["value"] if rec["param"] == param else None)
        if v is None:  # a rejected default-χ run: the rule's multiple is unknown
            return math.nan
        return v if v > 0 else ZERO_AT
    if param == "dx":
        return 1.0 / rec["kwargs"]["dx"]
    if rec["param"] == param:
        return rec["value"]
    return 1.0


def plot(runs: list[dict], path: pathlib.Path, sweeps: dict, scene_sweeps: dict):
    """One panel per swept parameter (``sweeps``): each run's error over its bound, or where it
    failed; ``scene_sweeps`` names the parameters each scene sweeps."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter, NullLocator
    params = list(sweeps)
    fig, axes = plt.subplots(2, 3, figsize=(13.5, 8.0))
    axes = axes.ravel()
    ticks = {"dt_factor": ([0.25, 0.5, 1, 2, 4, 8, 16], None), "chi_multiple": ([ZERO_AT, 0.5, 1, 2, 4], ["0", "0.5", "1", "2", "4"]),
             "density_ratio": ([1, 10, 100, 1000], None), "viscosity_ratio": ([1, 10, 100], None),
             "dx": ([10, 15, 20], None)}
    for ax, param in zip(axes, params):
        n_unstable = 0
        for rec in runs:
            if param not in scene_sweeps[rec["scene"]] or rec["param"] not in (None, param):
                continue
            x = _x(rec, param) * JITTER[rec["scene"]]
            if not math.isfinite(x):
                continue
            if rec["cls"] == "unstable":
                y = Y_UNSTABLE
            elif rec["cls"] == "rejected":
                y = Y_REJECTED
            else:
                y = max(rec["relative_error"], 1e-3)
            ax.scatter([x], [y], c=COLOURS[rec["cls"]], marker=MARKERS[rec["scene"]], s=60,
                       edgecolors="k", linewidths=0.5, zorder=3, alpha=0.85)
            if rec["cls"] == "unstable":
                n_unstable += 1
                ax.annotate(f"{SHORT.get(rec['cause'], rec['cause'])}\nt={rec['fail_time']:.2g}", (x, y),
                            textcoords="offset points", xytext=(-8, -24 if n_unstable % 2 else 9), fontsize=6.5)
        ax.axhline(1.0, color="k", lw=0.8, ls="--")
        ax.axhspan(Y_UNSTABLE / 1.6, Y_REJECTED * 1.6, color="0.93", zorder=0)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_ylim(1e-3, Y_REJECTED * 1.6)
        values, labels = ticks[param]
        ax.xaxis.set_major_locator(plt.FixedLocator(values))
        ax.xaxis.set_minor_locator(NullLocator())
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xticklabels(labels or [f"{v:g}" for v in values])
        ax.set_xlim(min(values) / 1.5, max(values) * 1.5)
        ax.set_xlabel(XLABEL[param])
        ax.set_ylabel("error / bound")
        ax.grid(True, which="major", alpha=0.3)
        ax.text(0.02, 0.97, "unstable / rejected", transform=ax.transAxes, fontsize=7, va="top", color="0.4")
    leg = axes[-1]
    leg.axis("off")
    handles = [plt.Line2D([], [], ls="", marker="o", markersize=8, color=c, label=k) for k, c in COLOURS.items()]
    handles += [plt.Line2D([], [], ls="", marker=m, markersize=8, color="w", markeredgecolor="k", label=k)
                for k, m in MARKERS.items()]
    leg.legend(handles=handles, loc="upper left", fontsize=9, frameon=False)
    leg.text(0.0, 0.35, "error / bound:\n  periodic drop |Δp/(σ/R) − 1| / 10 %\n  sessile drop |θ − θ_Young| / 10°"
             "\n    (at t = 2 from a rectangle: a screening)\nunstable: SimulationError (cause, failure time)\n"
             "default point in every panel (χ at the scene's rule)", transform=leg.transAxes, fontsize=8.5, va="top")
    fig.suptitle("Stability map: sessile drop (120°, Δx = 1/15) and periodic drop (Δx = 1/20)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
