"""The wall's fields from each wall particle's mirror point (contact_line="smooth_image") at 90°.

With Shepard averages every wall particle takes its image colour, its reflected stress and its
pressure from the fluid around itself, each blurred along the wall over the kernel's disc
(experiments/README.md, "What S's kinetic energy at 90° is"). The recommended treatment,
"smooth_image", takes all of them, and the ghost velocity, from the fluid around its mirror point
x_w + 2 d_w n_w (`walls.wall_neighbours`). This script runs the 90° sessile drop (σʷ = 0,
rectangle start, the 2 × 1 channel, t = 16) with it, with the paper's image phase and with the
original method, next to Fig. 5's symmetric reference (cases
``free*``: a free drop of twice the area in a periodic 2 × 2 box, its KE halved). It records the
kinetic energy, the angle, the steps of the contact line (a drop of the base width by more than
Δx/2 between records) and, to locate bursts, at every record the fastest fluid particle
(x, y, phase, speed) and the drop's kinetic energy within 3h of the wall. To tell noise from an
instability it records what the start's symmetry makes zero, so that it can only grow from
round-off: the drop's mean velocity (horizontal, for a sessile drop: the left–right mirror) and,
for the free drop, its interface modes m = 2 and 3 (the square lattice allows m = 4 only), with
their exponential growth rates (`growth_rate`). The 60° and 120° equilibria are
`static_angles.py`.

Each case runs in a process of its own, two at a time; results/mirror_point.json keeps the cases
of earlier invocations (``--cases`` merges). Its "patch_study" is what an earlier version of this
script measured by patching one or two of the three averages at a time
(``git show 898b28b:experiments/mirror_point.py``): all three have to come from the mirror point.

    python experiments/mirror_point.py                          # ~2 hours on 2 cores
    python experiments/mirror_point.py --cases mirror_90 image_90   # some, merged into the JSON
    python experiments/mirror_point.py --cases mirror_90_dx40 original_90_dx40 mirror_chi8_90_dx40   # Δx = 1/40
    python experiments/mirror_point.py --cases free free_dx30 free_dx40 free_chi8_dx40 free_h13_dx40   # free drops
    python experiments/mirror_point.py --case mirror_90         # one case in this process, printed
    python experiments/mirror_point.py --cases mirror_90_dx30 free_dx30 --t-end 40   # stored as <case>_t40
    python experiments/mirror_point.py --plot --t-end 40        # results/mirror_point_long.png, _growth.png
    python experiments/mirror_point.py --cases free free_dx30 free_delta4 --t-end 40   # growth from round-off
    python experiments/mirror_point.py --cases mirror_w29_90_dx30 original_w29_90_dx30 --t-end 40   # 29 columns, not 30
"""
from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)  # the scenes are float64 (sphjax leaves the choice to the program)

import argparse
import json
import pathlib
import time

import numpy as np

from _processes import add_case_arguments, run_cases

HERE = pathlib.Path(__file__).parent
# The committed cases S_*, C_* (wall stress S and C with Shepard averages) and none_* (contact_line "none" with
# wall stress S) were made with the former switches; those configurations are no treatment now. The cases
# here: mirror_* ("smooth_image"), image_* and original_*.
MIRROR = {}
IMAGE = {"contact_line": "image"}
NONE = {"contact_line": "original"}
MIRROR_CHI8 = {"chi_factor": 8.0}  # twice the background pressure: the 1/40 bursts
MIRROR_CHI16 = {"chi_factor": 16.0}  # four times: does the sideways mode still grow?
NONE_CHI16 = dict(NONE, chi_factor=16.0)  # the original method with the same background pressure
WIDE = {"box_width": 3.0, "box_height": 1.5}  # the static-angle box: other seeds for the forbidden modes
TREATMENTS = {"mirror": MIRROR, "image": IMAGE, "original": NONE, "mirror_chi8": MIRROR_CHI8,
              "mirror_chi16": MIRROR_CHI16, "original_chi16": NONE_CHI16, "mirror_chi16_wide": dict(MIRROR_CHI16, **WIDE),
              "original_wide": dict(NONE, **WIDE)}
