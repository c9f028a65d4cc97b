"""The ``sphjax`` command.

    sphjax scenes                                   list the scenes and their parameters
    sphjax run periodic-drop --set dx=1/40 --t-end 0.5 --out drop.h5
    sphjax run --resume drop.h5 [--t-end 1.0]       continue a killed (or finished) run
    sphjax plot drop.h5 --out drop.png

`sphjax run` writes the .h5 file chunk by chunk (history rows after every record, a checkpoint
after every record, snapshots every ``--snapshot-every`` records and at the end), so a killed
run loses at most one record; ``--resume`` continues it from its last checkpoint and gives the
same result as an uninterrupted run. A run that fails (NaN, blow-up, ...) prints the cause on
stderr, keeps the last good state in the file and the plot, and exits with status 1.

``--set name=value`` values are Python literals (``0.025``, ``None``, ``(0, -1)``), simple
arithmetic of numbers (``1/40``, ``2*0.1``), or else plain strings (``float32``).
Errors in what the user typed print one line on stderr and exit with status 2.

Theory comparisons printed after a run come from `SUMMARIES`, ``{cli name: fn(result) ->
lines}``; a module adding a scene registers its own: ``cli.SUMMARIES["sessile-drop"] = fn``.
"""
from __future__ import annotations

import argparse
import ast
import inspect
import operator
import os
import sys
from pathlib import Path
from typing import Callable

import numpy as np

_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
        ast.Pow: operator.pow, ast.USub: operator.neg, ast.UAdd: operator.pos}


class UsageError(Exception):
    """A mistake in the command line (unknown scene or parameter, bad value)."""


# ----------------------------------------------------------------------------- values


def _arith(node):
    """Evaluate a tree of numbers, + - * / ** and tuples/lists; anything else is refused."""
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        return node.value
    if isinstance(node, ast.UnaryOp) and type(node.op) in _OPS:
        return _OPS[type(node.op)](_arith(node.operand))
    if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
        left, right = _arith(node.left), _arith(node.right)
        if isinstance(node.op, ast.Pow) and abs(right) > 64:
            raise ValueError("exponent too large")
        return _OPS[type(node.op)](left, right)
    if isinstance(node, (ast.Tuple, ast.List)):
        items = [_arith(e) for e in node.elts]
        return tuple(items) if isinstance(node, ast.Tuple) else items
    raise ValueError("not arithmetic")


def parse_value(text: str):
    """``"0.025"`` -> 0.025, ``"1/40"`` -> 0.025, ``"None"`` -> None, ``"float32"`` -> "float32"."""
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
        pass
    try:
        return _arith(ast.parse(text, mode="eval").body)
    except (ValueError, SyntaxError, TypeError, ZeroDivisionError, OverflowError, RecursionError):
        return text


def parse_settings(settings: list[str]) -> dict:
    """``["dx=1/40", "dtype=float32"]`` -> ``{"dx": 0.025, "dtype": "float32"}``."""
    out = {}
    for item in settings or []:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name.isidentifier():
            raise UsageError(f"--set expects name=value, got '{item}'")
        out[name] = parse_value(value.strip())
    return out


# ----------------------------------------------------------------------------- summaries


def run_summary(result) -> list[str]:
    """Particles, time step, steps, wall time, final kinetic energy of a run."""
    scene, stats = result.scene, result.stats
    n_wall = int(np.asarray(scene.particles.is_wall).sum())
    lines = [f"particles      {scene.particles.n} ({scene.particles.n - n_wall} fluid, {n_wall} wall)",
             f"dt             {stats.get('dt', float(scene.params.dt)):.4g}",
             f"steps          {stats.get('steps', 0)} to t = {float(result.state.time):.4g}",
             f"wall time      {stats.get('wall_time', float('nan')):.2f} s"]
    if result.history and "kinetic_energy" in result.history:
        ke = np.atleast_1d(result.history["kinetic_energy"][-1])
        lines.append("kinetic energy " + "  ".join(f"phase {k + 1}: {e:.4g}" for k, e in enumerate(ke)))
    return lines


def laplace_summary(result) -> list[str]:
    """Laplace jump measured vs σ/R (2-D; 2σ/R in 3-D), R = ``info["radius_discrete"]``.
    Empty for scenes with walls or without a drop radius."""
    from . import observables, theory
    scene = result.scene
    if "radius_discrete" not in scene.info or scene.model.walls:
        return []
    radius = float(scene.info["radius_discrete"])
    sigma = float(scene.params.sigma[0, 1])
    expected = theory.laplace_jump(sigma, radius, scene.model.dim)
    measured = float(observables.laplace_jump(result.state, scene))
    formula = "σ/R" if scene.model.dim == 2 else "2σ/R"
    return [f"Laplace jump   measured {measured:.5g}   theory {formula} = {expected:.5g}   "
            f"(R = {radius:.4g}, error {100 * (measured / expected - 1):+.2f} %)"]


