"""sphjax imports jax-md's partition module without the rest of jax-md (`neighbours._import_partition`)."""
import subprocess
import sys

import pytest

CHECK = """
import sys
import sphjax
assert "jax_md.partition" in sys.modules
heavy = [m for m in ("jax_md.rigid_body", "jax_md.energy", "jax_md.nn") if m in sys.modules]
assert not heavy, heavy
import jax_md
assert jax_md.energy.__name__ == "jax_md.energy"      # other submodules load when first read
assert jax_md.partition is sys.modules["jax_md.partition"]
try:
    jax_md.no_such_module
except AttributeError:
    pass
else:
    raise AssertionError("a missing attribute must raise AttributeError")
"""

AFTER_JAX_MD = """
import jax_md, sys
real = sys.modules["jax_md"]
import sphjax
assert sys.modules["jax_md"] is real and sphjax.neighbours.partition is jax_md.partition
"""


def test_import_loads_only_the_partition_module_of_jax_md():
    subprocess.run([sys.executable, "-c", CHECK], check=True)


@pytest.mark.slow
def test_a_jax_md_imported_first_is_used_as_it_is():
    subprocess.run([sys.executable, "-c", AFTER_JAX_MD], check=True)


def test_a_box_too_small_for_a_cell_list_gives_an_int32_list_without_a_warning():
    """Under three cutoffs wide, jax-md lists candidates without a cell list, as int64 under x64;
    they must reach its int32 list as int32 (JAX warns now and will refuse later), and the list
    must list every pair within the cutoff."""
    import warnings

    import jax.numpy as jnp
    import numpy as np

    from sphjax.model import Domain, Model  # importing sphjax enables x64, where the candidates are int64
    from sphjax.neighbours import NeighbourSearch

    dx, n_side = 0.05, 8  # box 0.4 < 3 cutoffs (0.45): no cell list
    model = Model(dim=2, n_phases=1, dx=dx, h=dx, domain=Domain((0.0, 0.0), (n_side * dx,) * 2, (True, True)))
    grid = (np.arange(n_side) + 0.5) * dx
    x = np.stack(np.meshgrid(grid, grid, indexing="ij"), -1).reshape(-1, 2)
    x = x + np.random.default_rng(0).uniform(-0.2, 0.2, x.shape) * dx
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        nbrs = NeighbourSearch(model).allocate(jnp.asarray(x))
    assert nbrs.idx.dtype == np.int32
    d = x[:, None] - x[None]
    d -= n_side * dx * np.round(d / (n_side * dx))
    expected = (np.linalg.norm(d, axis=-1) < model.cutoff) & ~np.eye(len(x), dtype=bool)
    listed = np.zeros_like(expected)
    idx = np.asarray(nbrs.idx)
    rows = np.repeat(np.arange(len(x)), idx.shape[1])
    keep = idx.ravel() < len(x)
    listed[rows[keep], idx.ravel()[keep]] = True
    assert np.array_equal(listed & expected, expected)  # every pair within the cutoff is listed
