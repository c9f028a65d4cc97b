"""Which derivative should `sensitivity` and `calibrate` use by default? (issue 28, part 6)

Parts (each adds its entries to experiments/results/derivative_defaults.json; ``plot`` draws
results/derivative_defaults.png from that file):

  sens       the sessile drop at one Δx and one starting σ¹ʷ, σ²ʷ: equilibrate from the rectangle
             for ``--t-eq`` (a plain run, its angle and kinetic energy recorded), then from that
             state, each with the same measured window (``--window`` time units, angle averaged
             over its last quarter):
               value        the window run without derivatives (the angle, its per-chunk samples:
                            the measured noise of the angle, and the cost every ratio is taken to);
               window       ``sensitivity(method="window")``: forward-mode autodiff through the
                            window (one tangent per wall tension);
               equilibrium  ``sensitivity(method="equilibrium")``: the default stencil (centre and
                            σ ± 0.1, ± 0.2 per wall tension, 9 members in one batch, least-squares
                            slope of the window angles);
             against Young's law dθ/dσ¹ʷ = −dθ/dσ²ʷ = (180/π)/(σ¹² sin θ_Y) °/σ.
             Wall times are split into compilation (summed from jax.monitoring's compile events)
             and run; the ratio to the value run uses the run times.
  tangent    one long window's forward tangent sampled every chunk: dθ/dσ against the time τ
             since the window started, and what ``method="window"`` gives for each window length.
  calibrate  ``calibrate`` on the calibration notebook's case (Δx = 1/15, 2 × 1 channel, from
             σ¹ʷ = σ²ʷ = 1, equilibrated for ``--t-eq``; both fits start from that state) with its
             default slope (the stencil, then secants) against ``method="window",
             slope="sensitivity"`` (a forward-mode slope at every step).

    python experiments/derivative_defaults.py sens --inv-dx 20 --s1w 0 --s2w 0
    python experiments/derivative_defaults.py sens --inv-dx 20 --s1w 1 --s2w 1
    python experiments/derivative_defaults.py sens --inv-dx 30 --s1w 0 --s2w 0
    python experiments/derivative_defaults.py tangent --inv-dx 20 --s1w 0 --s2w 0 --window 12
    python experiments/derivative_defaults.py calibrate --t-eq 10 --targets 120 --steps 8
    python experiments/derivative_defaults.py plot
"""
from __future__ import annotations

import argparse
import json
import math
import pathlib
import time

import jax
import jax.monitoring
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)  # the scenes are float64 (sphjax leaves the choice to the program)

import sphjax  # noqa: E402
from sphjax.derivatives import window as measured_window  # noqa: E402
from sphjax.drop_shape import contact_angle  # noqa: E402
from sphjax.engine import rollout  # noqa: E402

RESULTS = pathlib.Path(__file__).parent / "results"
OUT = RESULTS / "derivative_defaults.json"
NAMES = ("sigma_1w", "sigma_2w")

_COMPILE = [0.0]


def _on_duration(event: str, duration: float, **_):
    if event.startswith("/jax/core/compile/"):
        _COMPILE[0] += duration


jax.monitoring.register_event_duration_secs_listener(_on_duration)


def timed(fn, *args, **kwargs):
    """``(result, {"wall_s", "compile_s", "run_s"})`` of one call."""
    c0, t0 = _COMPILE[0], time.perf_counter()
    out = fn(*args, **kwargs)
    jax.block_until_ready(out)
    wall = time.perf_counter() - t0
    comp = _COMPILE[0] - c0
    return out, {"wall_s": wall, "compile_s": comp, "run_s": wall - comp}


def young_slope(s12: float, s1w: float, s2w: float) -> dict:
    """Young: cos θ = (σ²ʷ − σ¹ʷ)/σ¹², so dθ/dσ¹ʷ = +1/(σ¹² sin θ), dθ/dσ²ʷ = −1/(σ¹² sin θ) (°/σ)."""
    theta = math.acos((s2w - s1w) / s12)
    r = math.degrees(1.0 / (s12 * math.sin(theta)))
    return {"angle": math.degrees(theta), "sigma_1w": r, "sigma_2w": -r}


