"""Input validation: clear errors that name the parameter and the allowed range.

Scene builders check their keywords (`scenes.base.require_positive`, `require_range`) and
`scenes.base.assemble` checks what every scene is made of (`check_particles`, `check_positions`,
σ, dt against the stability criteria). `simulate` checks what it is given (`check_scene`: types,
shapes and dtypes of State / Particles / Params against the Model, and the physical values).

Errors: ValueError for a wrong value or shape, TypeError for a wrong type or dtype. Every
message starts with the name of the offending parameter or array (``params.sigma``,
``state.position``, ``dx``).
"""
from __future__ import annotations

import math

import numpy as np

from .model import DTYPES, Model, Params, Particles, Scene, State


def is_number(x) -> bool:
    """A real number (bools excluded)."""
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_))


def require_number(name: str, value, *, lo=None, hi=None, lo_open=False, integer=False):
    """``value`` is a finite number in [lo, hi] (``(lo, hi]`` with ``lo_open``), else an error
    naming ``name`` and the range (TypeError for a non-number)."""
    if not is_number(value) or (integer and not isinstance(value, (int, np.integer))):
        raise TypeError(f"{name} must be {'an integer' if integer else 'a number'}, got {value!r}")
    v = float(value)
    low_ok = lo is None or (v > lo if lo_open else v >= lo)
    if not math.isfinite(v) or not low_ok or (hi is not None and v > hi):
        left = "(" if lo_open else "["
        raise ValueError(f"{name} must lie in {left}{lo if lo is not None else '-inf'}, "
                         f"{hi if hi is not None else 'inf'}], got {value!r}")
    return value


# ----------------------------------------------------------------------------- particles


def check_particles(phase, is_wall, n_phases: int):
    """Phases are ints: fluid particles 0..P-1, wall particles P; no fluid phase is empty."""
    phase = np.asarray(phase)
    is_wall = np.asarray(is_wall)
    if phase.ndim != 1 or is_wall.shape != phase.shape:
        raise ValueError(f"phase and is_wall must be 1-D arrays of one length, got shapes {phase.shape} and {is_wall.shape}")
    if phase.size == 0:
        raise ValueError("the scene has no particles")
    if not np.issubdtype(phase.dtype, np.integer):
        raise TypeError(f"phase must be an integer array, got dtype {phase.dtype}")
    if is_wall.dtype != bool:
        raise TypeError(f"is_wall must be a bool array, got dtype {is_wall.dtype}")
    fluid_phase = phase[~is_wall]
    bad = (fluid_phase < 0) | (fluid_phase >= n_phases)
    if bad.any():
        raise ValueError(f"phase of fluid particles must lie in 0..{n_phases - 1} (phases 1..{n_phases}), "
                         f"got {int(fluid_phase[bad][0])} for {int(bad.sum())} particle(s)")
    if is_wall.any() and np.any(phase[is_wall] != n_phases):
        raise ValueError(f"phase of wall particles must be {n_phases} (the wall index of the σ matrix)")
    counts = np.bincount(fluid_phase, minlength=n_phases)
    for k, c in enumerate(counts):
        if c == 0:
            raise ValueError(f"phase {k + 1} is empty: no particle has phase {k + 1} (of {n_phases} fluid phases); "
                             f"make it larger or use a finer dx")


def check_positions(position, domain, dx: float, min_distance: float = 0.5):
    """All particles inside the box ``[lo, hi)`` (periodic axes included) and no two closer than
    ``min_distance`` × dx (minimum image on periodic axes). O(N log N) with a k-d tree."""
    from scipy.spatial import cKDTree
    x = np.asarray(position, dtype=float)
    if x.ndim != 2 or x.shape[1] != domain.dim:
        raise ValueError(f"position must have shape [N, {domain.dim}], got {x.shape}")
    if not np.isfinite(x).all():
        i = int(np.flatnonzero(~np.isfinite(x).all(1))[0])
        raise ValueError(f"position: particle {i} has a non-finite coordinate {x[i].tolist()}")
    lo, hi = np.asarray(domain.lo, float), np.asarray(domain.hi, float)
    outside = np.any((x < lo) | (x >= hi), axis=1)
    if outside.any():
        i = int(np.flatnonzero(outside)[0])
        raise ValueError(f"position: {int(outside.sum())} particle(s) outside the box [lo, hi) = "
                         f"{list(domain.lo)}..{list(domain.hi)}, e.g. particle {i} at {x[i].tolist()}")
    if len(x) < 2:
        return
    length = hi - lo
    # periodic axes wrap at the box length; open axes get a box so large that images never meet
    box = np.where(np.asarray(domain.periodic), length, 2.0 * length + 10.0 * dx)
    local = np.minimum(x - lo, np.nextafter(box, 0))
    # nearest other particle, searched only out to the bound (inf beyond it)
    tree = cKDTree(local, boxsize=box, balanced_tree=False, compact_nodes=False)
    dist, idx = tree.query(local, k=2, distance_upper_bound=min_distance * dx * (1 + 1e-9), workers=-1)
    d = dist[:, 1]
    i = int(np.argmin(d))
    if d[i] <= min_distance * dx:
        j = int(idx[i, 1])
        raise ValueError(f"position: particles {i} and {j} overlap (distance {d[i]:.4g} <= {min_distance} dx = "
                         f"{min_distance * dx:.4g}; {int(np.sum(d <= min_distance * dx))} particle(s) have a "
                         f"neighbour that close)")


