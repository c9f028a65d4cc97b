"""Gradients of the sessile drop's contact angle with respect to the wall tensions.

Parts (each writes experiments/results/gradient_<part>.json, plots gradient_<part>.png):

  raw     raw forward-mode derivative d(angle(t))/dσ¹ʷ through the whole run from the
          rectangle, against central finite differences of the same run (steps 1e-5, 1e-2, 0.1),
          as a function of the rollout length t (one tangent run samples every chunk).
  window  the window method: equilibrate (no derivative), then a measured window whose tangent
          starts at zero; d(angle)/dσ over the window time (undamped and damped), the window
          average, central finite differences of the same procedure, and Young's law.
  cost    forward vs reverse mode: wall time of value / jacfwd / jacrev over K steps, and the
          compiled memory (XLA's memory analysis) of jacrev through K = 1e4 steps with the
          checkpointed chunks, at a given resolution.
  schemes where reverse mode's time goes: value vs jax.grad over K steps with (a) every step
          checkpointed, all step carries kept (no chunk replay; memory K carries), (b) two levels,
          chunks and steps (the rollout's scheme; one extra replay), (c) chunks only (the
          chunk's step residuals kept), all in one run on the same machine.

    python experiments/gradient_study.py raw --inv-dx 15 --t-end 10
    python experiments/gradient_study.py window --inv-dx 15 --t-eq 6 --window 4
    python experiments/gradient_study.py cost --inv-dx 30 --steps 10000
    taskset -c 0 python experiments/gradient_study.py schemes --inv-dx 30 --time-steps 100 --chunk 10
"""
from __future__ import annotations

import jax

jax.config.update("jax_enable_x64", True)  # the scenes are float64 (sphjax leaves the choice to the program)

import argparse
import json
import math
import pathlib
import platform
import resource
import time

import jax.numpy as jnp
import numpy as np

import sphjax
from sphjax.derivatives import window as measured_window
from sphjax.engine import rollout
from sphjax.drop_shape import contact_angle
from sphjax.model import CONTACT_LINE_TREATMENTS
from sphjax.integrate import initial_state

from gradient_study_plot import plot_equilibrium, plot_raw, plot_window

RESULTS = pathlib.Path(__file__).parent / "results"


def machine() -> str:
    return f"{platform.processor() or platform.machine()}, {platform.system()}, {jax.device_count()} {jax.default_backend()} device(s), jax {jax.__version__}"


def scene_for(args, **kw):
    box = dict(box_width=2.0, box_height=1.0) if args.inv_dx <= 20 else dict(box_width=3.0, box_height=1.5)
    return sphjax.scenes.sessile_drop(dx=1.0 / args.inv_dx, sigma_1w=args.s1w, sigma_2w=args.s2w,
                                      contact_line=args.contact_line, **box, **kw)


def young_rate(s12, s1w, s2w):
    """Young: dθ/dσ¹ʷ = 1/(σ¹² sin θ) rad per unit σ, in degrees; dθ/dσ²ʷ the opposite."""
    theta = math.acos((s2w - s1w) / s12)
    return math.degrees(1.0 / (s12 * math.sin(theta)))


TAG = ""


def central_difference_sigma_1w(value, sig, eps):
    """(value(σ¹ʷ + ε) − value(σ¹ʷ − ε)) / 2ε of a jitted ``value([σ¹ʷ, σ²ʷ])``, as a list."""
    up, down = value(sig + jnp.array([eps, 0.0])), value(sig - jnp.array([eps, 0.0]))
    return np.asarray((up - down) / (2 * eps)).tolist()


def save(name, data):
    RESULTS.mkdir(exist_ok=True)
    path = RESULTS / f"gradient_{name}{TAG}.json"
    path.write_text(json.dumps(data, indent=1))
    print("wrote", path, flush=True)


# ----------------------------------------------------------------------------- raw