def load() -> dict:
    return json.loads(OUT.read_text()) if OUT.exists() else {"sens": {}, "calibrate": {}}


def store(section: str, key: str, entry: dict):
    """Merge one entry into the JSON file (re-read first: parts run in separate processes)."""
    data = load()
    data.setdefault(section, {})[key] = entry
    RESULTS.mkdir(exist_ok=True)
    OUT.write_text(json.dumps(data, indent=1))
    print("wrote", OUT, section, key, flush=True)


def noise(samples, average: float) -> dict:
    """Scatter of the per-chunk angle samples over the averaged part of the window: standard
    deviation, and the spread of the mean (std/√n: an underestimate if the samples correlate)."""
    s = np.asarray(samples, float)
    first = min(len(s) - 1, int(math.floor(len(s) * (1.0 - average))))
    tail = s[first:]
    return {"n_samples": int(len(tail)), "std_deg": float(np.std(tail, ddof=1)) if len(tail) > 1 else 0.0,
            "std_of_mean_deg": float(np.std(tail, ddof=1) / math.sqrt(len(tail))) if len(tail) > 1 else 0.0,
            "min_deg": float(tail.min()), "max_deg": float(tail.max())}


# ----------------------------------------------------------------------------- sens


def part_sens(args):
    sc = sphjax.scenes.sessile_drop(dx=1.0 / args.inv_dx, sigma_1w=args.s1w, sigma_2w=args.s2w)
    young = young_slope(float(sc.params.sigma_12), args.s1w, args.s2w)
    key = f"dx{args.inv_dx}_s{args.s1w:g}_{args.s2w:g}{args.tag}"
    entry = {"inv_dx": args.inv_dx, "sigma_1w": args.s1w, "sigma_2w": args.s2w, "n": int(sc.particles.n),
             "dt": float(sc.params.dt), "t_eq": args.t_eq, "window": args.window, "average": args.average,
             "young": young, "contact_line": sc.model.contact_line, "wall_stress": sc.model.wall_stress,
             "wall_average": sc.model.wall_average, "jax": jax.__version__}
    eq, cost = timed(sphjax.simulate, sc, args.t_eq, n_records=40, progress=False)
    h = eq.history
    entry["equilibrate"] = {"cost": cost, "t": np.asarray(h["t"]).tolist(),
                            "angle": np.asarray(h["contact_angle"]).tolist(),
                            "ke_drop": np.asarray(h["kinetic_energy"])[:, 0].tolist()}
    print("equilibrated", cost, "angle", h["contact_angle"][-1], "KE", h["kinetic_energy"][-1], flush=True)
    store("sens", key, entry)
    state0 = eq.state
    t_end = float(state0.time) + args.window

    # value: the window run without derivatives, its per-chunk samples
    plan = measured_window.make_plan(sc, float(state0.time), t_end, args.window, args.average, 0.0, None, "window")
    obs = measured_window.observable_for(contact_angle, sc)
    fns = measured_window.window_fns(sc, NAMES, plan, obs, "window")
    values = jnp.asarray([args.s1w, args.s2w], dtype=sc.params.sigma.dtype)
    (value, _, aux), cost = timed(measured_window.evaluate, fns, "value", values, state0, sc, sc.params)
    samples = np.asarray(aux["observed"])
    entry["value"] = {"angle": float(value), "cost": cost, "steps": plan.n_window, "chunk": plan.chunk,
                      "samples": samples.tolist(), "noise": noise(samples, args.average)}
    print("value", float(value), cost, entry["value"]["noise"], flush=True)
    store("sens", key, entry)
    v_run = cost["run_s"]

    for method in args.methods:
        kw = dict(method=method, window=args.window, average=args.average, state=state0, return_info=True)
        (angle, grads, info), cost = timed(sphjax.sensitivity, sc, t_end, NAMES, **kw)
        m = {"angle": angle, "grads": grads, "cost": cost, "run_over_value": cost["run_s"] / v_run,
             "error": {n: grads[n] / young[n] - 1.0 for n in NAMES}}
        if method == "equilibrium":
            m["members"], m["member_angles"], m["delta"] = info["members"], info["angles"], info["delta"]
            m["member_noise"] = [noise(s, args.average) for s in info["samples"]]
            m["member_samples"] = info["samples"]  # per-chunk angles of each member: how the response settles
            m["fit_residual_deg"] = fit_residuals(info["members"], info["angles"])
        entry[method] = m
        print(method, angle, grads, m["error"], cost, flush=True)
        store("sens", key, entry)


