"""Neighbours: the one place that knows jax-md's partition API and the pair format.

Pairs are held in jax-md's Dense format, ``idx[N, K]`` with padding index N. Every physics
term reads pairs through `Pairs` (built once per force evaluation by `pair_geometry`) and
reduces them with `Pairs.sum`, so switching the pair format is a change in this file only.
"""
from __future__ import annotations

import dataclasses
import functools
import importlib
import importlib.util
import sys
import types

import jax
import jax.numpy as jnp
import numpy as np

from .kernels import kernel_functions
from .model import Domain, Model


def _import_partition():
    """``jax_md.partition`` without running jax-md's package ``__init__``.

    That ``__init__`` imports every jax-md module; ``rigid_body``, ``energy`` and ``nn`` take
    ~10 s of a 2-core machine's time, which every process that imports sphjax (a run, a notebook
    kernel, a test subprocess) would pay for a module it never uses (partition itself: 0.1 s).
    If jax-md is not imported yet, ``jax_md`` is registered as a plain package module on jax-md's
    own directory, so its submodules import as usual; any other submodule is imported the first
    time it is read as an attribute (``import jax_md; jax_md.energy`` still works).
    """
    if "jax_md" not in sys.modules:
        spec = importlib.util.find_spec("jax_md")
        if spec is None:
            raise ImportError("sphjax needs jax-md (pip install jax-md)")
        package = types.ModuleType("jax_md")
        package.__spec__, package.__file__ = spec, spec.origin
        package.__path__ = list(spec.submodule_search_locations)

        def submodule(name):
            if not name.startswith("_"):
                try:
                    return importlib.import_module(f"jax_md.{name}")
                except ModuleNotFoundError as missing:
                    if missing.name != f"jax_md.{name}":
                        raise
            raise AttributeError(f"module 'jax_md' has no attribute {name!r}")

        package.__getattr__ = submodule
        sys.modules["jax_md"] = package
    return importlib.import_module("jax_md.partition")


partition = _import_partition()


def displacement_fn(domain: Domain):
    """x_a − x_b with the minimum-image convention on periodic axes only.

    The box is held as NumPy constants, not jax arrays: a function made while JAX traces (the
    first `NeighbourSearch.update` inside a jit) would otherwise keep a tracer and leak it into
    every later trace that reuses the cached neighbour-list functions."""
    length = np.asarray(domain.length)
    periodic = np.asarray(domain.periodic)

    def displacement(ra, rb, **unused_kwargs):  # jax-md passes keyword arguments through
        d = ra - rb
        box = length.astype(d.dtype)
        return jnp.where(periodic, d - box * jnp.round(d / box), d)

    return displacement


def shift_fn(domain: Domain):
    """x + dx, wrapped back into [lo, hi) on periodic axes."""
    lo, length = np.asarray(domain.lo), np.asarray(domain.length)
    periodic = np.asarray(domain.periodic)

    def shift(x, dx):
        y = x + dx
        origin, box = lo.astype(y.dtype), length.astype(y.dtype)
        return jnp.where(periodic, origin + jnp.mod(y - origin, box), y)

    return shift


def _int32_candidates(idx):
    """The candidate indices as int32, the dtype of the list jax-md writes them into. Without a
    cell list (a box under three cutoffs wide) jax-md's candidates are ``arange(N)``, int64 with
    x64 enabled, and its pruning scatters them into an int32 array: a FutureWarning in JAX 0.10
    that later JAX releases make an error."""
    return idx.astype(jnp.int32)