# name: (1/dx, scene keywords); all: 90°, the 2 × 1 channel (the *_wide: 3 × 1.5), rectangle start, t = 16
CASES = {f"{name}_90" + ("" if inv_dx == 20 else f"_dx{inv_dx}"): (inv_dx, kw)
         for inv_dx in (20, 30, 40) for name, kw in TREATMENTS.items()}
# the symmetric reference of Fig. 5 (`scenes.symmetric_reference`): a free drop of twice the sessile
# drop's area in a periodic 2 × 2 box (its half is the 90° drop with a symmetry plane for a wall); its KE is halved
FREE = {"free": {"scene": "periodic_drop"}, "free_chi8": {"scene": "periodic_drop", "chi_factor": 8.0},
        "free_h13": {"scene": "periodic_drop", "h_factor": 1.3},  # the wider kernel of the Laplace test
        "free_dt05": {"scene": "periodic_drop", "dt_factor": 0.5},  # half the stable time step
        "free_delta4": {"scene": "periodic_drop", "delta": 0.0025},  # twice the sound speed (and half the step)
        "free_chi16": {"scene": "periodic_drop", "chi_factor": 16.0}}
CASES.update({name + ("" if inv_dx == 20 else f"_dx{inv_dx}"): (inv_dx, kw)
              for inv_dx in (20, 30, 40) for name, kw in FREE.items()})
# the 90° drop at Δx = 1/30 with 29 columns (435 particles) instead of the paper's 30: its sideways mode is
# still at round-off at t = 12, yet grows later at the same rate (experiments/README.md, "Not the drop's particle count")
CASES.update({f"{name}_w29_90_dx30": (30, dict(kw, width=29 / 30))
              for name, kw in (("mirror", MIRROR), ("original", NONE), ("mirror_chi16", MIRROR_CHI16))})
T_END = 16.0


def fastest_particle(state, scene):
    """[x, y, phase, |v|] of the fastest fluid particle."""
    import jax.numpy as jnp
    speed = jnp.where(scene.particles.is_wall, -1.0, jnp.linalg.norm(state.velocity, axis=-1))
    i = jnp.argmax(speed)
    return jnp.concatenate([state.position[i], jnp.stack([scene.particles.phase[i].astype(speed.dtype), speed[i]])])


def drop_ke_near_wall(state, scene):
    """Σ ½ m |v|² over the drop's particles (phase 0) within 3h of the bottom wall, y < 3h."""
    import jax.numpy as jnp
    p, h = scene.particles, scene.model.h
    near = (p.phase == 0) & ~p.is_wall & (state.position[:, 1] < 3 * h)
    return jnp.sum(jnp.where(near, 0.5 * p.mass * jnp.sum(state.velocity**2, axis=-1), 0.0))


def drop_velocity(state, scene):
    """The drop's mean velocity (phase 0), ``[d]``: zero by the start's symmetry (the free drop's, all of it;
    the sessile drop's, its component along the wall)."""
    import jax.numpy as jnp
    p = scene.particles
    drop = (p.phase == 0) & ~p.is_wall
    return jnp.sum(jnp.where(drop[:, None], state.velocity, 0.0), axis=0) / jnp.sum(drop)


def interface_modes(state, scene):
    """|<u_r e^{i m θ}>| for m = 2, 3, 4 over the particles within Δx of the free drop's radius:
    the drop's shape modes. The square lattice's fourfold symmetry allows m = 4 only, so m = 2, 3
    start from round-off."""
    import jax.numpy as jnp
    x = state.position - jnp.asarray(scene.info["centre"])
    r = jnp.linalg.norm(x, axis=-1)
    near = (jnp.abs(r - scene.info["radius"]) < scene.model.dx) & ~scene.particles.is_wall
    u_r = jnp.sum(state.velocity * x, axis=-1) / jnp.where(r > 0, r, 1.0)
    theta = jnp.arctan2(x[:, 1], x[:, 0])
    return jnp.stack([jnp.abs(jnp.sum(jnp.where(near, u_r * jnp.exp(1j * m * theta), 0.0))) / jnp.sum(near)
                      for m in (2, 3, 4)])


