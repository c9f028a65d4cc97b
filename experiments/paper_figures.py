"""Reproduce the figures of Adami, Hu & Adams, "Contact line hydrodynamics with SPH".

    python experiments/paper_figures.py fig345 [--dx 20] [--t-end 10]   # 90°: original vs image treatments, KE
    python experiments/paper_figures.py fig6   [--dx 20] [--t-end 8]    # wetting 60° / non-wetting 120°
    python experiments/paper_figures.py fig7   [--dx 10] [--eo 0.001 0.1 1 5 20]   # e/e0 against Eo
    python experiments/paper_figures.py fig7 --merge _dx20_1 _dx20_10 --tag _dx20   # join per-Eo runs

Each writes PNGs and a JSON of the numbers into experiments/results/ (paper_fig*.png/json).
Options choose the resolution (1/dx) and, for fig6/fig7, the wall treatment (default: the
scenes' default, "smooth_image"; fig345 runs all three). Which committed result was made with
which configuration: experiments/README.md.
"""
from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)  # the scenes are float64 (sphjax leaves the choice to the program)

import argparse
import json
import pathlib
import platform
import time

import h5py
import numpy as np
from matplotlib.figure import Figure

import sphjax
from sphjax import io, observables, plotting, shape_fit, theory
from sphjax.model import CONTACT_LINE_TREATMENTS

RESULTS = pathlib.Path(__file__).parent / "results"


def _machine() -> dict:
    return {"machine": platform.platform(), "processor": platform.processor(), "versions": io.versions()}


PAPER_BOX = dict(box_width=3.0, box_height=1.5)  # the committed Fig. 3–6 runs (scene default: 2 × 1)
TAG = ""  # --tag: a suffix of every output file name (runs at other settings keep the committed ones)


def _out(name: str, tag: str | None = None):
    """The results path of ``name`` with the suffix ``tag`` (default: the run's --tag)."""
    stem, _, ext = name.rpartition(".")
    return RESULTS / f"{stem}{TAG if tag is None else tag}.{ext}"


def _save(fig, name):
    RESULTS.mkdir(exist_ok=True)
    fig.savefig(_out(name), dpi=110, bbox_inches="tight")


def _run(scene, t_end, n_records=60, out=None):
    started = time.time()
    result = sphjax.simulate(scene, t_end, n_records=n_records, progress=False, out=out, snapshot_every=1)
    return result, time.time() - started


METHODS = (("original", "original method (Fig. 3)"), ("image", "image phase (Fig. 4)"),
           ("smooth_image", "smooth image colour"))


def fig345(args):
    """Fig. 3/4 snapshots (original method, the paper's image phase, the smooth image colour) and
    Fig. 5 drop kinetic energy, with the free drop of the same area as the symmetric reference
    (`symmetric_reference`, start ``--reference``: "circle", a full circle of twice the area in a
    periodic box, at its equilibrium from t = 0, the committed figure; or "mirror", the paper's,
    the rectangle with its mirror image, which relaxes as the sessile drop does)."""
    dx = 1.0 / args.dx
    out, runs = {"dx": dx, "reference": args.reference, **_machine()}, {}
    for method, _ in METHODS:
        scene = sphjax.scenes.sessile_drop(dx=dx, contact_line=method, **PAPER_BOX)
        runs[method], wall = _run(scene, args.t_end)
        out[method] = {"wall_time_s": wall, "n_particles": scene.particles.n}
    free = sphjax.scenes.symmetric_reference(runs["image"].scene, start=args.reference)
    runs["free"], wall = _run(free, args.t_end)
    out["free"] = {"wall_time_s": wall, "n_particles": free.particles.n}

    fig = Figure(figsize=(16, 4.2))
    for ax, (method, title) in zip(fig.subplots(1, 3), METHODS):
        r = runs[method]
        plotting.plot_particles(r.state, r.scene, ax=ax)
        ax.set_xlim(0.7, 2.3), ax.set_ylim(-0.12, 0.8)
        ax.set_title(f"{title}, t = {float(r.state.time):.1f}")
    _save(fig, "paper_fig3_4_snapshots.png")

    fig = Figure(figsize=(6, 4))
    ax = fig.subplots()
    for key, label in METHODS + (("free", "free drop (symmetric reference)"),):
        h = runs[key].history
        ke = h["kinetic_energy"][:, 0] * (0.5 if key == "free" else 1.0)  # half of the free drop
        ax.semilogy(h["t"][1:], ke[1:], label=label)
        late = h["t"] >= 0.8 * h["t"][-1]
        out[key]["ke_drop_late"] = float(np.mean(ke[late]))
        out[key]["t"], out[key]["ke_drop"] = h["t"].tolist(), ke.tolist()
        out[key]["angle_late"] = float(np.mean(h["contact_angle"][late])) if key != "free" else None
    for key in ("image", "smooth_image"):
        out[f"ke_ratio_original_over_{key}"] = out["original"]["ke_drop_late"] / out[key]["ke_drop_late"]
    ax.set_xlabel("t"), ax.set_ylabel("kinetic energy of the drop"), ax.legend(fontsize=8)
    ax.set_title(f"Fig. 5: θ = 90°, Δx = 1/{args.dx}; late KE ratio {out['ke_ratio_original_over_image']:.0f}× "
                 f"(image), {out['ke_ratio_original_over_smooth_image']:.0f}× (smooth)", fontsize=9)
    _save(fig, "paper_fig5_kinetic_energy.png")
    _out("paper_fig345.json").write_text(json.dumps(out, indent=1))
    print("late drop KE: " + ", ".join(f"{k} {out[k]['ke_drop_late']:.3e}" for k in ("original", "image", "smooth_image", "free"))
          + f"; ratios {out['ke_ratio_original_over_image']:.0f} (image), {out['ke_ratio_original_over_smooth_image']:.0f} (smooth)")


