"""Suite-wide set-up.

float64 for every test: the scene builders default to ``dtype="float64"``, which needs JAX's
x64 mode, and `import sphjax` does not switch it on (a library must not change a process-wide
setting its user did not ask for). It is switched on here, before any test module imports
sphjax or builds an array. A test of float32 passes ``dtype="float32"`` to its builder.

The ``slow`` marker (pyproject.toml) tags tests that take more than ~10 s on two cores:
``python -m pytest -q`` runs everything, ``python -m pytest -q -m "not slow"`` the fast subset.
"""
import jax

jax.config.update("jax_enable_x64", True)
