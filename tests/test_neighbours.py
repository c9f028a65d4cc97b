"""sphjax imports jax-md's partition module without the rest of jax-md (`neighbours._import_partition`)."""
import subprocess
import sys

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


def test_a_jax_md_imported_first_is_used_as_it_is():
    subprocess.run([sys.executable, "-c", AFTER_JAX_MD], check=True)