def fig6(args):
    """Fig. 6: wetting (σ¹ʷ = 0.5, σ²ʷ = 1 → 60°) and non-wetting (1, 0.5 → 120°) drops."""
    dx = 1.0 / args.dx
    out = {"dx": dx, "contact_line": args.contact_line, **_machine(), "cases": []}
    fig = Figure(figsize=(12, 4.2))
    for ax, (s1w, s2w) in zip(fig.subplots(1, 2), ((0.5, 1.0), (1.0, 0.5))):
        scene = sphjax.scenes.sessile_drop(dx=dx, sigma_1w=s1w, sigma_2w=s2w, **PAPER_BOX,
                                           contact_line=args.contact_line)
        r, wall = _run(scene, args.t_end)
        late = r.history["t"] >= 0.75 * r.history["t"][-1]
        young = scene.info["young_angle"]
        case = {"sigma_1w": s1w, "sigma_2w": s2w, "young": young, "wall_time_s": wall,
                "angle_fit": float(np.mean(r.history["contact_angle"][late])),
                "angle_simple": float(observables.contact_angle_simple(r.state, scene)),
                "height": float(np.mean(r.history["drop_height"][late])),
                "base": float(np.mean(r.history["base_width"][late])), "theory": scene.info["theory"]}
        out["cases"].append(case)
        plotting.plot_particles(r.state, scene, ax=ax)
        ax.set_xlim(0.4, 2.6), ax.set_ylim(-0.12, 0.9)
        ax.set_title(f"σ¹ʷ={s1w}, σ²ʷ={s2w}: θ = {case['angle_fit']:.1f}° (Young {young:.0f}°)")
        print(f"σ1w={s1w} σ2w={s2w}: fit {case['angle_fit']:.2f}°, simple {case['angle_simple']:.2f}°, Young {young:.1f}°")
    _save(fig, "paper_fig6_wetting.png")
    _out("paper_fig6.json").write_text(json.dumps(out, indent=1))


def _fig7_h5(args, eo):
    return pathlib.Path(args.snapshots) / f"fig7_eo{eo:g}_dx{args.dx}{TAG}.h5"


def _fit_row(state, scene):
    """(t, Young–Laplace angle, rms distance / Δx) of one state."""
    fit = shape_fit.young_laplace_angle(state, scene)
    return float(state.time), fit["angle"], fit["rms_distance"]


def _fitted_angles(h5, scene, every=4):
    """`_fit_row` of every ``every``-th snapshot of ``h5`` and of its last."""
    with h5py.File(h5, "r") as f:
        n = len(f["snapshots"])
    return [_fit_row(io.read_snapshot(h5, index)[0], scene) for index in sorted(set(range(0, n, every)) | {n - 1})]