def fit_residuals(members, angles):
    """Per wall tension: rms residual of the stencil's straight line (the angle noise it sees)."""
    rows, y = np.asarray(members), np.asarray(angles)
    out = {}
    for i, n in enumerate(NAMES):
        sel = np.flatnonzero(np.all(np.delete(rows, i, axis=1) == np.delete(rows[0], i), axis=1))
        x = rows[sel, i]
        p = np.polyfit(x, y[sel], 1)
        out[n] = float(np.sqrt(np.mean((np.polyval(p, x) - y[sel]) ** 2)))
    return out


# ----------------------------------------------------------------------------- tangent


def part_tangent(args):
    """The window's forward tangent at every chunk of one long window (``--window``), from the
    same equilibrated state as ``sens``: dθ/dσ(τ) after the tangent starts at zero, and the
    derivative ``method="window"`` would return for each shorter window length w (the mean of
    the tangent samples over the last ``--average`` of [0, w])."""
    sc = sphjax.scenes.sessile_drop(dx=1.0 / args.inv_dx, sigma_1w=args.s1w, sigma_2w=args.s2w)
    young = young_slope(float(sc.params.sigma_12), args.s1w, args.s2w)
    eq, eq_cost = timed(sphjax.simulate, sc, args.t_eq, n_records=10, progress=False)
    state0 = eq.state
    plan = measured_window.make_plan(sc, float(state0.time), float(state0.time) + args.window, args.window,
                                     args.average, 0.0, args.chunk, "window")
    obs = measured_window.observable_for(contact_angle, sc)
    roll = rollout.make_rollout(sc.model, plan.n_window, plan.chunk, observe=obs, checkpoint=True)
    nbrs = rollout.allocate(sc.model, state0.position, 8)

    def samples(values):
        p = sc.params.replace(sigma_1w=values[0], sigma_2w=values[1])
        _, _, aux = roll(jax.lax.stop_gradient(state0), nbrs, sc.particles, p)
        return aux["observed"], (aux["observed"], aux["overflow"])

    values = jnp.asarray([args.s1w, args.s2w], dtype=sc.params.sigma.dtype)
    (jac, (angle, overflow)), cost = timed(jax.jit(jax.jacfwd(samples, has_aux=True)), values)
    if bool(overflow):
        raise RuntimeError("tangent: the neighbour list overflowed; rerun with a larger capacity")
    jac, angle = np.asarray(jac), np.asarray(angle)
    tau = (np.arange(len(angle)) + 1) * plan.chunk * float(sc.params.dt)
    by_window = {}
    for w in args.lengths:
        sel = tau <= w + 1e-9
        n = int(sel.sum())
        first = min(n - 1, int(math.floor(n * (1.0 - args.average))))
        by_window[f"{w:g}"] = {name: float(jac[first:n, i].mean()) for i, name in enumerate(NAMES)}
        by_window[f"{w:g}"]["angle"] = float(angle[first:n].mean())
    store("tangent", f"dx{args.inv_dx}_s{args.s1w:g}_{args.s2w:g}{args.tag}", {
        "inv_dx": args.inv_dx, "sigma_1w": args.s1w, "sigma_2w": args.s2w, "t_eq": args.t_eq, "window": args.window,
        "chunk": plan.chunk, "average": args.average, "young": young, "equilibrate_cost": eq_cost, "cost": cost,
        "tau": tau.tolist(), "angle": angle.tolist(), "d_sigma_1w": jac[:, 0].tolist(),
        "d_sigma_2w": jac[:, 1].tolist(), "by_window": by_window})
    for w, v in by_window.items():
        print(f"window {w}: θ = {v['angle']:.3f}°, dθ/dσ¹ʷ = {v['sigma_1w']:.2f}, dθ/dσ²ʷ = {v['sigma_2w']:.2f} "
              f"(Young ±{young['sigma_1w']:.2f})", flush=True)


