"""What kind of motion a wall treatment leaves at a 90° contact line.

The committed results/contact_line_currents.json was made with the former switches (wall
stress S and C with Shepard averages, and "none" with S; experiments/README.md, "What S's
kinetic energy at 90° is"); the script now runs the named treatments (`Model.contact_line`),
on two scenes (Δx = 1/20, the 2 × 1 channel of `sessile_drop`):

* the drop: `sessile_drop(dx=1/20)` to t = 8 with the default treatment, at half the time step,
  with three times the viscosity of both phases, with free-slip walls, and with "image" and
  "original"; late = t ≥ 5;
* a slab: the same channel with phase 1 filling |x − 1| < 1/2 from the wall to the lid, so
  every interface is flat and meets the walls at 90°: an exact equilibrium at σʷ = 0 with no
  curvature and no angle to relax. Run to t = 4 (late = t ≥ 2) with the three treatments, and its
  accelerations at t = 0 compared row by row with those of the mid-height row of the same
  column: in the bulk the slab is uniform in y, so whatever differs near a wall is the force
  the wall treatment adds at the contact line.

Writes results/contact_line_currents.json and results/contact_line_currents.png.

    python experiments/contact_line_currents.py          # ~10 minutes on 2 cores
"""
from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)  # the scenes are float64 (sphjax leaves the choice to the program)

import argparse
import pathlib
import time

import jax.numpy as jnp
import numpy as np

import sphjax
from sphjax.engine import prepare

from _machine import machine_info, write_results

HERE = pathlib.Path(__file__).parent
DX = 1 / 20
DROP_CASES = {"smooth_image": {}, "smooth_image, dt/2": {"dt_factor": 0.5},
              "smooth_image, eta x3": {"eta_drop": 0.3, "eta_ambient": 0.3},
              "smooth_image, free slip": {"no_slip": False}, "image": {"contact_line": "image"},
              "original": {"contact_line": "original"}}
SLAB_CASES = {"smooth_image": {}, "image": {"contact_line": "image"}, "original": {"contact_line": "original"}}


def slab(**kw):
    """`sessile_drop`'s channel with phase 1 in |x − centre_x| < 1/2, wall to lid (equal
    densities, so the masses are those of the drop scene). No shape observables: a slab has no cap."""
    scene = sphjax.scenes.sessile_drop(dx=DX, **kw)
    x = np.asarray(scene.state.position)
    fluid = ~np.asarray(scene.particles.is_wall)
    in_slab = np.abs(x[:, 0] - scene.info["centre_x"]) < 0.5
    phase = np.where(fluid, np.where(in_slab, 0, 1), np.asarray(scene.particles.phase))
    info = {k: v for k, v in scene.info.items() if k != "theory"}
    return scene.replace(particles=scene.particles.replace(phase=jnp.asarray(phase, jnp.int32)),
                         info=dict(info, name="slab"), observables=())


def late_summary(result, t_late: float) -> dict:
    h = result.history
    t = np.asarray(h["t"])
    ke = np.asarray(h["kinetic_energy"])[:, 0]
    late = t >= t_late
    out = {"ke_late_mean": float(ke[late].mean()), "ke_late_max": float(ke[late].max()),
           "t": t.tolist(), "ke_phase1": ke.tolist()}
    if "contact_angle" in h:
        a = np.asarray(h["contact_angle"])
        out.update(angle_late_mean=float(a[late].mean()), angle_late_std=float(a[late].std()),
                   contact_angle=a.tolist())
    if "base_width" in h:  # the base drops by about dx when the outermost first-row particle leaves the row
        b = np.asarray(h["base_width"])
        drops = np.flatnonzero(np.diff(b) < -0.5 * DX)
        out.update(base_width=b.tolist(), base_drops=[[float(t[i + 1]), float(b[i + 1] - b[i])] for i in drops])
    return out