def _fig7_case(eo, scene, history, state, wall, steps, h5=None):
    """The numbers of one case; the angle fit runs on the snapshots in ``h5`` if given, else on ``state``."""
    t_late = 0.75 * history["t"][-1]
    late = history["t"] >= t_late
    e0 = theory.cap_height_small_eotvos(1.0, 90.0)
    fitted = _fitted_angles(h5, scene) if h5 else [_fit_row(state, scene)]
    late_fit = [a for t, a, _ in fitted if t >= t_late]
    return {"eotvos": eo, "e_over_e0": float(np.mean(history["drop_height"][late])) / e0,
            "angle_fit": float(np.mean(late_fit)),
            "angle_circle": float(np.mean(history["contact_angle"][late])),
            "exact": theory.sessile_drop_height_ratio(eo, 90.0), "wall_time_s": wall,
            "n_particles": scene.particles.n, "steps": steps,
            "history": {"t": [float(t) for t in history["t"]],
                        "e_over_e0": [float(e) / e0 for e in history["drop_height"]],
                        "angle_circle": [float(a) for a in history["contact_angle"]],
                        "t_fit": [t for t, _, _ in fitted], "angle_fit": [a for _, a, _ in fitted],
                        "rms_fit": [r for _, _, r in fitted]}}


def fig7(args):
    """Fig. 7: e/e0 against Eo with the asymptotes (paper eqs. 10, 11) and the exact 2-D solution.

    The contact angle of a flattened drop is measured by the Young–Laplace shape fit
    (`sphjax.shape_fit`; the circle fit of `contact_angle` is kept as "angle_circle" and is
    meaningless once gravity flattens the drop). With --snapshots every case keeps an HDF5 file
    and the fit runs on its snapshots; --from-snapshots re-measures those files without running.
    """
    dx = 1.0 / args.dx
    out = {"dx": dx, "contact_line": args.contact_line, **_machine(), "cases": []}
    if args.replot:
        return plot_fig7(json.loads(_out("paper_fig7.json").read_text()))
    if args.from_snapshots and not args.snapshots:
        raise SystemExit("--from-snapshots needs --snapshots DIR")
    for eo in args.eo:
        h5 = _fig7_h5(args, eo) if args.snapshots else None
        if args.from_snapshots:
            scene = io.scene_from_file(h5)
            meta = io.read_result_meta(h5)
            history, state = io.read_history(h5), None  # the fit reads the snapshots
            wall, steps = meta["stats"].get("wall_time"), meta["stats"].get("steps")
        else:
            scene = sphjax.scenes.spreading_drop(eotvos=eo, dx=dx, contact_line=args.contact_line)
            if h5:
                h5.parent.mkdir(parents=True, exist_ok=True)
            r, wall = _run(scene, args.t_end or scene.info["t_end"], n_records=40, out=h5)
            history, state, steps = r.history, r.state, r.stats["steps"]
        case = _fig7_case(eo, scene, history, state, wall, steps, h5)
        out["cases"].append(case)
        print(f"Eo={eo}: e/e0 = {case['e_over_e0']:.4f} (exact {case['exact']:.4f}), "
              f"θ = {case['angle_fit']:.1f}° (shape fit)", flush=True)
        _out("paper_fig7.json").write_text(json.dumps(out, indent=1))
    plot_fig7(out)


def merge_fig7(tags):
    """Join the cases of the fig7 JSON files written with the ``tags`` (one process per Eo, run
    side by side) into the file of this run's --tag, and draw it. A case of a later tag replaces
    a case of the same Eo from an earlier one (e.g. a longer run); the files must share dx and
    the wall treatment (the committed files written before the treatments were named record the
    former "variant" and "wall_average" switches, and join only each other)."""
    def setup(out):
        legacy = {k: out[k] for k in ("variant", "wall_average") if k in out}
        if "variant" in legacy:
            legacy.setdefault("wall_average", "shepard")  # files from before --wall-average existed
        return {"dx": out["dx"], "contact_line": out["contact_line"], **legacy}
    merged = None
    for tag in tags:
        path = _out("paper_fig7.json", tag)
        part = json.loads(path.read_text())
        if merged is None:
            merged = {**part, "cases": [], "merged_from": []}
        if setup(part) != setup(merged):
            raise SystemExit(f"--merge: {path.name} has {setup(part)}, the first file {setup(merged)}")
        eos = {c["eotvos"] for c in part["cases"]}
        merged["cases"] = [c for c in merged["cases"] if c["eotvos"] not in eos] + part["cases"]
        merged["merged_from"].append(path.name)
    merged["cases"].sort(key=lambda c: c["eotvos"])
    _out("paper_fig7.json").write_text(json.dumps(merged, indent=1))
    plot_fig7(merged)