def check_wall_mirror(wall_mirror, n_wall: int, dim: int, contact_line):
    """contact_line="smooth_image" (mirror-point wall averages) needs every wall particle's vector
    to its mirror point, ``[N_w, d]``, finite and nonzero (a wall particle in the wall surface has
    no mirror point of its own). Other treatments (and scenes without walls) need none."""
    if contact_line != "smooth_image":
        return
    if wall_mirror is None or np.size(wall_mirror) == 0:
        raise ValueError("contact_line='smooth_image' needs particles.wall_mirror, each wall particle's vector "
                         "2 d_w n_w to its mirror point (the channel scenes supply it; for a scene of your own "
                         "pass wall_mirror=[N_w, d] to scenes.base.assemble, e.g. from the solid's signed distance "
                         "with scenes.base.wall_mirror_from_distance), or use contact_line='original' or 'image'")
    _shape("wall_mirror", wall_mirror, (n_wall, dim))
    length = np.linalg.norm(np.asarray(wall_mirror, dtype=float), axis=-1)
    if not (np.isfinite(length).all() and (length > 0).all()):
        raise ValueError("wall_mirror must be finite and nonzero for every wall particle (contact_line='smooth_image'), "
                         f"got {int((~(length > 0)).sum())} zero or non-finite rows")


# ----------------------------------------------------------------------------- what simulate is given


def _shape(name: str, a, shape: tuple):
    got = tuple(np.shape(a))
    if got != shape:
        raise ValueError(f"{name} must have shape {list(shape)}, got {list(got)}")


def _float_dtype(name: str, a, dtype: str):
    dt = np.asarray(a).dtype if not hasattr(a, "dtype") else np.dtype(a.dtype)
    if not np.issubdtype(dt, np.floating):
        raise TypeError(f"{name} must be a floating-point array ({dtype}), got dtype {dt}")
    if dt != np.dtype(dtype):
        raise TypeError(f"{name} has dtype {dt} but the model's dtype is {dtype}; build the scene with "
                        f"dtype='{dt}' or cast the array")


def check_scene(scene: Scene):
    """Types, shapes and dtypes of a scene's State / Particles / Params against its Model, and
    the physical values of Params (ρ0 > 0, η > 0, dt > 0, p0 > 0, χ >= 0, σ >= 0 symmetric)."""
    if not isinstance(scene, Scene):
        raise TypeError(f"scene must be a sphjax Scene (from sphjax.scenes), got {type(scene).__name__}")
    m = scene.model
    if not isinstance(m, Model):
        raise TypeError(f"scene.model must be a Model, got {type(m).__name__}")
    if m.dtype not in DTYPES:
        raise ValueError(f"model.dtype must be one of {DTYPES}, got {m.dtype!r}")
    for name, obj, cls in (("scene.state", scene.state, State), ("scene.particles", scene.particles, Particles),
                           ("scene.params", scene.params, Params)):
        if not isinstance(obj, cls):
            raise TypeError(f"{name} must be a {cls.__name__}, got {type(obj).__name__}")
    check_state(scene.state, scene.particles, m)
    check_params(scene.params, m)
    check_particles(scene.particles.phase, scene.particles.is_wall, m.n_phases)
    if not np.array_equal(np.asarray(scene.particles.wall_ids), np.flatnonzero(np.asarray(scene.particles.is_wall))):
        raise ValueError("particles.wall_ids must be the indices of the wall particles, "
                         "np.flatnonzero(particles.is_wall): build Particles with Particles.of(phase, mass, is_wall)")
    check_wall_mirror(np.asarray(scene.particles.wall_mirror), len(scene.particles.wall_ids), m.dim, m.contact_line)
    mass = np.asarray(scene.particles.mass)
    if not (np.isfinite(mass).all() and (mass > 0).all()):
        raise ValueError("particles.mass must be finite and > 0 for every particle")