def growth_rate(t, amplitude, lo: float = 1e-13, hi: float = 1e-8):
    """Exponential growth rate λ (a ∝ e^{λt}) of an amplitude that starts at round-off: the
    least-squares slope of ln a over the records from its first passage above ``lo`` to its first
    above ``hi`` (None if it never passes both)."""
    a = np.asarray(amplitude)
    above_lo, above_hi = np.flatnonzero(a > lo), np.flatnonzero(a > hi)
    if not len(above_lo) or not len(above_hi) or above_hi[0] - above_lo[0] < 3:
        return None
    window = slice(above_lo[0], above_hi[0] + 1)
    return float(np.polyfit(np.asarray(t)[window], np.log(a[window]), 1)[0])


def ke_windows(t, ke, t_end: float) -> dict:
    """The drop KE averaged over the windows every case reports: t ∈ [5, 8], t ≥ 10, the last quarter
    of the run (t ≥ 0.75 t_end) and, for runs past t = 16, t ∈ [12, 16] (the last quarter of the default run)."""
    windows = {"ke_t5_8": float(ke[(t >= 5) & (t <= 8)].mean()), "ke_t_ge_10": float(ke[t >= 10].mean()),
               "ke_last_quarter": float(ke[t >= 0.75 * t_end].mean())}
    return windows if t_end <= T_END else {**windows, "ke_t12_16": float(ke[(t >= 12) & (t <= 16)].mean())}


def run_free_drop(inv_dx: int, t_end: float, reference: str = "circle", **kw) -> dict:
    """The free-drop reference at Δx = 1/inv_dx: drop KE (halved) and the fastest particle;
    ``reference`` is `symmetric_reference`'s start ("circle" or "mirror", the mirrored rectangle)."""
    import sphjax
    scene = sphjax.scenes.symmetric_reference(sphjax.scenes.sessile_drop(dx=1 / inv_dx, **kw), start=reference)
    started = time.time()
    result = sphjax.simulate(scene, t_end, n_records=int(20 * t_end), progress=False,
                             observables={"fastest": fastest_particle, "drop_velocity": drop_velocity,
                                          "interface_modes": interface_modes})
    h = {k: np.asarray(v) for k, v in result.history.items()}
    t, ke = h["t"], 0.5 * h["kinetic_energy"][:, 0]
    speed = np.linalg.norm(h["drop_velocity"], axis=-1)
    rates = {"drop_velocity": growth_rate(t, speed), "mode_2": growth_rate(t, h["interface_modes"][:, 0]),
             "mode_3": growth_rate(t, h["interface_modes"][:, 1])}
    return {"inv_dx": inv_dx, "scene": scene.info["name"], "reference": reference, "growth_rates": rates,
            "scene_keywords": {"radius": scene.info["radius"], "box": 2.0, **kw},
            "t_end": t_end, "wall_s": time.time() - started, "base_steps": [], **ke_windows(t, ke, t_end),
            "angle_last_quarter": None,
            "angle_last_quarter_std": None, "t": t.tolist(), "ke": ke.tolist(),
            "ke_ambient": (0.5 * h["kinetic_energy"][:, 1]).tolist(), "fastest_xy_phase_speed": h["fastest"].tolist(),
            "drop_velocity": h["drop_velocity"].tolist(), "interface_modes_m234": h["interface_modes"].tolist(),
            "centre": list(scene.info["centre"])}


def run_case(name: str, t_end: float = T_END) -> dict:
    inv_dx, kw = CASES[name]
    if kw.get("scene") == "periodic_drop":
        return run_free_drop(inv_dx, t_end, **{k: v for k, v in kw.items() if k != "scene"})
    return run_sessile_drop(inv_dx, t_end, **kw)