def square_drop_summary(result) -> list[str]:
    """The Laplace jump of the relaxed drop and the spurious-current capillary number."""
    from . import observables
    ca = observables.spurious_current(result.state, result.scene)
    return laplace_summary(result) + [f"spurious Ca    max|u| η/σ = {ca:.3g}"]


def _quarter(history: dict, key: str, which: int = 4):
    """``(t, history[key])`` over quarter ``which`` (1..4) of the run's time span (the last
    quarter includes t_last), or None if the key is not recorded."""
    if not history or key not in history:
        return None
    t = np.asarray(history["t"], dtype=float)
    lo, hi = (t[0] + f * (t[-1] - t[0]) for f in ((which - 1) / 4, which / 4))
    inside = (t >= lo) & ((t < hi) if which < 4 else (t <= hi))
    return t[inside], np.asarray(history[key], dtype=float)[inside]


def _late_mean(history: dict, key: str):
    """Mean of ``history[key]`` over the last quarter of the run, or None if it is not recorded."""
    window = _quarter(history, key)
    return None if window is None else float(np.mean(window[1]))


def _late_drift(history: dict, key: str):
    """Whether ``history[key]`` has settled: ``(change, fluctuation, steady)`` or None (fewer
    than two records in either of the last two quarters).

    change       mean over the last quarter − mean over the third quarter;
    fluctuation  standard deviation of the records in the last quarter;
    steady       |change| <= max(0.1, fluctuation).

    A value still relaxing at a steady rate r moves its quarter mean by r L (L a quarter's
    length) but spreads the records of one quarter by only r L/√12, so it is never called
    steady; a settled value that fluctuates (a contact line hopping by ±0.3°) is, where a
    least-squares slope over one quarter would read its fluctuation as a trend."""
    third, last = _quarter(history, key, 3), _quarter(history, key, 4)
    if last is None or len(third[1]) < 2 or len(last[1]) < 2:
        return None
    change = float(np.mean(last[1]) - np.mean(third[1]))
    fluctuation = float(np.std(last[1]))
    return change, fluctuation, abs(change) <= max(0.1, fluctuation)


def _final(result, key: str, fn):
    """The last recorded ``key`` or, if it was not recorded, ``fn(state, scene)`` of the final state."""
    if result.history and key in result.history:
        return float(np.asarray(result.history[key])[-1])
    return float(fn(result.state, result.scene))


def drop_on_wall_summary(result) -> list[str]:
    """Sessile and spreading drops: the contact angle (mean over the last quarter of the
    history, `sphjax.observables.contact_angle`; under gravity, Eo > 0, the Young–Laplace
    outline fit `observables.young_laplace_angle` of the final state) against Young's law, the final height and base
    against ``info["theory"]`` (circular cap; exact 2-D Young–Laplace drop for Eo > 0), and the
    final kinetic energy of the drop. The angle's drift is the change of its mean from the third to
    the last quarter, called steady when it is within the records' fluctuation (`_late_drift`)."""
    from . import observables
    scene, history = result.scene, result.history
    info = scene.info
    young = float(info["young_angle"])
    eotvos = float(info.get("eotvos", 0.0))
    drift = None
    if eotvos > 0:  # not a circular cap: fit the Young–Laplace outline instead of a circle
        angle = observables.young_laplace_angle(result.state, scene)["angle"]
        where = "Young–Laplace outline fit, final state"
    else:
        angle = _late_mean(history, "contact_angle")
        drift = _late_drift(history, "contact_angle")
        if angle is None:
            angle, where = float(observables.contact_angle(result.state, scene)), "final state"
        else:
            t = np.asarray(history["t"], dtype=float)
            where = f"mean over t = {t[0] + 0.75 * (t[-1] - t[0]):.3g}–{t[-1]:.3g}"
    lines = [f"contact angle  measured {angle:.2f}°   Young's law {young:.2f}°   "
             f"(error {angle - young:+.2f}°, {where})"]
    if drift is not None:
        change, fluctuation, steady = drift
        lines.append(f"angle drift    {change:+.2f}° from the third to the last quarter, records "
                     f"±{fluctuation:.2f}° ({'steady' if steady else 'still relaxing: run longer'})")
    theory = info.get("theory", {})
    height = _final(result, "drop_height", observables.drop_height)
    base = _final(result, "base_width", observables.base_width)
    label = f"exact 2-D drop (Eo = {eotvos:.3g})" if eotvos > 0 else "circular cap"
    if "height" in theory:
        lines.append(f"drop height    measured {height:.4g}   {label} {theory['height']:.4g}   "
                     f"(error {100 * (height / theory['height'] - 1):+.2f} %)")
    if "half_width" in theory:
        expected = 2.0 * float(theory["half_width"])
        lines.append(f"base width     measured {base:.4g}   {label} {expected:.4g}   "
                     f"(error {100 * (base / expected - 1):+.2f} %)")
    if history and "kinetic_energy" in history:
        lines.append(f"drop KE        {float(np.atleast_1d(history['kinetic_energy'][-1])[0]):.4g} (final)")
    return lines