def check_state(state: State, particles: Particles, model: Model, name: str = "state"):
    """State arrays ``[N, d]`` / ``[N]`` / scalar time, N from Particles, d from the Model, dtype
    the Model's; Particles arrays ``[N]`` (phase int, mass float, is_wall bool)."""
    if not isinstance(state, State):
        raise TypeError(f"{name} must be a State, got {type(state).__name__}")
    n, d = particles.n, model.dim
    _shape("particles.mass", particles.mass, (n,))
    _shape("particles.is_wall", particles.is_wall, (n,))
    _float_dtype("particles.mass", particles.mass, model.dtype)
    for field in ("position", "velocity", "acceleration"):
        _shape(f"{name}.{field}", getattr(state, field), (n, d))
    for field in ("density", "pressure"):
        _shape(f"{name}.{field}", getattr(state, field), (n,))
    _shape(f"{name}.time", state.time, ())
    for field in ("position", "velocity", "acceleration", "density", "pressure", "time"):
        _float_dtype(f"{name}.{field}", getattr(state, field), model.dtype)


def check_params(params: Params, model: Model):
    """Shapes ``sigma[P+1, P+1]``, ``rho0[P]``, ``eta[P]``, ``gravity[d]``, scalars p0, chi, dt;
    dtype the Model's; values ρ0 > 0, η > 0, p0 > 0, dt > 0, χ >= 0, σ >= 0 symmetric, zero diagonal."""
    P, d = model.n_phases, model.dim
    shapes = {"sigma": (P + 1, P + 1), "rho0": (P,), "eta": (P,), "gravity": (d,), "p0": (), "chi": (), "dt": ()}
    for field, shape in shapes.items():
        a = getattr(params, field)
        _shape(f"params.{field}", a, shape)
        _float_dtype(f"params.{field}", a, model.dtype)
    for field in shapes:
        a = np.asarray(getattr(params, field))
        if not np.isfinite(a).all():
            raise ValueError(f"params.{field} must be finite, got {a.tolist()}")
    for field in ("rho0", "eta", "p0", "dt"):
        a = np.asarray(getattr(params, field))
        if not (a > 0).all():
            raise ValueError(f"params.{field} must be > 0, got {a.tolist()}")
    if float(params.chi) < 0:
        raise ValueError(f"params.chi (background pressure) must be >= 0, got {float(params.chi)}")
    check_sigma(np.asarray(params.sigma), P, "params.sigma")


def sigma_name(i: int, j: int, n_phases: int) -> str:
    label = lambda k: "w" if k == n_phases else str(k + 1)  # noqa: E731
    return f"sigma_{label(min(i, j))}{label(max(i, j))}"


def check_sigma(sigma: np.ndarray, n_phases: int, name: str = "sigma"):
    """σ matrix: finite, >= 0, symmetric, zero diagonal; the message names the entry (sigma_12)."""
    s = np.asarray(sigma, dtype=float)
    if s.shape != (n_phases + 1, n_phases + 1):
        raise ValueError(f"{name} must have shape [{n_phases + 1}, {n_phases + 1}] (phases and wall), got {list(s.shape)}")
    for i in range(n_phases + 1):
        for j in range(n_phases + 1):
            if not math.isfinite(s[i, j]) or s[i, j] < 0:
                raise ValueError(f"{name}: {sigma_name(i, j, n_phases)} must be a finite number >= 0, got {s[i, j]}")
    if np.any(np.diag(s) != 0):
        raise ValueError(f"{name}: the diagonal must be zero (a phase has no surface tension with itself)")
    if not np.array_equal(s, s.T):
        i, j = map(int, np.argwhere(s != s.T)[0])
        raise ValueError(f"{name} must be symmetric: [{i}, {j}] = {s[i, j]} but [{j}, {i}] = {s[j, i]} "
                         f"({sigma_name(i, j, n_phases)}); use params.replace({sigma_name(i, j, n_phases)}=...)")
