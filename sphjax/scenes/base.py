"""Shared scene machinery: the hexagonal lattice, validation, and assembling a `Scene` with its scales."""
from __future__ import annotations

import difflib
import functools
import inspect
import math

import jax
import jax.numpy as jnp
import numpy as np

from .. import scales, validation
from ..integrate import time_step_limits
from ..kernels import KERNELS
from ..model import CONTACT_LINE_TREATMENTS, DTYPES, Domain, Model, Params, Particles, Scales, Scene, State
from . import defaults

LATTICES = ("square", "hexagonal")


def scene_builder(builder):
    """Decorator of the keyword-only scene builders: an unknown keyword raises Python's
    TypeError with the closest parameter name suggested (``did you mean 'sigma_1w'?``).
    `inspect.signature` and `help` show the builder's own signature and defaults."""
    names = list(inspect.signature(builder).parameters)

    @functools.wraps(builder)
    def build(*args, **kwargs):
        for key in kwargs:
            if key not in names:
                close = difflib.get_close_matches(key, names, n=1)
                hint = f"; did you mean '{close[0]}'?" if close else ""
                raise TypeError(f"{builder.__name__}() got an unexpected keyword argument '{key}'{hint} "
                                f"Parameters: {', '.join(names)}")
        return builder(*args, **kwargs)

    return build


def parameters(builder) -> dict:
    """``{name: default}`` of a scene builder's keyword-only parameters."""
    return {name: p.default for name, p in inspect.signature(builder).parameters.items()}


def check_dtype(dtype: str):
    """ValueError unless ``dtype`` is one of `DTYPES` and, for float64, JAX's x64 mode is on."""
    if dtype not in DTYPES:
        raise ValueError(f"dtype must be one of {DTYPES}, got {dtype!r}")
    if dtype == "float64" and not jax.config.read("jax_enable_x64"):
        raise ValueError("dtype='float64' needs JAX's 64-bit mode, which is off: call "
                         "jax.config.update('jax_enable_x64', True) before building the scene (or set "
                         "JAX_ENABLE_X64=1 in the environment), or pass dtype='float32'")


def check_choice(name: str, value, allowed):
    """ValueError naming ``name`` unless ``value`` is one of ``allowed``."""
    if isinstance(value, bool) or value not in allowed:
        raise ValueError(f"{name} must be one of {tuple(allowed)}, got {value!r}")


def hexagonal_spacing(dx: float) -> tuple[float, float]:
    """(a, s): the spacing a = Δx (2/√3)^½ of the 2-D hexagonal lattice with Δx² per particle, and
    its row spacing s = a √3/2."""
    a = dx * (2.0 / math.sqrt(3.0)) ** 0.5
    return a, a * math.sqrt(3.0) / 2.0


def hexagonal_rows(columns: int, rows, dx: float) -> np.ndarray:
    """``columns`` points per row of the hexagonal lattice (`hexagonal_spacing`) in the rows of
    integer index j in ``rows`` (y = (j + ½) s; odd rows shifted by a/2, so that ``columns`` a is
    a period in x and any even number of rows one in y)."""
    a, s = hexagonal_spacing(dx)
    i, j = np.meshgrid(np.arange(columns), np.asarray(rows), indexing="xy")
    return np.stack([(i + 0.5 * (j % 2) + 0.25) * a, (j + 0.5) * s], axis=-1).reshape(-1, 2)


def hexagonal_mirror_line(x: float, dx: float) -> float:
    """The vertical mirror line of `hexagonal_rows` nearest ``x``: the lattice is symmetric about
    x = (m/2 + ¼) a for integer m (through the particles of one row parity and between those of
    the other), and about no other vertical line."""
    a, _ = hexagonal_spacing(dx)
    return (0.25 + 0.5 * round(2.0 * x / a - 0.5)) * a


def check_lattice(builder: str, lattice_name: str):
    if lattice_name not in LATTICES:
        raise ValueError(f"{builder}: lattice must be one of {LATTICES}, got {lattice_name!r}")


