"""sphjax: differentiable multi-phase SPH for surface tension and contact lines (JAX).

    import jax
    jax.config.update("jax_enable_x64", True)  # the scenes are float64 unless dtype="float32"
    import sphjax
    scene = sphjax.scenes.periodic_drop(radius=0.25, dx=1/40)
    result = sphjax.simulate(scene, t_end=1.0)

Importing sphjax changes no JAX setting: float64 scenes need 64-bit mode, which the user
switches on (above, or JAX_ENABLE_X64=1); building one without it raises a ValueError.
"""
from . import failures, geometry, io, observables, scenes, theory
from .derivatives import calibrate, linear_modes, sensitivity, sweep
from .engine import Result, SimulationError, resume, simulate
from .model import Domain, Model, Params, Particles, Scene, State
from .scenes import scene_from_geometry

__version__ = "0.1.0"
__all__ = ["Domain", "Model", "Params", "Particles", "Scene", "State", "Result", "SimulationError",
           "simulate", "resume", "scene_from_geometry", "sweep", "sensitivity", "calibrate", "linear_modes", "scenes", "observables",
           "theory", "failures", "geometry", "io", "__version__"]