def run(scene, t_end: float, t_late: float) -> dict:
    started = time.time()
    result = sphjax.simulate(scene, t_end, n_records=160, progress=False)
    return dict(late_summary(result, t_late), wall_s=time.time() - started, steps=result.stats["steps"],
                dt=float(scene.params.dt))


def static_residual(scene) -> dict:
    """max |a_i − a_bulk(column of i)| over fluid rows 0, 1, 2 (counted from the wall) at t = 0,
    a_bulk being the acceleration of the mid-height particle of the same lattice column; and
    the largest |a| of the mid-height row (the interface layer's own normal force, for scale)."""
    state, _ = prepare(scene)
    x, a = np.asarray(state.position), np.asarray(state.acceleration)
    fluid = ~np.asarray(scene.particles.is_wall)
    row = np.round(x[:, 1] / DX - 0.5).astype(int)
    col = np.round(x[:, 0] / DX - 0.5).astype(int)
    mid = (row[fluid].max() + 1) // 2
    bulk = {c: a[fluid & (row == mid) & (col == c)][0] for c in np.unique(col[fluid])}
    rows = {}
    for r in range(3):
        sel = np.flatnonzero(fluid & (row == r))
        dev = np.array([a[i] - bulk[col[i]] for i in sel])
        rows[f"row {r}"] = {"max_dev_x": float(np.abs(dev[:, 0]).max()), "max_dev_y": float(np.abs(dev[:, 1]).max())}
    return {"bulk_max_abs_a": float(np.abs(a[fluid & (row == mid)]).max()), "rows": rows}


def plot(out: dict, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(12, 4))
    for name, case in out["drop"].items():
        ax[0].semilogy(case["t"], np.maximum(case["ke_phase1"], 1e-12), label=name)
    for name, case in out["slab"].items():
        ax[1].semilogy(case["t"], np.maximum(case["ke_phase1"], 1e-12), label=name)
    ax[0].set_title("90° drop, Δx = 1/20: kinetic energy of the drop")
    ax[1].set_title("90° slab (flat interfaces, wall to lid): phase-1 kinetic energy")
    for a in ax:
        a.set_xlabel("t"); a.set_ylim(1e-8, None); a.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--drop-t-end", type=float, default=8.0)
    parser.add_argument("--slab-t-end", type=float, default=4.0)
    args = parser.parse_args()
    out = {"what": __doc__.split("\n")[0], "machine": machine_info(), "dx": DX, "drop": {}, "slab": {},
           "slab_static": {}}
    for name, kw in SLAB_CASES.items():
        out["slab_static"][name] = res = static_residual(slab(**kw))
        print(f"slab t = 0, {name:5s}: bulk |a| {res['bulk_max_abs_a']:.3g}; " + ", ".join(
            f"{r} dev x {v['max_dev_x']:.3g} y {v['max_dev_y']:.3g}" for r, v in res["rows"].items()), flush=True)
    for name, kw in SLAB_CASES.items():
        out["slab"][name] = res = run(slab(**kw), args.slab_t_end, args.slab_t_end / 2)
        print(f"slab {name:14s} KE late {res['ke_late_mean']:.2e} (max {res['ke_late_max']:.2e}), {res['wall_s']:.0f} s",
              flush=True)
    for name, kw in DROP_CASES.items():
        out["drop"][name] = res = run(sphjax.scenes.sessile_drop(dx=DX, **kw), args.drop_t_end, 5.0 / 8.0 * args.drop_t_end)
        print(f"drop {name:14s} KE late {res['ke_late_mean']:.2e} (max {res['ke_late_max']:.2e}), angle "
              f"{res['angle_late_mean']:.2f}° ± {res['angle_late_std']:.2f}, {res['wall_s']:.0f} s", flush=True)
    write_results(HERE / "results" / "contact_line_currents.json", out)
    plot(out, HERE / "results" / "contact_line_currents.png")


if __name__ == "__main__":
    main()