def plot_fig7(out):
    """Draw Fig. 7 from the numbers in ``out`` (the content of paper_fig7.json): e/e0 against Eo,
    and the late contact angle of the Young–Laplace shape fit (where the cases have one)."""
    eo_line = np.logspace(-3, np.log10(20), 60)
    cases = out["cases"]
    fig = Figure(figsize=(6, 6))
    ax, ax_angle = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
    ax.semilogx(eo_line, [theory.sessile_drop_height_ratio(e, 90.0) for e in eo_line], "k-", label="exact 2-D")
    ax.semilogx(eo_line, np.ones_like(eo_line), "k--", lw=0.8, label="eq. 10 (Eo ≪ 1)")
    ax.semilogx(eo_line, [theory.puddle_height(1.0, 1.0, e, 90.0) / theory.cap_height_small_eotvos(1.0, 90.0)
                          for e in eo_line], "k:", label="eq. 11 (Eo ≫ 1)")
    ax.semilogx([c["eotvos"] for c in cases], [c["e_over_e0"] for c in cases], "o", label="sphjax")
    ax.set_ylim(0, 1.2), ax.set_ylabel("e / e₀"), ax.legend()
    ax.set_title(f"Fig. 7: spreading under gravity, Δx = {out['dx']:.3g}")
    fitted = [c for c in cases if "angle_fit" in c]
    ax_angle.axhline(90.0, color="k", lw=0.8, label="Young (90°)")
    ax_angle.semilogx([c["eotvos"] for c in fitted], [c["angle_fit"] for c in fitted], "o", label="shape fit")
    ax_angle.set_ylim(70, 110), ax_angle.set_ylabel("θ (°)"), ax_angle.set_xlabel("Eo = Δρ g R₀²/σ")
    ax_angle.legend()
    _save(fig, "paper_fig7_spreading.png")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("figure", choices=["fig345", "fig6", "fig7"])
    ap.add_argument("--dx", type=int, default=20, help="1/dx")
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--contact-line", default="smooth_image", choices=CONTACT_LINE_TREATMENTS,
                    help="fig6/fig7: the wall treatment (Model.contact_line)")
    ap.add_argument("--reference", default="circle", choices=["circle", "mirror"],
                    help="fig345: the free drop's start (symmetric_reference; the committed figure: circle)")
    ap.add_argument("--eo", type=float, nargs="+", default=[0.001, 0.1, 1.0, 5.0, 20.0])
    ap.add_argument("--replot", action="store_true", help="fig7: redraw from the saved JSON")
    ap.add_argument("--snapshots", default=None, help="fig7: folder for one HDF5 file per case "
                    "(a snapshot at every record, for re-measuring later)")
    ap.add_argument("--from-snapshots", action="store_true",
                    help="fig7: re-measure the cases from the HDF5 files in --snapshots, without running")
    ap.add_argument("--tag", default="", help="suffix of the output files (e.g. _dx20)")
    ap.add_argument("--merge", nargs="+", metavar="TAG", default=None,
                    help="fig7: join the JSON files of these tags into the one of --tag, and draw it")
    args = ap.parse_args()
    global TAG
    TAG = args.tag
    if args.merge:
        if args.figure != "fig7":
            raise SystemExit("--merge is for fig7 only")
        return merge_fig7(args.merge)
    if args.t_end is None and args.figure != "fig7":
        args.t_end = 10.0 if args.figure == "fig345" else 8.0
    {"fig345": fig345, "fig6": fig6, "fig7": fig7}[args.figure](args)


if __name__ == "__main__":
    main()
