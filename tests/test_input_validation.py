"""Bad input gives a clear error naming the parameter (and the allowed range): scene builders,
`scenes.base.assemble`, and what `simulate` is given. Nothing here runs more than one step."""
import jax.numpy as jnp
import numpy as np
import pytest

import sphjax
from sphjax import scenes
from sphjax.model import Domain
from sphjax.scenes import periodic_drop, square_drop
from sphjax.geometry import lattice
from sphjax.scenes.base import assemble, sigma_matrix

DX = 1 / 20


@pytest.fixture(scope="module")
def scene():
    return periodic_drop(dx=DX)


# ----------------------------------------------------------------------------- names


def test_unknown_scene_suggests_the_closest():
    with pytest.raises(ValueError, match="unknown scene 'periodic-drip'.*did you mean 'periodic-drop'"):
        scenes.get("periodic-drip")


@pytest.mark.parametrize("builder, typo, closest", [(periodic_drop, "radious", "radius"),
                                                     (square_drop, "sigmaa", "sigma"),
                                                     (periodic_drop, "allow_unstable", "allow_unstable_dt")])
def test_unknown_parameter_suggests_the_closest(builder, typo, closest):
    with pytest.raises(TypeError, match=f"unexpected keyword argument '{typo}'.*did you mean '{closest}'"):
        builder(**{typo: 1.0})


def test_builders_are_keyword_only_with_their_defaults_in_the_signature():
    import inspect
    for builder in scenes.SCENES.values():
        params = inspect.signature(builder).parameters.values()
        assert all(p.kind is inspect.Parameter.KEYWORD_ONLY and p.default is not inspect.Parameter.empty
                   for p in params), builder.__name__
    with pytest.raises(TypeError):
        periodic_drop(0.25)
    for builder in (scenes.sessile_drop, scenes.spreading_drop, scenes.hydrostatic_column):
        assert inspect.signature(builder).parameters["contact_line"].default == scenes.defaults.CONTACT_LINE


def test_a_float64_scene_without_x64_names_the_way_out():
    import jax
    jax.config.update("jax_enable_x64", False)
    try:
        with pytest.raises(ValueError, match=r"dtype='float64' needs JAX's 64-bit mode.*jax_enable_x64.*"
                                             r"JAX_ENABLE_X64=1.*dtype='float32'"):
            periodic_drop(dx=DX)
        assert periodic_drop(dx=DX, dtype="float32").state.position.dtype == jnp.float32
    finally:
        jax.config.update("jax_enable_x64", True)


# ----------------------------------------------------------------------------- builder values


@pytest.mark.parametrize("name, value", [
    ("dx", 0.0), ("dx", -0.05), ("rho_drop", 0.0), ("rho_ambient", -1.0), ("eta_drop", 0.0),
    ("eta_ambient", -0.1), ("dt", 0.0), ("dt", -1e-4), ("dt_factor", 0.0), ("sigma", -1.0),
    ("sigma", float("nan")), ("h_factor", 0.0), ("delta", 0.0), ("sound_speed", -3.0), ("chi", -1.0),
    ("chi_factor", -1.0), ("radius", 0.0), ("box", -1.0),
])
def test_non_positive_values_name_the_parameter(name, value):
    with pytest.raises(ValueError, match=name):
        periodic_drop(**dict({"dx": DX}, **{name: value}))


@pytest.mark.parametrize("name, value", [("dx", "abc"), ("sigma", "1"), ("rho_drop", [1, "a"]), ("dt", True)])
def test_values_of_the_wrong_type_name_the_parameter(name, value):
    with pytest.raises(TypeError, match=name):
        periodic_drop(**{name: value})


def test_bad_dtype_names_the_parameter():
    with pytest.raises(ValueError, match="dtype must be one of"):
        periodic_drop(dx=DX, dtype="float16")


def test_allow_unstable_dt_must_be_a_bool():
    with pytest.raises(TypeError, match="allow_unstable_dt"):
        periodic_drop(dx=DX, allow_unstable_dt="yes")


# ----------------------------------------------------------------------------- dt against the criteria