def run_sessile_drop(inv_dx: int, t_end: float, **kw) -> dict:
    """The sessile drop at Δx = 1/inv_dx with `sessile_drop` keywords ``kw``: its KE, angle, base
    width and, to locate bursts, the fastest particle, the KE near the wall and the mean velocity."""
    import sphjax
    scene = sphjax.scenes.sessile_drop(dx=1 / inv_dx, **kw)
    started = time.time()
    result = sphjax.simulate(scene, t_end, n_records=int(20 * t_end), progress=False,
                             observables={"fastest": fastest_particle, "ke_drop_near_wall": drop_ke_near_wall,
                                          "drop_velocity": drop_velocity})
    h = {k: np.asarray(v) for k, v in result.history.items()}
    t, ke, a, b = h["t"], h["kinetic_energy"][:, 0], h["contact_angle"], h["base_width"]
    steps = np.flatnonzero(np.diff(b) < -0.5 * scene.model.dx)
    last = t >= 0.75 * t_end
    return {"inv_dx": inv_dx, "scene_keywords": kw, "young_angle": scene.info["young_angle"], "t_end": t_end,
            "wall_s": time.time() - started, "base_steps": [float(t[i + 1]) for i in steps],
            **ke_windows(t, ke, t_end), "angle_last_quarter": float(a[last].mean()),
            "angle_last_quarter_std": float(a[last].std()),
            "t": t.tolist(), "ke": ke.tolist(), "contact_angle": a.tolist(), "base_width": b.tolist(),
            "ke_ambient": h["kinetic_energy"][:, 1].tolist(), "ke_drop_near_wall": h["ke_drop_near_wall"].tolist(),
            "fastest_xy_phase_speed": h["fastest"].tolist(), "drop_velocity": h["drop_velocity"].tolist(),
            "growth_rate_drop_velocity_x": growth_rate(t, np.abs(h["drop_velocity"][:, 0])),
            "centre_x": scene.info["centre_x"]}


