"""Linear stability of the square lattice and of the relaxed drops (`sphjax.linear_modes`).

Long runs of the 90° drop at rest (mirror_point.py) show modes that the start's symmetry
forbids growing exponentially from round-off. This script computes the growth rates directly:
the eigenvalues s of the linearised dynamics d/dt[δx, δv] = [[0, I], [K, D]][δx, δv] about a
configuration, and where each mode lives.

* ``lattice_dx20``, ``lattice_dx30``: one fluid on the uniform square lattice in a periodic 1 × 1
  box (two phases of equal density and viscosity, no surface tension: an exact equilibrium at
  pressure χ), for
  background pressures χ = factor × the 90° sessile drop's (Δx = 1/20 and 1/30), the viscosity
  tripled, the hexagonal lattice of the same area per particle, and kernel widths h = 1.1–1.5 Δx.
* ``free_dx20``, ``mirror_dx20``, ``mirror_dx30``: the relaxed states at t = 10 of the free drop
  (Fig. 5's symmetric reference) and of the 90° sessile drop with the mirror point, against the growth rates measured in their
  runs to t = 40 (results/mirror_point.json). For each of the fastest modes: its parity under
  the drop's mirror (and, for the free drop, the 90° rotation that forbids m = 2), the share of
  its displacement in the drop, near the wall and near the contact points, and where it is.

    python experiments/linear_stability.py                         # all, ~40 min on 2 cores
    python experiments/linear_stability.py --cases lattice_dx20 free_dx20   # some, merged into the JSON
    python experiments/linear_stability.py --plot                  # results/linear_stability.png

Results: results/linear_stability.json, with the wall time of each lattice and, for each drop,
of the run to t = 10 and of the modes (the Jacobian and the eigenproblem).
"""
from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)  # the scenes are float64 (sphjax leaves the choice to the program)

import argparse
import json
import pathlib
import time

import numpy as np

HERE = pathlib.Path(__file__).parent
OUT = HERE / "results" / "linear_stability.json"
T_RELAX = 10.0
N_MODES = 12
# the drops: (1/Δx, scene, keywords, the run in mirror_point.json whose growth rate they predict)
DROPS = {"free_dx20": (20, "free", {}, "free_t40"),
         "mirror_dx20": (20, "sessile", {}, "mirror_90_t40"),  # the default treatment, smooth_image
         "mirror_dx30": (30, "sessile", {}, "mirror_90_dx30_t40")}
# the χ sweep (in units of the sessile drop's χ), η × 3, the hexagonal lattice, and the kernel width h/Δx
LATTICE_VARIANTS = ([dict(chi_factor_of_default=f) for f in (0.0, 0.5, 1.0, 2.0, 4.0)] + [dict(eta=0.3)]
                    + [dict(lattice="hexagonal", chi_factor_of_default=f) for f in (1.0, 4.0)]
                    + [dict(h_factor=f) for f in (1.1, 1.2, 1.25, 1.3, 1.35, 1.4, 1.5)])
LATTICE_DEFAULTS = dict(chi_factor_of_default=1.0, eta=0.1, lattice="square", h_factor=1.0)
LATTICES = {"lattice_dx20": 20, "lattice_dx30": 30}


def uniform_fluid(inv_dx: int, chi: float, eta: float = 0.1, lattice: str = "square", h_factor: float = 1.0):
    """One fluid at rest on a periodic ``lattice`` ("square": the 1 × 1 box; "hexagonal": ≈ 1 × 1,
    `scenes.drops.periodic_lattice`) at background pressure ``chi``, viscosity ``eta`` and
    h = ``h_factor`` Δx: `periodic_drop`'s two phases with equal properties and no surface tension,
    so both lattices get the same sound speed and step."""
    import sphjax
    scene = sphjax.scenes.periodic_drop(dx=1 / inv_dx, box=1.0, radius=0.25, chi=chi, eta_drop=eta, eta_ambient=eta,
                                        h_factor=h_factor, lattice=lattice)
    return scene.replace(model=scene.model.replace(surface_tension=False))


def run_lattice(inv_dx: int) -> dict:
    """The fastest growth rate of the uniform lattice for each of `LATTICE_VARIANTS` at Δx = 1/inv_dx."""
    import sphjax
    from sphjax.derivatives import linear_modes
    chi0 = float(sphjax.scenes.sessile_drop(dx=1 / inv_dx).params.chi)
    rows = []
    for variant in LATTICE_VARIANTS:
        v = dict(LATTICE_DEFAULTS, **variant)
        started = time.time()
        chi = v["chi_factor_of_default"] * chi0
        scene = uniform_fluid(inv_dx, chi, v["eta"], v["lattice"], v["h_factor"])
        rows.append({"inv_dx": inv_dx, **v, "chi": chi,
                     "max_growth_rate": linear_modes(scene, n_modes=1).max_growth_rate, "wall_s": time.time() - started})
        print(rows[-1])
    return {"rows": rows}