def test_dt_above_the_stability_criteria_is_refused(scene):
    stable = scene.scales.dt_stable
    with pytest.raises(ValueError, match=r"dt=.* exceeds the stable time step dt_stable = .*allow_unstable_dt=True") as e:
        periodic_drop(dx=DX, dt=2 * stable)
    assert f"{stable:.4g}" in str(e.value)  # the allowed range is stated
    with pytest.raises(ValueError, match="dt_factor=1.5"):
        periodic_drop(dx=DX, dt_factor=1.5)


def test_dt_at_the_criteria_and_the_opt_out_are_accepted(scene):
    stable = scene.scales.dt_stable
    assert float(periodic_drop(dx=DX, dt=stable).params.dt) == pytest.approx(stable)
    fast = periodic_drop(dx=DX, dt=20 * stable, allow_unstable_dt=True)
    assert float(fast.params.dt) == pytest.approx(20 * stable)
    assert fast.scales.allow_unstable_dt is True
    assert fast.info["kwargs"]["allow_unstable_dt"] is True  # so that a file's scene rebuilds the same


def test_simulate_refuses_a_dt_raised_after_building(scene):
    stable = scene.scales.dt_stable
    fast = scene.replace(params=scene.params.replace(dt=jnp.asarray(3 * stable)))
    with pytest.raises(ValueError, match=r"params.dt = .* exceeds the stable time step"):
        sphjax.simulate(fast, 1e-3)
    result = sphjax.simulate(fast, 3 * stable, allow_unstable_dt=True, progress=False)  # one step
    assert result.stats["steps"] == 1


# ----------------------------------------------------------------------------- σ


def test_negative_sigma_entry_is_named():
    sigma = sigma_matrix(2, False, sigma_12=-0.5)
    with pytest.raises(ValueError, match="sigma_12 must be a finite number >= 0"):
        _assemble(sigma=sigma)


def test_sigma_without_an_equilibrium_angle_is_refused():
    from sphjax.scenes import wetting  # the wetting builders check Young's law themselves
    with pytest.raises(ValueError, match="sigma_2w"):
        wetting.sessile_drop(sigma_12=1.0, sigma_1w=0.0, sigma_2w=1.5)


@pytest.mark.parametrize("value", ["nearest", "none", "S"])
def test_unknown_wall_treatment_names_the_choice_and_the_allowed_ones(value):
    from sphjax.scenes import wetting
    with pytest.raises(ValueError, match=f"contact_line must be one of .*'original', 'image', 'smooth_image'.* got '{value}'"):
        wetting.sessile_drop(dx=1 / 10, contact_line=value)


@pytest.mark.parametrize("name", ["wall_stress", "wall_pressure", "wall_average"])
def test_the_former_wall_switches_are_no_keywords(name):
    from sphjax.scenes import wetting
    with pytest.raises(TypeError, match=f"unexpected keyword argument '{name}'"):
        wetting.sessile_drop(dx=1 / 10, **{name: "S"})


# ----------------------------------------------------------------------------- particles (assemble)


def _assemble(position=None, phase=None, sigma=None, domain=None, **kw):
    """A small two-phase periodic box through `assemble` (what every builder ends with)."""
    x = lattice((0.0, 0.0), (0.5, 0.5), DX) if position is None else np.asarray(position)
    if phase is None:
        phase = (np.arange(len(x)) % 2).astype(np.int32)
    return assemble(name="box", kwargs={}, position=x, phase=phase, is_wall=np.zeros(len(x), bool),
                    domain=domain or Domain((0.0, 0.0), (0.5, 0.5), (True, True)), dx=DX, h_factor=1.0,
                    rho0=[1.0, 1.0], eta=[0.1, 0.1], sigma=sigma_matrix(2, False, sigma_12=1.0) if sigma is None else sigma,
                    gravity=(0.0, 0.0), length=0.25, **kw)


def test_assemble_accepts_a_lattice():
    scene = _assemble()
    assert scene.particles.n == 100 and scene.scales.velocity_scale > 0