def plot_long_runs(cases: dict, t_end: float):
    """results/mirror_point_long.png: the drop KE (top) and the base width (bottom) of the runs to
    ``t_end``, one column per resolution, with the window means of the whole run in the legend."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    suffix = f"_t{t_end:g}"
    runs = {name[:-len(suffix)]: c for name, c in cases.items() if name.endswith(suffix)}
    resolutions = sorted({c["inv_dx"] for c in runs.values()})
    fig, axes = plt.subplots(2, len(resolutions), figsize=(5 * len(resolutions), 6), sharex=True, squeeze=False,
                             gridspec_kw={"height_ratios": (2, 1)})
    styles = {"none": ("tab:red", "-"), "mirror": ("tab:green", "-"), "free": ("k", "-"), "free_chi8": ("0.5", "--"),
              "free_h13": ("0.5", ":"), "free_dt05": ("tab:blue", "-."), "mirror_chi8": ("tab:purple", "--"),
              "mirror_chi16": ("tab:orange", "-"), "none_chi16": ("tab:brown", "--"), "free_chi16": ("0.3", "-."),
              "free_delta4": ("tab:cyan", "-"), "mirror_chi16_wide": ("tab:orange", ":"), "none_wide": ("tab:red", ":")}
    styles.update({f"{k}_w29": (styles[k][0], (0, (6, 2, 1, 2))) for k in ("mirror", "none", "mirror_chi16")})
    styles.update({k.replace("none", "original"): v for k, v in styles.items() if k.startswith("none")})
    for col, inv in enumerate(resolutions):
        for name, c in sorted(runs.items()):
            if c["inv_dx"] != inv:
                continue
            kind = name.replace("_90", "").replace(f"_dx{inv}", "")
            colour, line = styles.get(kind, (None, "-"))
            t, ke = np.asarray(c["t"]), np.asarray(c["ke"])
            label = f"{kind}: last quarter {c['ke_last_quarter']:.1e}, t∈[12,16] {c['ke_t12_16']:.1e}"
            axes[0, col].semilogy(t[1:], ke[1:], color=colour, ls=line, lw=0.8, label=label)
            if c.get("base_width"):
                axes[1, col].plot(t, c["base_width"], color=colour, ls=line, lw=0.8)
        axes[0, col].set_title(f"90°, Δx = 1/{inv}", fontsize=9)
        axes[0, col].legend(fontsize=7)
        axes[1, col].set_xlabel("t")
        axes[1, col].set_visible(any(c["inv_dx"] == inv and c.get("base_width") for c in runs.values()))
    axes[0, 0].set_ylabel("drop kinetic energy")
    axes[1, 0].set_ylabel("base width")
    fig.suptitle("2 × 1 channel, 30 columns unless named (*_wide: 3 × 1.5, *_w29: 29 columns); free drop: KE halved",
                 fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.96))
    fig.savefig(HERE / "results" / "mirror_point_long.png", dpi=110)


def plot_growth(cases: dict, t_end: float):
    """results/mirror_point_growth.png: what the start's symmetry makes zero, on a log axis, for
    the runs to ``t_end`` that recorded it: the free drops' |mean velocity| and interface modes
    m = 2 (left) and the sessile drops' horizontal mean velocity (right), each with the drop's rms
    speed (2 KE/A)^½ (A = 0.5: the sessile drop, half the free one; its KE is halved)."""
    area = 0.5
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    suffix = f"_t{t_end:g}"
    runs = {name[:-len(suffix)]: c for name, c in sorted(cases.items())
            if name.endswith(suffix) and c.get("drop_velocity")}
    if not runs:
        return
    fig, (free, sessile) = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    for name, c in runs.items():
        t, u = np.asarray(c["t"]), np.asarray(c["drop_velocity"])
        if c.get("scene") == "periodic_drop":
            line, = free.semilogy(t, np.linalg.norm(u, axis=-1), lw=0.9,
                                  label=f"{name}: |mean velocity|, λ = {c['growth_rates']['drop_velocity'] or float('nan'):.2f}")
            modes = np.asarray(c["interface_modes_m234"])
            free.semilogy(t, modes[:, 0], color=line.get_color(), ls="--", lw=0.7,
                          label=f"{name}: mode 2, λ = {c['growth_rates']['mode_2'] or float('nan'):.2f}")
            free.semilogy(t, np.sqrt(2 * np.asarray(c["ke"]) / area), color=line.get_color(), ls=":", lw=0.7,
                          label=f"{name}: rms speed (2 KE/A)^½")
        else:
            line, = sessile.semilogy(t, np.abs(u[:, 0]), lw=0.9,
                                     label=f"{name}: |mean u_x|, λ = {c['growth_rate_drop_velocity_x'] or float('nan'):.2f}")
            sessile.semilogy(t, np.sqrt(2 * np.asarray(c["ke"]) / area), color=line.get_color(), ls=":", lw=0.7,
                             label=f"{name}: rms speed (2 KE/A)^½")
    free.set_title("free drop (no wall): zero by the lattice's symmetry", fontsize=9)
    sessile.set_title("90° sessile drop: zero by the left–right mirror", fontsize=9)
    for ax in (free, sessile):
        ax.set_xlabel("t")
        ax.legend(fontsize=6)
    free.set_ylabel("velocity")
    fig.tight_layout()
    fig.savefig(HERE / "results" / "mirror_point_growth.png", dpi=110)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_case_arguments(parser, CASES)
    parser.add_argument("--t-end", type=float, default=T_END,
                        help=f"end time (default {T_END:g}); other end times are stored as <case>_t<t-end>")
    parser.add_argument("--plot", action="store_true",
                        help="only draw results/mirror_point_long.png and _growth.png from the JSON's runs to --t-end")
    args = parser.parse_args()
    if args.plot:
        cases = json.loads((HERE / "results" / "mirror_point.json").read_text())["cases"]
        plot_long_runs(cases, args.t_end)
        plot_growth(cases, args.t_end)
        return
    if args.case:
        print(json.dumps(run_case(args.case, args.t_end)))
        return
    from _machine import machine_info, write_results
    path = HERE / "results" / "mirror_point.json"
    machine, done = machine_info(), {}
    suffix = "" if args.t_end == T_END else f"_t{args.t_end:g}"  # a run to another end is stored apart
    for name, case in run_cases(__file__, sorted(args.cases, key=lambda n: -CASES[n][0]), args.jobs,
                                ("--t-end", str(args.t_end))):
        name += suffix
        done[name] = dict(case, machine=machine)
        angle = ("" if case["angle_last_quarter"] is None else
                 f", angle {case['angle_last_quarter']:.2f}° ± {case['angle_last_quarter_std']:.2f}")
        print(f"{name:22s} steps {len(case['base_steps'])}, KE t∈[5,8] {case['ke_t5_8']:.1e}, t≥10 "
              f"{case['ke_t_ge_10']:.1e}, last quarter {case['ke_last_quarter']:.1e}{angle}, {case['wall_s']:.0f} s",
              flush=True)
    old = json.loads(path.read_text()) if path.exists() else {}  # read late: another invocation may have written
    out = {"what": __doc__.split("\n")[0], "cases": {**old.get("cases", {}), **done},
           "patch_study": old.get("patch_study", {})}
    write_results(path, out)


if __name__ == "__main__":
    main()