def wall_mirror_from_distance(wall_position, signed_distance) -> np.ndarray:
    """``Particles.wall_mirror`` of any wall from the solid's signed distance φ (> 0 inside the
    solid, < 0 in the fluid, |∇φ| = 1): the vector from each wall particle to its mirror image in
    the wall surface,

        m_w = −2 φ(x_w) ∇φ(x_w)  (= 2 d_w n_w, d_w = φ(x_w) the depth, n_w = −∇φ the wall normal
                                  into the fluid),

    exact for a plane and for a circle or sphere (the image of radius r in a solid of radius R is
    at 2R − r). ``signed_distance`` maps one position ``[d]`` to a scalar and must be
    differentiable by JAX (a plane: ``lambda x: -x[1]``; a solid cylinder of radius R about c:
    ``lambda x: R - jnp.linalg.norm(x - c)``). ValueError, naming the wall particle, if φ <= 0 at
    a wall particle (it is not inside the solid) or |∇φ| is not 1 there (φ is no distance).
    """
    import jax
    x = np.asarray(as_floats("wall_position", wall_position))
    if x.ndim != 2:
        raise ValueError(f"wall_position must have shape [N_w, d], got {list(x.shape)}")
    phi, grad = (np.asarray(a) for a in jax.vmap(jax.value_and_grad(signed_distance))(jnp.asarray(x)))
    if phi.shape != (len(x),):
        raise ValueError(f"signed_distance must map one position [{x.shape[1]}] to a scalar, got shape {list(phi.shape[1:])}")
    outside = np.flatnonzero(~(phi > 0))
    if outside.size:
        i = outside[0]
        raise ValueError(f"signed_distance must be > 0 inside the solid at every wall particle; got φ = {phi[i]:.4g} "
                         f"at wall particle {i} (x = {x[i].tolist()}), {outside.size} such particles in all")
    slope = np.linalg.norm(grad, axis=-1)
    wrong = np.flatnonzero(~(np.abs(slope - 1.0) <= 1e-6))
    if wrong.size:
        i = wrong[0]
        raise ValueError(f"signed_distance must be a distance function, |∇φ| = 1 at the wall particles; got "
                         f"|∇φ| = {slope[i]:.6g} at wall particle {i} (x = {x[i].tolist()})")
    return -2.0 * phi[:, None] * grad


def as_floats(name: str, v) -> np.ndarray:
    if isinstance(v, (str, bytes, bool, np.bool_)) or (isinstance(v, (list, tuple)) and
                                                      any(isinstance(e, (str, bytes, bool)) for e in v)):
        raise TypeError(f"{name} must be a number, got {v!r}")
    try:
        return np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number, got {v!r}") from None


def require_positive(**values):
    """Raise ValueError naming the first parameter that is not > 0 (TypeError if not a number);
    None values are skipped (they mean "choose by the rule")."""
    for name, v in values.items():
        if v is None:
            continue
        arr = as_floats(name, v)
        if not np.all(np.isfinite(arr)) or not np.all(arr > 0):
            raise ValueError(f"{name} must be > 0 (and finite), got {v}")


def require_range(name: str, value, lo=None, hi=None):
    """Raise ValueError unless lo <= value <= hi (TypeError if not a number); None is skipped."""
    if value is None:
        return
    arr = as_floats(name, value)
    if not np.all(np.isfinite(arr)) or (lo is not None and not np.all(arr >= lo)) or (hi is not None and not np.all(arr <= hi)):
        raise ValueError(f"{name} must lie in [{lo if lo is not None else '-inf'}, "
                         f"{hi if hi is not None else 'inf'}], got {value}")