def hydrostatic_summary(result) -> list[str]:
    """Hydrostatic column: least-squares slope dp/dy of the fluid pressures against −ρ g."""
    scene = result.scene
    fluid = ~np.asarray(scene.particles.is_wall)
    y = np.asarray(result.state.position, dtype=float)[fluid, 1]
    p = np.asarray(result.state.pressure, dtype=float)[fluid]
    slope, intercept = np.polyfit(y, p, 1)
    expected = float(scene.info["theory"]["pressure_slope"])
    rms = float(np.sqrt(np.mean((p - (slope * y + intercept)) ** 2)))
    error = f"error {100 * (slope / expected - 1):+.2f} %" if expected else f"expected 0, got {slope:.3g}"
    return [f"pressure slope fitted dp/dy {slope:.5g}   theory −ρg = {expected:.5g}   ({error}; "
            f"rms deviation from the line {rms:.3g})"]


SUMMARIES: dict[str, Callable] = {"periodic-drop": laplace_summary, "square-drop": square_drop_summary,
                                  "sessile-drop": drop_on_wall_summary, "spreading-drop": drop_on_wall_summary,
                                  "hydrostatic-column": hydrostatic_summary}


def summary_lines(result) -> list[str]:
    """Measured-vs-theory lines for ``result``'s scene from `SUMMARIES` (the Laplace check
    for unregistered wall-free drop scenes, nothing for other unregistered scenes)."""
    key = str(result.scene.info.get("name", "")).replace("_", "-")
    return SUMMARIES.get(key, laplace_summary)(result)


# ----------------------------------------------------------------------------- commands


def builder_parameters(builder) -> str:
    """``name=default, ...`` of a scene builder, from its signature."""
    return ", ".join(f"{name}={p.default!r}" for name, p in inspect.signature(builder).parameters.items())


def cmd_scenes(args) -> int:
    """Print each scene, its docstring and its parameters with their defaults."""
    from . import scenes
    for name, builder in scenes.SCENES.items():
        print(name)
        doc = inspect.getdoc(builder) or "(no description)"
        print("\n".join("    " + line if line else "" for line in doc.splitlines()))
        print(f"    parameters: {builder_parameters(builder)}")
        print()
    return 0


def _build(name: str, settings: list[str]):
    """Build scene ``name`` with ``--set`` values; any builder complaint is a `UsageError`."""
    import difflib
    from . import scenes
    kwargs = parse_settings(settings)
    try:
        builder = scenes.get(name)
    except ValueError as e:
        raise UsageError(str(e)) from None
    names = list(inspect.signature(builder).parameters)
    for key in kwargs:
        if key not in names:
            close = difflib.get_close_matches(key, names, n=1)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            raise UsageError(f"scene '{name}' has no parameter '{key}'{hint} (see `sphjax scenes`)")
    try:
        return builder(**kwargs)
    except ValueError as e:
        raise UsageError(str(e)) from None
    except TypeError as e:
        words = ", ".join(f"{k}={v!r}" for k, v in kwargs.items() if isinstance(v, str))
        hint = f" (read as text: {words})" if words else ""
        raise UsageError(f"bad value for scene '{name}'{hint}: {e}") from None