def symmetry_partners(x, centre, rotation):
    """For the symmetry x -> R (x − c) + c: the index of the particle at R⁻¹ (x − c) + c for every
    particle (where (P δx)(x) = R δx(R⁻¹ x) reads its displacement), and whether one is there."""
    from scipy.spatial import cKDTree
    image = (x - centre) @ rotation  # rows: R⁻¹ (x − c) = Rᵀ (x − c), R orthogonal
    dist, j = cKDTree(x).query(image + centre)
    return j, dist < 1e-6


def parity(shape, partners, ok, rotation):
    """⟨δx, P δx⟩ / |δx|² for the symmetry P δx(x) = R δx(R⁻¹ x) (+1 even, −1 odd)."""
    moved = shape[partners] @ rotation.T
    return float(np.real(np.vdot(shape[ok], moved[ok])) / np.real(np.vdot(shape, shape)))


MIRROR_X = np.diag([-1.0, 1.0])
ROTATION_90 = np.array([[0.0, -1.0], [1.0, 0.0]])


def describe_modes(modes, x, phase, scene, kind: str) -> list[dict]:
    """Parity, shares of |δx|² and where each mode lives."""
    dx = scene.model.dx
    drop = phase == 0
    if kind == "free":
        centre = np.asarray(scene.info["centre"])
        symmetries = {"mirror_x": MIRROR_X, "rotation_90": ROTATION_90}
    else:
        centre = np.array([x[drop, 0].mean(), 0.0])
        symmetries = {"mirror_x": MIRROR_X}
        base = drop & (x[:, 1] < dx)
        contacts = np.array([[x[base, 0].min(), 0.0], [x[base, 0].max(), 0.0]])
        near_contact = np.min(np.linalg.norm(x[:, None] - contacts[None], axis=-1), axis=1) < 3 * scene.model.h
    partners = {k: symmetry_partners(x, centre, r) for k, r in symmetries.items()}
    out = []
    for s, shape in zip(modes.rates, modes.position):
        share = np.sum(np.abs(shape) ** 2, axis=1)
        row = {"rate": float(s.real), "frequency": float(s.imag), "share_drop": float(share[drop].sum()),
               "participation": float(1 / np.sum(share**2)), "weighted_position": (share @ x).tolist(),
               "parity": {k: parity(shape, j, ok, symmetries[k]) for k, (j, ok) in partners.items()}}
        if kind == "free":
            r = np.linalg.norm(x - centre, axis=1)
            row["share_interface"] = float(share[np.abs(r - scene.info["radius"]) < 2 * dx].sum())
        else:
            row["share_near_wall"] = float(share[x[:, 1] < 3 * scene.model.h].sum())
            row["share_near_contact"] = float(share[near_contact].sum())
        out.append(row)
    return out


def run_drop(name: str) -> dict:
    import sphjax
    from sphjax.derivatives import linear_modes
    inv_dx, kind, kw, measured_run = DROPS[name]
    scene = sphjax.scenes.sessile_drop(dx=1 / inv_dx, **kw)
    if kind == "free":
        scene = sphjax.scenes.symmetric_reference(scene)
    started = time.time()
    state = sphjax.simulate(scene, T_RELAX, n_records=10, progress=False).state
    relaxed = time.time()
    modes = linear_modes(scene, state, n_modes=N_MODES)
    done = time.time()
    fluid = modes.fluid
    x = np.asarray(state.position)[fluid]
    phase = np.asarray(scene.particles.phase)[fluid]
    measured = None
    runs = json.loads((HERE / "results" / "mirror_point.json").read_text())["cases"]
    if measured_run in runs:
        run = runs[measured_run]
        measured = run["growth_rates"] if kind == "free" else {"drop_velocity_x": run["growth_rate_drop_velocity_x"]}
    return {"inv_dx": inv_dx, "kind": kind, "scene_keywords": kw, "t_relax": T_RELAX, "n_fluid": int(len(fluid)),
            "ke_at_t_relax": float(np.sum(sphjax.observables.kinetic_energy(state, scene.particles, scene.model))),
            "max_acceleration_at_t_relax": float(np.abs(np.asarray(state.acceleration)[fluid]).max()),
            "n_unstable_of_shown": int(np.sum(modes.rates.real > 0.05)), "measured_growth_rates": measured,
            "measured_in": measured_run, "modes": describe_modes(modes, x, phase, scene, kind),
            "top_mode_position": modes.position[0].real.tolist(), "position": x.tolist(), "phase": phase.tolist(),
            "wall_s": {"relax": relaxed - started, "modes": done - relaxed}}