def part_raw(args):
    sc = scene_for(args)
    dt = float(sc.params.dt)
    K = int(round(args.t_end / dt))
    C = args.chunk
    K = (K // C) * C
    obs = lambda st: contact_angle(st, sc)  # noqa: E731
    roll = rollout.make_rollout(sc.model, K, chunk=C, observe=obs, checkpoint=False)
    nb = rollout.allocate(sc.model, sc.state.position, extra_capacity=8)

    def f(sig):
        p = sc.params.replace(sigma_1w=sig[0], sigma_2w=sig[1])
        st0 = initial_state(sc.state, nb, sc.particles, p, sc.model)
        st, _, aux = roll(st0, nb, sc.particles, p)
        return aux["observed"], (aux["t"], aux["overflow"])

    sig = jnp.array([args.s1w, args.s2w])
    started = time.time()
    J, (tt, ov) = jax.jit(lambda s: (jax.jacfwd(lambda q: f(q)[0])(s), f(s)[1]))(sig)
    J = np.asarray(J)
    t_jac = time.time() - started
    value = jax.jit(lambda s: f(s)[0])
    ang = np.asarray(value(sig))
    data = {"machine": machine(), "scene": {"inv_dx": args.inv_dx, "sigma_1w": args.s1w, "sigma_2w": args.s2w,
                                             "contact_line": args.contact_line, "n": sc.particles.n, "dt": dt},
            "young_deg_per_sigma": young_rate(1.0, args.s1w, args.s2w), "steps": K, "chunk": C,
            "overflow": bool(ov), "jacfwd_wall_s": t_jac, "t": np.asarray(tt).tolist(), "angle": ang.tolist(),
            "d_sigma_1w": J[:, 0].tolist(), "d_sigma_2w": J[:, 1].tolist(), "fd_sigma_1w": {}}
    save("raw", data)
    for eps in args.fd_steps:
        data["fd_sigma_1w"][str(eps)] = central_difference_sigma_1w(value, sig, eps)
        save("raw", data)
    plot_raw(data, RESULTS / f"gradient_raw{TAG}.png")


# ----------------------------------------------------------------------------- window


def part_window(args):
    sc = scene_for(args)
    dt = float(sc.params.dt)
    C = args.chunk
    n_eq = int(round(args.t_eq / dt))
    n_w = (int(round(args.window / dt)) // C) * C
    started = time.time()
    st_eq, _, _ = rollout.run(sc, n_eq, chunk=500)
    t_eq_wall = time.time() - started
    obs = lambda st: contact_angle(st, sc)  # noqa: E731
    sig = jnp.array([args.s1w, args.s2w])
    data = {"machine": machine(), "scene": {"inv_dx": args.inv_dx, "sigma_1w": args.s1w, "sigma_2w": args.s2w,
                                             "contact_line": args.contact_line, "n": sc.particles.n, "dt": dt},
            "young_deg_per_sigma": young_rate(1.0, args.s1w, args.s2w), "t_eq": args.t_eq,
            "window_steps": n_w, "chunk": C, "equilibrate_wall_s": t_eq_wall,
            "ke_drop_at_window_start": float(sphjax.observables.kinetic_energy(st_eq, sc.particles, sc.model)[0]),
            "runs": {}}
    for damping in args.dampings:
        roll = rollout.make_rollout(sc.model, n_w, chunk=C, damping=damping, observe=obs, checkpoint=True)
        nb = rollout.allocate(sc.model, st_eq.position, extra_capacity=8)

        def f(s, roll=roll, nb=nb):
            p = sc.params.replace(sigma_1w=s[0], sigma_2w=s[1])
            _, _, aux = roll(st_eq, nb, sc.particles, p)
            return aux["observed"], (aux["t"], aux["overflow"])

        started = time.time()
        J, (tt, ov) = jax.jit(lambda s, f=f: (jax.jacfwd(lambda q: f(q)[0])(s), f(s)[1]))(sig)
        J = np.asarray(J)
        run = {"jacfwd_wall_s": time.time() - started, "overflow": bool(ov), "t": (np.asarray(tt) - args.t_eq).tolist(),
               "d_sigma_1w": J[:, 0].tolist(), "d_sigma_2w": J[:, 1].tolist(), "fd_sigma_1w": {}}
        value = jax.jit(lambda s, f=f: f(s)[0])
        run["angle"] = np.asarray(value(sig)).tolist()
        data["runs"][str(damping)] = run
        save("window", data)
        for eps in args.fd_steps:
            run["fd_sigma_1w"][str(eps)] = central_difference_sigma_1w(value, sig, eps)
            save("window", data)
    plot_window(data, RESULTS / f"gradient_window{TAG}.png")


# ----------------------------------------------------------------------------- equilibrium


def part_equilibrium(args):
    """One batch from the equilibrated state: σ¹ʷ = σ + {±0.05, ±0.1, ±0.2}, σ²ʷ = σ ± 0.1 and the
    centre, run for ``window``; the angle sampled every chunk. Post hoc: the central difference
    of the window-averaged angle for each δ and each (window length, averaged fraction)."""
    sc = scene_for(args)
    dt = float(sc.params.dt)
    C = args.chunk
    n_eq = int(round(args.t_eq / dt))
    n_w = (int(round(args.window / dt)) // C) * C
    started = time.time()
    st_eq, _, _ = rollout.run(sc, n_eq, chunk=500)
    t_eq_wall = time.time() - started
    offsets = [(0, 0.0)] + [(0, s * d) for d in args.deltas for s in (-1, 1)] + [(1, -0.1), (1, 0.1)]
    B = len(offsets)
    s1 = np.array([args.s1w + (o if i == 0 else 0.0) for i, o in offsets])
    s2 = np.array([args.s2w + (o if i == 1 else 0.0) for i, o in offsets])
    pb = jax.tree.map(lambda a: jnp.broadcast_to(a, (B,) + a.shape), sc.params).replace(
        sigma_1w=jnp.asarray(s1), sigma_2w=jnp.asarray(s2))
    obs = measured_window.observable_for(contact_angle, sc)
    fn = measured_window.batched_window_fn(sc.model, n_w, C, float(args.dampings[0]), obs)
    nb = rollout.allocate(sc.model, st_eq.position, extra_capacity=8)
    bcast = lambda t: jax.tree.map(lambda a: jnp.broadcast_to(a, (B,) + jnp.shape(a)), t)  # noqa: E731
    started = time.time()
    final, nbo, aux = fn(bcast(st_eq), bcast(nb), sc.particles, pb)
    samples = np.asarray(aux["observed"]).T  # [B, n_chunks]
    data = {"machine": machine(), "scene": {"inv_dx": args.inv_dx, "sigma_1w": args.s1w, "sigma_2w": args.s2w,
                                             "contact_line": args.contact_line, "n": sc.particles.n, "dt": dt},
            "young_deg_per_sigma": young_rate(1.0, args.s1w, args.s2w), "t_eq": args.t_eq,
            "equilibrate_wall_s": t_eq_wall, "batch_wall_s": time.time() - started, "damping": args.dampings[0],
            "overflow": bool(np.any(np.asarray(nbo.did_buffer_overflow))),
            "ke_drop_at_window_start": float(sphjax.observables.kinetic_energy(st_eq, sc.particles, sc.model)[0]),
            "window_steps": n_w, "chunk": C, "t": ((np.arange(samples.shape[1]) + 1) * C * dt).tolist(),
            "members": [{"sigma_1w": float(a), "sigma_2w": float(b), "angle": samples[k].tolist()}
                        for k, (a, b) in enumerate(zip(s1, s2))], "central_differences": []}
    t = np.asarray(data["t"])
    for w in sorted({args.window, *[x for x in (2.0, 3.0, 4.0, 5.0, 6.0) if x <= args.window + 1e-9]}):
        for frac in (0.25, 0.5):
            sel = (t <= w + 1e-9) & (t > w * (1 - frac) + 1e-9)
            mean = samples[:, sel].mean(axis=1)
            for d in args.deltas:
                i_m, i_p = offsets.index((0, -d)), offsets.index((0, d))
                entry = {"window": w, "average": frac, "delta": d, "angle": float(mean[0]),
                         "d_sigma_1w": float((mean[i_p] - mean[i_m]) / (2 * d))}
                if d == 0.1:
                    entry["d_sigma_2w"] = float((mean[offsets.index((1, 0.1))] - mean[offsets.index((1, -0.1))]) / 0.2)
                data["central_differences"].append(entry)
    save("equilibrium", data)
    plot_equilibrium(data, RESULTS / f"gradient_equilibrium{TAG}.png")
    for e in data["central_differences"]:
        print(e, flush=True)


# ----------------------------------------------------------------------------- calibrate


def part_calibrate(args):
    """Equilibrate, measure the equilibrium sensitivity (default method), then calibrate σ¹ʷ to
    each target from that state (warm starts)."""
    sc = scene_for(args)
    started = time.time()
    eq = sphjax.simulate(sc, args.t_eq, n_records=10, progress=False)
    angle, grads, state, info = sphjax.sensitivity(sc, float(eq.state.time) + args.window, window=args.window,
                                                 state=eq.state, return_state=True, return_info=True)
    data = {"machine": machine(), "scene": {"inv_dx": args.inv_dx, "sigma_1w": args.s1w, "sigma_2w": args.s2w,
                                             "contact_line": args.contact_line, "n": sc.particles.n, "dt": float(sc.params.dt)},
            "window": args.window, "sensitivity": {"angle": angle, "grads": grads, "info": info,
                                                   "young": young_rate(1.0, args.s1w, args.s2w),
                                                   "wall_s": time.time() - started}, "fits": {}}
    save("calibration", data)
    print("sensitivity", angle, grads, flush=True)
    for target in args.targets:
        started = time.time()
        fit = sphjax.calibrate(sc, target, wrt="sigma_1w", steps=15, window=args.window, state=state,
                             initial_slope=grads["sigma_1w"], progress=True)
        data["fits"][str(target)] = {"value": fit.value, "angle": fit.angle, "converged": fit.converged,
                                     "young": fit.young, "history": fit.history, "wall_s": time.time() - started,
                                     "steps": len(fit.history["angle"]) - 1}
        save("calibration", data)


# ----------------------------------------------------------------------------- cost


def _start(sc):
    """The scene's initial state with its accelerations, and a neighbour list with room to spare."""
    nb0 = rollout.allocate(sc.model, sc.state.position)
    st0 = initial_state(sc.state, nb0, sc.particles, sc.params, sc.model)
    return st0, rollout.allocate(sc.model, st0.position, extra_capacity=8)


def _best_wall_s(fn, fn_args, repeats: int) -> float:
    """Fastest of ``repeats`` timed calls of ``fn(*fn_args)`` after one warm-up (compile) call."""
    jax.block_until_ready(fn(*fn_args))
    best = math.inf
    for _ in range(repeats):
        started = time.time()
        jax.block_until_ready(fn(*fn_args))
        best = min(best, time.time() - started)
    return best


def part_cost(args):
    sc = scene_for(args)
    obs = lambda st: contact_angle(st, sc)  # noqa: E731
    st0, nb = _start(sc)
    sig = jnp.array([args.s1w, args.s2w])
    data = {"machine": machine(), "scene": {"inv_dx": args.inv_dx, "n": sc.particles.n, "dt": float(sc.params.dt),
                                             "contact_line": args.contact_line}, "memory": {}, "time": {}}

    def fns(K, checkpoint=True):
        roll = rollout.make_rollout(sc.model, K, observe=obs, checkpoint=checkpoint)

        def f(s, st0, nb):  # state and list are arguments (as constants XLA would fold them)
            p = sc.params.replace(sigma_1w=s[0], sigma_2w=s[1])
            _, _, aux = roll(st0, nb, sc.particles, p)
            return aux["observed"][-1]

        return {"value": jax.jit(f), "forward": jax.jit(jax.jacfwd(f)), "reverse": jax.jit(jax.jacrev(f))}

    # compiled memory at K = args.memory_steps (no run needed)
    for K in args.memory_steps:
        variants = dict(fns(K))
        variants["reverse_no_checkpoint"] = fns(K, checkpoint=False)["reverse"]
        for kind, fn in variants.items():
            started = time.time()
            compiled = fn.lower(sig, st0, nb).compile()
            m = compiled.memory_analysis()
            entry = {k: int(getattr(m, k)) for k in ("temp_size_in_bytes", "argument_size_in_bytes",
                                                      "output_size_in_bytes", "generated_code_size_in_bytes")
                     if m is not None and hasattr(m, k)}
            entry["compile_s"] = time.time() - started
            data["memory"][f"{kind}_K{K}"] = entry
            print(kind, K, entry, flush=True)
            save("cost", data)
    # measured times at K = args.time_steps
    K = args.time_steps
    for kind, fn in fns(K).items():
        best = _best_wall_s(fn, (sig, st0, nb), args.repeats)
        data["time"][kind] = {"steps": K, "best_wall_s": best,
                              "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}
        print(kind, data["time"][kind], flush=True)
        save("cost", data)
    v = data["time"]["value"]["best_wall_s"]
    data["ratios"] = {"forward_over_value": data["time"]["forward"]["best_wall_s"] / v,
                      "forward_over_value_per_parameter": data["time"]["forward"]["best_wall_s"] / v / 2,
                      "reverse_over_value": data["time"]["reverse"]["best_wall_s"] / v}
    save("cost", data)


def part_schemes(args):
    """Reverse-mode cost of three checkpointing schemes against the value run (see the module
    docstring); the objective is a smooth function of the final state."""
    sc = scene_for(args)
    st0, nb = _start(sc)
    step = rollout.make_step(sc.model)
    K, C = args.time_steps, args.chunk

    def objective(scheme):
        def f(s, st0, nb):
            p = sc.params.replace(sigma_1w=s[0], sigma_2w=s[1])
            one = lambda c, _: (step(c[0], c[1], sc.particles, p), None)  # noqa: E731
            if scheme in ("steps", "two_level"):
                one = jax.checkpoint(one)

            def chunk(c, _):
                return jax.lax.scan(one, c, None, length=C)[0], None
            if scheme in ("two_level", "chunks"):
                chunk = jax.checkpoint(chunk)
            (st, _), _ = jax.lax.scan(chunk, (st0, nb), None, length=K // C)
            return jnp.sum(st.position[:, 0] * st.velocity[:, 1])
        return f

    def best_ms_per_step(fn):
        return 1e3 * _best_wall_s(fn, (sig, st0, nb), args.repeats) / K

    sig = jnp.array([args.s1w, args.s2w])
    data = {"machine": machine(), "scene": {"inv_dx": args.inv_dx, "n": sc.particles.n}, "steps": K, "chunk": C,
            "ms_per_step": {"value": best_ms_per_step(jax.jit(objective("none")))}}
    for scheme in ("steps", "two_level", "chunks"):
        data["ms_per_step"][scheme] = best_ms_per_step(jax.jit(jax.grad(objective(scheme))))
        print(scheme, data["ms_per_step"][scheme], flush=True)
    data["ratio_to_value"] = {k: v / data["ms_per_step"]["value"] for k, v in data["ms_per_step"].items()}
    save("schemes", data)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("part", choices=["raw", "window", "equilibrium", "calibrate", "cost", "schemes", "plot"])
    ap.add_argument("--inv-dx", type=int, default=15)
    ap.add_argument("--s1w", type=float, default=0.5)
    ap.add_argument("--s2w", type=float, default=0.5)
    ap.add_argument("--contact-line", default="smooth_image", choices=CONTACT_LINE_TREATMENTS,
                    help="the wall treatment (the committed results: wall stress S with Shepard averages)")
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--t-eq", type=float, default=6.0)
    ap.add_argument("--window", type=float, default=4.0)
    ap.add_argument("--chunk", type=int, default=100)
    ap.add_argument("--dampings", type=float, nargs="+", default=[0.0, 3.0])
    ap.add_argument("--fd-steps", type=float, nargs="+", default=[1e-3, 0.05])
    ap.add_argument("--targets", type=float, nargs="+", default=[60.0, 120.0])
    ap.add_argument("--deltas", type=float, nargs="+", default=[0.05, 0.1, 0.2])
    ap.add_argument("--memory-steps", type=int, nargs="*", default=[10000], help="none: skip the compiled-memory part")
    ap.add_argument("--time-steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--tag", default="", help="suffix of the output files (e.g. _E)")
    args = ap.parse_args()
    global TAG
    TAG = args.tag
    if args.part == "plot":
        for name, fn in (("raw", plot_raw), ("window", plot_window), ("equilibrium", plot_equilibrium)):
            path = RESULTS / f"gradient_{name}{TAG}.json"
            if path.exists():
                fn(json.loads(path.read_text()), path.with_suffix(".png"))
        return
    {"raw": part_raw, "window": part_window, "equilibrium": part_equilibrium, "calibrate": part_calibrate,
     "cost": part_cost, "schemes": part_schemes}[args.part](args)


if __name__ == "__main__":
    main()