def assemble(*, name: str, kwargs: dict | None = None, position, phase, is_wall, domain: Domain, dx: float,
             h_factor: float, rho0, eta, sigma: np.ndarray, gravity, length: float,
             height: float = 0.0, u_max: float | None = None, delta: float = 0.01,
             chi_factor: float = 4.0, chi: float | None = None, sound_speed: float | None = None,
             dt: float | None = None, dt_factor: float = 1.0, dtype: str = defaults.DTYPE,
             kernel: str = defaults.KERNEL, contact_line: str = defaults.CONTACT_LINE, wall_mirror=None,
             no_slip: bool = defaults.NO_SLIP, info: dict | None = None, allow_unstable_dt: bool = False,
             walls=None, wall_weight=None, observables: tuple = ()) -> Scene:
    """Build a `Scene` from particles and physical data, choosing c, p0, χ and Δt by the
    documented rules (`sphjax.scales`, `sphjax.integrate.time_step_limits`) unless given.
    ``kwargs`` are the builder's keyword values, kept in ``info["kwargs"]`` for people and files.
    ``contact_line`` and ``no_slip`` are wall options: a scene without wall particles ignores
    them (its `Model` carries None). ``walls``: the solid, a `geometry.Shape`; the wall
    particles' mirror vectors ``wall_mirror`` (2 φ n, `Particles`) are taken from it unless given;
    ``wall_weight`` ``[N_w]``: each wall particle's volume V_w = Δx^d·wall_weight in lattice cells
    (None: ones; `geometry.wall_particles`), its mass ρ¹ V_w (a fluid particle's is ρ Δx^d);
    ``observables``: names in `observables.SHAPE_OBSERVABLES` that a run records.

    Validates what every scene is made of (ValueError / TypeError naming the parameter):
    positive dx, h_factor, densities, viscosities, δ, dt, dt_factor, sound speed; χ >= 0; σ >= 0
    (each entry named, e.g. sigma_12); every fluid phase non-empty; all particles inside the box
    and no two closer than dx/2 (`validation.check_positions`, O(N log N)); ``wall_mirror``
    (``[N_w, d]``, each wall particle's vector to its mirror point, `Particles`) given and nonzero
    for contact_line="smooth_image"; float64 only with JAX's x64 mode on (`check_dtype`); and dt not
    above the stable time step ``scales.dt_stable`` (the smallest of the criteria) unless
    ``allow_unstable_dt=True``.

    ``info`` gets, besides the builder's own entries: name, kwargs, n_fluid, n_wall. The numbers
    the engine reads are typed fields: ``scene.scales`` (`Scales`: sound speed, δ, length, the
    velocity scale U the sound speed was chosen for, at least (|g| max(H, L))^(1/2), the time-step
    limits), ``scene.walls`` and ``scene.observables``.
    """
    check_dtype(dtype)
    check_choice("kernel", kernel, KERNELS)
    check_choice("contact_line", contact_line, CONTACT_LINE_TREATMENTS)
    if not isinstance(no_slip, (bool, np.bool_)):
        raise TypeError(f"{name}: no_slip must be True or False, got {no_slip!r}")
    if not isinstance(allow_unstable_dt, (bool, np.bool_)):
        raise TypeError(f"{name}: allow_unstable_dt must be True or False, got {allow_unstable_dt!r}")
    require_positive(dx=dx, h_factor=h_factor, rho0=rho0, eta=eta, dt=dt, dt_factor=dt_factor,
                     sound_speed=sound_speed, delta=delta, length=length, u_max=u_max)
    require_range("chi", chi, lo=0.0)
    require_range("chi_factor", chi_factor, lo=0.0)
    require_range("height", height, lo=0.0)
    rho0, eta = list(np.atleast_1d(as_floats("rho0", rho0))), list(np.atleast_1d(as_floats("eta", eta)))
    dim, P = domain.dim, len(rho0)
    if len(eta) != P:
        raise ValueError(f"eta must have one viscosity per phase ({P}), got {len(eta)}")
    sigma = np.asarray(as_floats("sigma", sigma))
    validation.check_sigma(sigma, P, "sigma")
    g = as_floats("gravity", gravity)
    if g.shape != (dim,) or not np.isfinite(g).all():
        raise ValueError(f"gravity must be {dim} finite numbers, got {gravity}")
    phase = np.asarray(phase)
    is_wall = np.asarray(is_wall, dtype=bool)
    if np.issubdtype(phase.dtype, np.integer):
        phase = phase.astype(np.int32)
    validation.check_particles(phase, is_wall, P)
    position = np.asarray(position, dtype=float)
    if position.shape != (len(phase), dim):
        raise ValueError(f"position must have shape [{len(phase)}, {dim}] (one row per particle), got {list(position.shape)}")
    validation.check_positions(position, domain, dx)

    h = h_factor * dx
    g_mag = float(np.linalg.norm(g))
    sigma_max = float(np.max(sigma)) if np.size(sigma) else 0.0
    sigma_ff = float(np.max(sigma[:P, :P])) if P > 1 else 0.0
    u_max = math.sqrt(sigma_ff / (min(rho0) * length)) if u_max is None else u_max
    speeds = scales.sound_speeds(rho0, eta, sigma_max, h, length, u_max, g_mag, height, delta)
    if sound_speed is not None:
        speeds = [sound_speed] * P
    elif not max(speeds) > 0:
        raise ValueError(f"{name}: nothing sets the sound speed (no surface tension, no gravity, u_max = 0): "
                         f"pass sound_speed, u_max, a surface tension or gravity")
    p0 = scales.reference_pressure(rho0, speeds)
    if chi is None:
        chi = scales.background_pressure(sigma_max, dx, length, max(rho0), g_mag, height, h_factor, chi_factor)
    c_max = scales.sound_speed(p0, min(rho0))
    limits = time_step_limits(h, c_max, u_max, max(e / r for e, r in zip(eta, rho0)), g_mag, sigma_max, min(rho0))
    dt_stable = min(limits.values())
    which = "dt" if dt is not None else "dt_factor"
    dt = dt_factor * dt_stable if dt is None else dt
    if dt > dt_stable * (1.0 + 1e-9) and not allow_unstable_dt:
        crit = ", ".join(f"{k} {v:.4g}" for k, v in limits.items() if math.isfinite(v))
        given = f"dt={dt:.4g}" if which == "dt" else f"dt_factor={dt_factor} (dt = {dt:.4g})"
        raise ValueError(f"{name}: {given} exceeds the stable time step dt_stable = {dt_stable:.4g}, the smallest of "
                         f"the criteria ({crit}); allowed: dt <= {dt_stable:.4g} (dt_factor <= 1). "
                         f"Pass allow_unstable_dt=True to run with it anyway")

    ftype = jnp.float64 if dtype == "float64" else jnp.float32
    rho_of = np.where(is_wall, rho0[0], np.asarray(rho0)[np.clip(phase, 0, P - 1)])
    n_w = int(is_wall.sum())
    wall_weight = np.ones(n_w) if wall_weight is None else np.asarray(as_floats("wall_weight", wall_weight))
    if wall_weight.shape != (n_w,) or not np.all(np.isfinite(wall_weight)) or not np.all(wall_weight > 0):
        raise ValueError(f"wall_weight must be {n_w} finite numbers > 0, one per wall particle, got shape "
                         f"{list(wall_weight.shape)}")
    mass = rho_of * dx**dim
    mass[is_wall] *= wall_weight  # V_w = Δx^d·wall_weight
    has_walls = bool(is_wall.any())
    model = Model(dim=dim, n_phases=P, dx=dx, h=h, domain=domain, walls=has_walls, gravity=g_mag > 0,
                  surface_tension=sigma_max > 0, contact_line=contact_line if has_walls else None,
                  no_slip=bool(no_slip) if has_walls else None, dtype=dtype, kernel=kernel)
    n = len(phase)
    state = State(position=jnp.asarray(position, ftype), velocity=jnp.zeros((n, dim), ftype),
                  acceleration=jnp.zeros((n, dim), ftype), density=jnp.asarray(rho_of, ftype),
                  pressure=jnp.full((n,), chi, ftype), time=jnp.zeros((), ftype))
    if wall_mirror is not None:
        wall_mirror = np.asarray(as_floats("wall_mirror", wall_mirror))
    elif walls is not None and has_walls:  # 2 φ(x_w) n(x_w): the mirror points of the geometry
        x_w = jnp.asarray(position[is_wall])
        wall_mirror = np.asarray(2.0 * walls.signed_distance(x_w)[:, None] * walls.normal(x_w))
    validation.check_wall_mirror(wall_mirror, n_w, dim, model.contact_line)
    particles = Particles.of(phase=phase, mass=jnp.asarray(mass, ftype), is_wall=is_wall, wall_mirror=wall_mirror,
                             wall_weight=jnp.asarray(wall_weight, ftype))
    params = Params(sigma=jnp.asarray(sigma, ftype), rho0=jnp.asarray(rho0, ftype), eta=jnp.asarray(eta, ftype),
                    p0=jnp.asarray(p0, ftype), chi=jnp.asarray(chi, ftype), gravity=jnp.asarray(g, ftype),
                    dt=jnp.asarray(dt, ftype))
    velocity_scale = max(u_max, math.sqrt(g_mag * max(height, length)))
    meta = {"name": name, "kwargs": dict(kwargs or {}), "n_fluid": int((~is_wall).sum()), "n_wall": int(is_wall.sum())}
    meta.update(info or {})
    scene_scales = Scales(sound_speed=c_max, delta=float(delta), velocity_scale=float(velocity_scale),
                          length=float(length), dt_limits={k: float(v) for k, v in limits.items()}, dt_stable=float(dt_stable),
                          allow_unstable_dt=bool(allow_unstable_dt))
    return Scene(state=state, particles=particles, params=params, model=model, info=meta, walls=walls,
                 scales=scene_scales, observables=tuple(observables))


def sigma_matrix(n_phases: int, walls: bool, **named) -> np.ndarray:
    """Symmetric σ matrix ``[P+1, P+1]`` from names like sigma_12=1, sigma_1w=0.5."""
    from ..model import sigma_indices
    s = np.zeros((n_phases + 1, n_phases + 1))
    for key, value in named.items():
        i, j = sigma_indices(key, n_phases)
        s[i, j] = s[j, i] = value
    return s