def merge(name: str, result: dict):
    data = json.loads(OUT.read_text()) if OUT.exists() else {"cases": {}}
    data["cases"][name] = result
    from _machine import machine_info
    data["machine"] = machine_info()
    OUT.write_text(json.dumps(data, indent=1))


def plot():
    """results/linear_stability.png: the uniform lattice's rate against χ and against h/Δx, the drops'
    fastest modes against the rates measured in their runs, and the sessile drop's fastest mode."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    cases = json.loads(OUT.read_text())["cases"]
    fig, axes = plt.subplots(1, 4, figsize=(20, 4.6))
    rows = [r for name in LATTICES if name in cases for r in cases[name]["rows"]]
    colours = {20: "tab:blue", 30: "tab:orange"}

    def varies_only(row, key):  # the row differs from LATTICE_DEFAULTS in ``key`` at most
        return all(row[k] == v for k, v in LATTICE_DEFAULTS.items() if k != key)

    for inv_dx, colour in colours.items():
        mine = [r for r in rows if r["inv_dx"] == inv_dx]
        sweep = [r for r in mine if varies_only(r, "chi_factor_of_default")]
        axes[0].plot([r["chi"] for r in sweep], [r["max_growth_rate"] for r in sweep], "o-", color=colour,
                     label=f"square, Δx = 1/{inv_dx}")
        for r in mine:
            if r["lattice"] == "hexagonal" or r["eta"] != 0.1:
                marker, label = ("s", "hexagonal") if r["lattice"] == "hexagonal" else ("^", "square, η × 3")
                label = f"{label}, 1/{inv_dx}"
                shown = label in axes[0].get_legend_handles_labels()[1]
                axes[0].plot(r["chi"], r["max_growth_rate"], marker, color=colour, mfc="none", ms=9,
                             label=None if shown else label)
        widths = sorted((r for r in mine if varies_only(r, "h_factor")), key=lambda r: r["h_factor"])
        axes[1].plot([r["h_factor"] for r in widths], [r["max_growth_rate"] for r in widths], "o-", color=colour,
                     label=f"Δx = 1/{inv_dx}")
    axes[0].set(xlabel="background pressure χ", ylabel="fastest growth rate Re s",
                title="uniform lattice at rest, no surface tension")
    axes[0].legend(fontsize=7)
    axes[1].set(xlabel="h / Δx", ylabel="fastest growth rate Re s", title="square lattice, the default χ: kernel width")
    axes[1].legend(fontsize=8)
    ax = axes[2]
    for k, (name, colour) in enumerate((("free_dx20", "k"), ("mirror_dx20", "tab:green"), ("mirror_dx30", "tab:olive"))):
        if name not in cases:
            continue
        c = cases[name]
        rates = [m["rate"] for m in c["modes"]]
        ax.plot(np.full(len(rates), k), rates, "_", ms=20, color=colour)
        for key, value in (c["measured_growth_rates"] or {}).items():
            if value is not None and key in ("mode_2", "drop_velocity_x"):
                ax.plot(k, value, "*", ms=12, color="tab:red", label="measured in the run to t = 40" if k == 0 else None)
    ax.set_xticks(range(3), ["free drop\n1/20", "sessile, mirror\n1/20", "sessile, mirror\n1/30"])
    ax.set(ylabel="growth rate Re s", title=f"fastest modes of the drop at t = {T_RELAX:g}")
    ax.legend(fontsize=8)
    ax = axes[3]
    c = cases.get("mirror_dx30")
    if c is not None:
        x, phase, u = np.asarray(c["position"]), np.asarray(c["phase"]), np.asarray(c["top_mode_position"])
        ax.scatter(x[:, 0], x[:, 1], s=2, c=np.where(phase == 0, "tab:blue", "0.8"))
        big = np.linalg.norm(u, axis=1) > 0.02 * np.linalg.norm(u, axis=1).max()
        ax.quiver(x[big, 0], x[big, 1], u[big, 0], u[big, 1], color="tab:red", scale=2.0)
        ax.set_aspect("equal")
        ax.set(xlim=(0.4, 1.6), ylim=(0, 1), title=f"fastest mode, sessile 1/30 (s = {c['modes'][0]['rate']:.2f})")
    fig.tight_layout()
    fig.savefig(HERE / "results" / "linear_stability.png", dpi=110)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", nargs="+", default=[*LATTICES, *DROPS], choices=[*LATTICES, *DROPS])
    parser.add_argument("--plot", action="store_true")
    args = parser.parse_args()
    if args.plot:
        plot()
        return
    for name in args.cases:
        result = run_lattice(LATTICES[name]) if name in LATTICES else run_drop(name)
        merge(name, result)
        summary = {k: v for k, v in result.items() if k in ("measured_growth_rates", "wall_s", "n_unstable_of_shown")}
        print(name, summary, [(round(m["rate"], 3), m.get("parity")) for m in result.get("modes", [])[:4]])


if __name__ == "__main__":
    main()