def cmd_run(args) -> int:
    """Build (or resume), simulate writing ``.h5`` chunk by chunk, then ``.xdmf`` + ``.png``, print the summary."""
    from . import plotting
    from .engine import SimulationError, resume, simulate
    if args.records < 1:
        raise UsageError(f"--records must be >= 1, got {args.records}")
    if args.snapshot_every < 0:
        raise UsageError(f"--snapshot-every must be >= 0 (0: only the final state), got {args.snapshot_every}")
    if args.t_end is not None and not args.t_end > 0:
        raise UsageError(f"--t-end must be > 0, got {args.t_end}")
    progress = False if args.quiet else None
    status = 0
    if args.resume:
        if args.scene or args.set or args.out:
            raise UsageError("--resume continues the run stored in its file: give no scene, --set or --out")
        out = Path(args.resume)
        if not out.is_file():
            raise UsageError(f"no such file: {out}")
        name = out.stem
        if not args.quiet:
            print(f"resuming {out}" + (f" to t_end = {args.t_end:.4g}" if args.t_end is not None else ""), flush=True)
        try:
            result = resume(out, t_end=args.t_end, progress=progress)
        except SimulationError as e:
            print(f"sphjax: {e}", file=sys.stderr)
            result, status = e.result, 1
        except (ValueError, OSError, KeyError) as e:
            raise UsageError(f"cannot resume {out}: {e}") from None
        scene = result.scene
    else:
        if not args.scene:
            raise UsageError("give a scene to run (see `sphjax scenes`) or --resume FILE.h5")
        scene = _build(args.scene, args.set)
        name = args.scene
        t_end = args.t_end if args.t_end is not None else float(scene.info.get("t_end", 1.0))
        out = Path(args.out) if args.out else Path(f"{args.scene.replace('_', '-')}.h5")
        if not args.quiet:
            print(f"{args.scene}: {scene.particles.n} particles, dt = {float(scene.params.dt):.4g}, "
                  f"t_end = {t_end:.4g}", flush=True)
        try:
            result = simulate(scene, t_end, n_records=args.records, progress=progress, out=out,
                              snapshot_every=args.snapshot_every or None)
        except SimulationError as e:
            print(f"sphjax: {e}", file=sys.stderr)
            result, status = e.result, 1
        except (ValueError, TypeError) as e:
            raise UsageError(str(e)) from None
    png = out.with_suffix(".png")
    plotting.save_snapshot_png(png, result.state, scene, title=name, history=result.history)
    lines = run_summary(result) + (summary_lines(result) if status == 0 else [])
    print("\n".join(lines))
    if not args.quiet:
        print(f"wrote {out}, {out.with_suffix('.xdmf')}, {png}")
    return status


def cmd_plot(args) -> int:
    """Plot the last snapshot and the history of a result file."""
    from . import io, plotting
    path = Path(args.file)
    if not path.is_file():
        raise UsageError(f"no such file: {path}")
    try:
        scene = io.scene_from_file(path)
        history, state = io.read_result(path)["history"], io.last_state(path)
    except (OSError, KeyError, ValueError) as e:
        raise UsageError(f"cannot plot {path}: {e}") from None
    out = Path(args.out) if args.out else path.with_suffix(".png")
    plotting.save_snapshot_png(out, state, scene, title=f"{scene.name} ({path.name})", history=history)
    print(f"wrote {out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``sphjax`` command."""
    parser = argparse.ArgumentParser(prog="sphjax", description="Multi-phase SPH in JAX.")
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("scenes", help="list the scenes and their parameters").set_defaults(func=cmd_scenes)
    run = sub.add_parser("run", help="run a scene, write HDF5 + XDMF + PNG, print a summary")
    run.add_argument("scene", nargs="?", help="the scene (see `sphjax scenes`); omit with --resume")
    run.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="a scene parameter")
    run.add_argument("--t-end", type=float, default=None, help="end time (default: the scene's)")
    run.add_argument("--out", default=None, help="output .h5 file (default: <scene>.h5)")
    run.add_argument("--records", type=int, default=50, help="number of history records (default 50)")
    run.add_argument("--snapshot-every", type=int, default=0, metavar="N",
                     help="store a snapshot every N records (default 0: only the final state)")
    run.add_argument("--resume", default=None, metavar="FILE.h5",
                     help="continue the run stored in FILE.h5 from its last checkpoint (to --t-end, "
                          "default the file's t_end), appending to the file")
    run.add_argument("--quiet", action="store_true", help="no progress output")
    run.set_defaults(func=cmd_run)
    plot = sub.add_parser("plot", help="plot the last snapshot and history of a result file")
    plot.add_argument("file")
    plot.add_argument("--out", default=None, help="output PNG (default: next to FILE)")
    plot.set_defaults(func=cmd_plot)
    return parser


def main(argv=None) -> int:
    """Entry point of ``sphjax``; returns the exit status (usage errors exit with 2). The command
    switches on JAX's 64-bit mode, which the scenes' default dtype float64 needs."""
    import jax
    jax.config.update("jax_enable_x64", True)
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except UsageError as e:
        parser.exit(2, f"sphjax: error: {e}\n")
    except BrokenPipeError:  # e.g. `sphjax scenes | head`
        sys.stdout = open(os.devnull, "w")
        return 0


if __name__ == "__main__":
    sys.exit(main())