@dataclasses.dataclass(frozen=True)
class NeighbourSearch:
    """jax-md's neighbour-list functions for a model; positions are taken relative to lo."""

    model: Model
    capacity_multiplier: float = 1.25

    @functools.cached_property
    def _fns(self):
        m = self.model
        return partition.neighbor_list(
            displacement_fn(m.domain),
            np.asarray(m.domain.length),
            r_cutoff=m.cutoff,
            dr_threshold=m.skin * m.dx,
            capacity_multiplier=self.capacity_multiplier,
            format=partition.Dense,
            custom_mask_function=_int32_candidates,
        )

    def _local(self, position):
        return position - jnp.asarray(self.model.domain.lo, dtype=position.dtype)

    def allocate(self, position, extra_capacity: int = 0):
        """Build a new list on the host (not jittable: its capacity is a Python int).

        jax-md gives every allocation a fresh cell-list closure, a static field of the list,
        which would make every jitted function taking the list recompile. The closure depends
        only on the box, the cell size and the capacity multiplier, all fixed by the model, so
        the first one is reused: lists of equal capacities then share compiled code.
        """
        nbrs = self._fns.allocate(self._local(position), extra_capacity=extra_capacity)
        if nbrs.cell_list_fn is not None:
            first = self.__dict__.setdefault("_cell_list_fn", nbrs.cell_list_fn)
            nbrs = dataclasses.replace(nbrs, cell_list_fn=first)
        return nbrs

    def update(self, position, nbrs):
        """Jittable update; rebuilds only once a particle moved more than skin/2."""
        return self._fns.update(self._local(position), nbrs)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class Pairs:
    """Geometry of all neighbour pairs (i, j) for one force evaluation.

    idx ``[N, K]`` neighbour index j (N = padding); listed ``[N, K]`` marks real list entries
    (which reach out to cutoff + skin), mask those inside the cutoff; x_ij ``[N, K, d]`` and
    r ``[N, K]`` are set for listed pairs; w = W(r_ij), f = F(r_ij) = (1/r) dW/dr so that
    ∇_i W_ij = f x_ij, both zero outside the mask.
    """

    idx: jax.Array
    listed: jax.Array
    mask: jax.Array
    x_ij: jax.Array
    r: jax.Array
    w: jax.Array
    f: jax.Array

    def gather(self, a):
        """Value of per-particle array ``a`` at each neighbour j: ``[N, K, ...]``."""
        return a[self.idx]

    def sum(self, a):
        """Σ_j a_ij over the neighbours of each i (``a`` is ``[N, K, ...]``, already masked)."""
        return jnp.sum(a, axis=1)

    def rows(self, ids) -> "Pairs":
        """The pairs of particles ``ids`` only (``[M, K]`` fields; j still indexes all N)."""
        return jax.tree.map(lambda a: a[ids], self)

    def replace_f(self, f) -> "Pairs":
        return dataclasses.replace(self, f=f)

    def grad_w(self):
        """∇_i W_ij = F_ij x_ij, ``[N, K, d]``."""
        return self.f[..., None] * self.x_ij


def safe_sqrt(r2):
    """√r² with the derivative 0, not NaN, where r² = 0 (a padding pair, a particle on the point
    it is measured from): the kernels' W'(0) = 0 makes that the right value."""
    nonzero = r2 > 0
    return jnp.where(nonzero, jnp.sqrt(jnp.where(nonzero, r2, 1.0)), 0.0)


def pair_geometry(position, nbrs, model: Model) -> Pairs:
    """Pair vectors, distances and kernel values for the current neighbour list."""
    idx = nbrs.idx
    n = position.shape[0]
    listed = idx < n
    disp = displacement_fn(model.domain)
    x_ij = jnp.where(listed[..., None], disp(position[:, None, :], position[idx]), 0.0)
    r = safe_sqrt(jnp.sum(x_ij**2, axis=-1))
    mask = listed & (r < model.cutoff)
    kernel_w, kernel_f, _ = kernel_functions(model.kernel)
    w = jnp.where(mask, kernel_w(r, model.h, model.dim), 0.0)
    f = jnp.where(mask, kernel_f(r, model.h, model.dim), 0.0)
    return Pairs(idx=idx, listed=listed, mask=mask, x_ij=x_ij, r=r, w=w, f=f)