# ----------------------------------------------------------------------------- calibrate


def part_calibrate(args):
    sc = sphjax.scenes.sessile_drop(dx=1.0 / 15, sigma_1w=1.0, sigma_2w=1.0)
    options = {"secant": dict(method="equilibrium", slope="secant"),
               "window": dict(method="window", slope="sensitivity")}
    eq, eq_cost = timed(sphjax.simulate, sc, args.t_eq, n_records=10, progress=False)
    for target in args.targets:
        for name in args.slopes:
            fit, cost = timed(sphjax.calibrate, sc, target, wrt="sigma_1w", steps=args.steps, window=args.window,
                              state=eq.state, progress=True, **options[name])
            store("calibrate", f"{target:g}_{name}", {
                "target": target, "options": options[name], "steps": len(fit.history["angle"]) - 1,
                "converged": fit.converged, "angle": fit.angle, "error_deg": fit.angle - target,
                "value": fit.value["sigma_1w"], "young": fit.young["sigma_1w"],
                "value_error": fit.value["sigma_1w"] / fit.young["sigma_1w"] - 1.0, "cost": cost,
                "history": fit.history, "inv_dx": 15, "window": args.window, "t_equilibrate": args.t_eq,
                "equilibrate_cost": eq_cost})


# ----------------------------------------------------------------------------- plot


