"""sphjax: differentiable multi-phase SPH for surface tension and contact lines (JAX).

    import sphjax
    scene = sphjax.scenes.periodic_drop(radius=0.25, dx=1/40)
    result = sphjax.simulate(scene, t_end=1.0)
"""
import jax

jax.config.update("jax_enable_x64", True)  # float64 available; each scene picks its dtype

from . import failures, io, observables, scenes, theory  # noqa: E402
from .derivatives import calibrate, linear_modes, sensitivity, sweep  # noqa: E402
from .engine import Result, SimulationError, resume, simulate  # noqa: E402
from .model import Domain, Model, Params, Particles, Scene, State  # noqa: E402

__version__ = "0.1.0"
__all__ = ["Domain", "Model", "Params", "Particles", "Scene", "State", "Result", "SimulationError",
           "simulate", "resume", "sweep", "sensitivity", "calibrate", "linear_modes", "scenes", "observables",
           "theory", "failures", "io", "__version__"]