@pytest.mark.parametrize("where", [(0.5, 0.2), (-0.01, 0.2), (0.2, 0.5), (0.2, 7.0)])
def test_particles_outside_the_box(where):
    x = lattice((0.0, 0.0), (0.5, 0.5), DX)
    x[3] = where  # x = hi on a periodic axis is outside [lo, hi) too
    with pytest.raises(ValueError, match=r"position: 1 particle\(s\) outside the box.*particle 3"):
        _assemble(position=x)


def test_non_finite_position():
    x = lattice((0.0, 0.0), (0.5, 0.5), DX)
    x[5, 1] = np.nan
    with pytest.raises(ValueError, match="position: particle 5 has a non-finite coordinate"):
        _assemble(position=x)


def test_overlapping_particles():
    x = lattice((0.0, 0.0), (0.5, 0.5), DX)
    x[7] = x[8] + (0.4 * DX, 0.0)  # closer than dx/2 to particle 8
    with pytest.raises(ValueError, match="position: particles (7 and 8|8 and 7) overlap"):
        _assemble(position=x)
    x = lattice((0.0, 0.0), (0.5, 0.5), DX)
    x[0] = x[1]  # exact duplicates
    with pytest.raises(ValueError, match="overlap"):
        _assemble(position=x)


def test_overlap_across_the_periodic_boundary():
    x = lattice((0.0, 0.0), (0.5, 0.5), DX)
    x[0, 0], x[-1, 0] = 0.001, 0.499  # 0.002 apart through the boundary (same y row needed)
    x[-1, 1] = x[0, 1]
    with pytest.raises(ValueError, match="overlap"):
        _assemble(position=x)


def test_empty_phase():
    x = lattice((0.0, 0.0), (0.5, 0.5), DX)
    with pytest.raises(ValueError, match="phase 2 is empty"):
        _assemble(position=x, phase=np.zeros(len(x), np.int32))
    with pytest.raises(ValueError, match="drop contains no particle"):
        periodic_drop(dx=DX, radius=0.01)


def test_bad_phase_values_and_types():
    x = lattice((0.0, 0.0), (0.5, 0.5), DX)
    with pytest.raises(ValueError, match="phase of fluid particles must lie in 0..1"):
        _assemble(position=x, phase=np.full(len(x), 5, np.int32))
    with pytest.raises(TypeError, match="phase must be an integer array"):
        _assemble(position=x, phase=(np.arange(len(x)) % 2).astype(float))


def test_position_shape():
    with pytest.raises(ValueError, match=r"position must have shape \[100, 2\]"):
        _assemble(position=lattice((0.0, 0.0), (0.5, 0.5), DX)[:, :1], phase=(np.arange(100) % 2).astype(np.int32))


# ----------------------------------------------------------------------------- what simulate is given


def _with_state(scene, **fields):
    return scene.replace(state=scene.state.replace(**fields))