def part_plot(args):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    data = load()
    cases = data.get("sens", {})
    fig, axes = plt.subplots(2, 2, figsize=(12, 9))
    axes = axes.ravel()
    ax = axes[0]
    labels = []
    for k, (key, e) in enumerate(sorted(cases.items())):
        labels.append(f"1/{e['inv_dx']}, σʷ = {e['sigma_1w']:g}/{e['sigma_2w']:g}, t_eq {e['t_eq']:g}")
        for j, (method, mk) in enumerate((("window", "o"), ("equilibrium", "s"))):
            if method in e:
                err = [100 * e[method]["error"][n] for n in NAMES]
                ax.plot([k - 0.1 + 0.2 * j] * 2, err, mk, color=["C0", "C1"][j], ms=8,
                        label=method if k == 0 else None)
                ax.annotate("1w", (k - 0.1 + 0.2 * j, err[0]), fontsize=7, xytext=(4, 0), textcoords="offset points")
                ax.annotate("2w", (k - 0.1 + 0.2 * j, err[1]), fontsize=7, xytext=(4, 0), textcoords="offset points")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xticks(range(len(labels)), labels, rotation=15, fontsize=8)
    ax.set_ylabel("error against Young's dθ/dσ (%)")
    ax.legend()
    ax.set_title("derivative error")
    ax = axes[1]
    for k, (key, e) in enumerate(sorted(cases.items())):
        for j, method in enumerate(("window", "equilibrium")):
            if method in e:
                ax.bar(k - 0.2 + 0.4 * j, e[method]["run_over_value"], width=0.35, color=["C0", "C1"][j],
                       label=method if k == 0 else None)
    ax.set_xticks(range(len(labels)), labels, rotation=15, fontsize=8)
    ax.set_ylabel("run time / value run (compilation excluded)")
    ax.legend()
    ax.set_title("cost")
    ax = axes[2]
    for key, e in sorted(cases.items()):
        if "value" in e:
            s = np.asarray(e["value"]["samples"])
            t = (np.arange(len(s)) + 1) * e["value"]["chunk"] * e["dt"]
            ax.plot(t, s, lw=0.8, label=f"1/{e['inv_dx']}, σʷ = {e['sigma_1w']:g}/{e['sigma_2w']:g}, t_eq {e['t_eq']:g}")
    ax.set_xlabel("time in the window")
    ax.set_ylabel("angle (°), per-chunk samples")
    ax.legend(fontsize=8)
    ax.set_title("measured noise of the angle")
    ax = axes[3]
    for key, e in sorted(data.get("tangent", {}).items()):
        ax.plot(e["tau"], e["d_sigma_1w"], lw=0.8, label=f"tangent dθ/dσ¹ʷ, 1/{e['inv_dx']}, σʷ = {e['sigma_1w']:g}")
        ax.plot(e["tau"], -np.asarray(e["d_sigma_2w"]), lw=0.8, ls="--", label="tangent −dθ/dσ²ʷ")
        w = [float(x) for x in e["by_window"]]
        ax.plot(w, [v["sigma_1w"] for v in e["by_window"].values()], "o", label='method="window" of window w')
        ax.axhline(e["young"]["sigma_1w"], color="k", lw=0.8, ls=":", label=f"Young ({e['young']['angle']:.0f}°)")
    for key, e in sorted(cases.items()):
        if "member_samples" in e.get("equilibrium", {}):
            ms, rows = np.asarray(e["equilibrium"]["member_samples"]), np.asarray(e["equilibrium"]["members"])
            t = (np.arange(ms.shape[1]) + 1) * e["value"]["chunk"] * e["dt"]
            lo = int(np.flatnonzero((rows[:, 0] - rows[0, 0] < -0.15) & (rows[:, 1] == rows[0, 1]))[0])
            hi = int(np.flatnonzero((rows[:, 0] - rows[0, 0] > 0.15) & (rows[:, 1] == rows[0, 1]))[0])
            line, = ax.plot(t, (ms[hi] - ms[lo]) / (rows[hi, 0] - rows[lo, 0]), lw=0.8,
                            label=f"secant σ¹ʷ ± 0.2 (stencil), σʷ = {e['sigma_1w']:g}/{e['sigma_2w']:g}, "
                                  f"t_eq {e['t_eq']:g}")
            if abs(e["young"]["angle"] - 90.0) > 1.0:
                ax.axhline(e["young"]["sigma_1w"], color=line.get_color(), lw=0.8, ls=":",
                           label=f"Young ({e['young']['angle']:.0f}°)")
    ax.set_xlabel("time τ since the window started")
    ax.set_ylabel("dθ/dσ (°/σ)")
    ax.legend(fontsize=7)
    ax.set_title("the response grows through the window")
    fig.tight_layout()
    path = RESULTS / "derivative_defaults.png"
    fig.savefig(path, dpi=110)
    print("wrote", path)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("part", choices=["sens", "tangent", "calibrate", "plot"])
    ap.add_argument("--inv-dx", type=int, default=20)
    ap.add_argument("--s1w", type=float, default=0.0)
    ap.add_argument("--s2w", type=float, default=0.0)
    ap.add_argument("--t-eq", type=float, default=10.0, help="equilibration time (sens: from the rectangle)")
    ap.add_argument("--window", type=float, default=6.0)
    ap.add_argument("--average", type=float, default=0.25)
    ap.add_argument("--methods", nargs="+", default=["window", "equilibrium"])
    ap.add_argument("--targets", type=float, nargs="+", default=[120.0])
    ap.add_argument("--slopes", nargs="+", default=["secant", "window"], choices=["secant", "window"])
    ap.add_argument("--steps", type=int, default=15)
    ap.add_argument("--chunk", type=int, default=None, help="tangent: steps per sample (default ≈ √steps)")
    ap.add_argument("--lengths", type=float, nargs="+", default=[2, 3, 4, 6, 8, 10, 12],
                    help="tangent: the window lengths to evaluate")
    ap.add_argument("--tag", default="")
    args = ap.parse_args()
    {"sens": part_sens, "tangent": part_tangent, "calibrate": part_calibrate, "plot": part_plot}[args.part](args)


if __name__ == "__main__":
    main()