@pytest.mark.parametrize("make, error, needle", [
    (lambda s: _with_state(s, position=s.state.position[:-1]), ValueError, r"state.position must have shape \[400, 2\]"),
    (lambda s: _with_state(s, velocity=jnp.zeros((400, 3))), ValueError, r"state.velocity must have shape \[400, 2\]"),
    (lambda s: _with_state(s, density=s.state.density[:, None]), ValueError, "state.density must have shape"),
    (lambda s: _with_state(s, time=jnp.zeros(1)), ValueError, "state.time must have shape"),
    (lambda s: _with_state(s, density=s.state.density.astype(jnp.float32)), TypeError, "state.density has dtype float32"),
    (lambda s: _with_state(s, position=jnp.zeros((400, 2), jnp.int32)), TypeError, "state.position must be a floating"),
    (lambda s: s.replace(params=s.params.replace(sigma=jnp.zeros((2, 2)))), ValueError, r"params.sigma must have shape \[3, 3\]"),
    (lambda s: s.replace(params=s.params.replace(rho0=jnp.ones(3))), ValueError, r"params.rho0 must have shape \[2\]"),
    (lambda s: s.replace(params=s.params.replace(gravity=jnp.zeros(3))), ValueError, "params.gravity must have shape"),
    (lambda s: s.replace(params=s.params.replace(eta=jnp.asarray([0.1, -0.1]))), ValueError, "params.eta must be > 0"),
    (lambda s: s.replace(params=s.params.replace(rho0=jnp.asarray([1.0, 0.0]))), ValueError, "params.rho0 must be > 0"),
    (lambda s: s.replace(params=s.params.replace(chi=jnp.asarray(-1.0))), ValueError, "params.chi"),
    (lambda s: s.replace(params=s.params.replace(sigma_12=-1.0)), ValueError, "params.sigma: sigma_12 must be"),
    (lambda s: s.replace(params=s.params.replace(sigma=s.params.sigma.at[0, 1].set(2.0))), ValueError,
     "params.sigma must be symmetric"),
    (lambda s: s.replace(particles=s.particles.replace(phase=s.particles.phase.astype(jnp.float64))),
     TypeError, "phase must be an integer array"),
    (lambda s: s.replace(particles=s.particles.replace(wall_ids=jnp.arange(3))), ValueError,
     "particles.wall_ids must be the indices of the wall particles"),
    (lambda s: "not a scene", TypeError, "scene must be a sphjax Scene"),
])
def test_simulate_checks_its_inputs(scene, make, error, needle):
    with pytest.raises(error, match=needle):
        sphjax.simulate(make(scene), 0.01)


@pytest.mark.parametrize("kwargs, error, needle", [
    (dict(t_end=0.0), ValueError, "t_end must lie in"), (dict(t_end=-1.0), ValueError, "t_end"),
    (dict(t_end="1"), TypeError, "t_end must be a number"), (dict(n_records=0), ValueError, "n_records"),
    (dict(n_records=2.5), TypeError, "n_records must be an integer"), (dict(record_every=0.0), ValueError, "record_every"),
    (dict(snapshot_every=0), ValueError, "snapshot_every"), (dict(max_density_error=0.0), ValueError, "max_density_error"),
    (dict(observables={"x": 3}), TypeError, r"observables\['x'\]"), (dict(out=3), TypeError, "out must be a path"),
])
def test_simulate_checks_its_arguments(scene, kwargs, error, needle):
    kwargs = dict(dict(t_end=0.01), **kwargs)
    with pytest.raises(error, match=needle):
        sphjax.simulate(scene, **kwargs)


def test_initial_state_is_checked(scene):
    bad = scene.state.replace(position=scene.state.position[:10])
    with pytest.raises(ValueError, match="initial_state.position must have shape"):
        sphjax.simulate(scene, 0.01, initial_state=bad)


def test_failure_limits_are_checked():
    from sphjax.failures import Limits
    for kw, needle in ((dict(max_density_error=-1.0), "max_density_error"), (dict(ke_factor=1.0), "ke_factor"),
                       (dict(wall_margin=-0.1), "wall_margin")):
        with pytest.raises(ValueError, match=needle):
            Limits(**kw)


def test_model_dict_round_trip_and_the_former_switches():
    import dataclasses
    from sphjax.model import Model
    wall = scenes.sessile_drop(dx=1 / 10).model
    for model in (wall, periodic_drop(dx=DX).model, wall.replace(contact_line="image")):
        assert Model.from_dict(model.to_dict()) == model
    old = dict(dataclasses.asdict(wall), wall_stress="S", wall_pressure="traction", wall_average="mirror", gamma=7.0)
    assert Model.from_dict(old) == wall
    assert Model.from_dict(dict(old, contact_line="none", wall_stress="B", wall_average="shepard")).contact_line == "original"
    with pytest.raises(ValueError, match="wall_stress='S', wall_average='shepard'.* no longer a wall treatment"):
        Model.from_dict(dict(old, wall_average="shepard"))
    periodic = dict(dataclasses.asdict(periodic_drop(dx=DX).model), contact_line="none", no_slip=True, wall_stress="S")
    assert Model.from_dict(periodic) == periodic_drop(dx=DX).model
