"""HDF5 output of runs, with an XDMF sidecar for ParaView, and reading runs back.

The files (`io.files`: opening with retries, versions, JSON), the writer (`io.writer`) and the
reader (`io.reader`); every public name is importable from ``sphjax.io``.

    write_result("drop.h5", result)          # one call, after a run
    w = ResultWriter("drop.h5", scene)        # or chunk by chunk, during a run
    w.append(history_row, state); ...; w.close()
    data = read_result("drop.h5")             # numpy arrays
    scene = scene_from_file("drop.h5")        # the initial scene, from the file alone
    state = last_state("drop.h5")

File layout::

    /scene        attrs: name, kwargs (JSON), model (JSON), walls (JSON: the solid's
                         `geometry.Shape.as_dict`, null without walls; older files hold
                         {"planes": [...]}, which `geometry.from_dict` reads as a union of
                         planes), scales (JSON: `model.Scales.as_dict`), observables
                         (JSON: the names of the shape observables), info (JSON: its
                         JSON-able entries), stats (JSON),
                         sphjax_version, jax_version, versions (JSON: python, sphjax, jax,
                         jaxlib, jax_md, numpy, h5py), platform (JSON), seed (JSON null:
                         sphjax uses no random numbers), randomness, run (JSON: the plan of
                         `simulate`), status ("running", "finished", "failed", "interrupted"),
                         failure (JSON, when failed);  datasets /scene/params/<field> and
                         /scene/state/<field>: the initial `Params` and `State`
    /particles    every `Particles` field (phase, mass, is_wall, wall_ids, wall_mirror, wall_weight;
                  files before wall weights lack wall_weight, read back as ones)
    /history      one resizable dataset per history key, one row per record
    /snapshots/000000 ...  position, velocity, acceleration, density, pressure, phase;
                  attrs time (and step, record when written by `simulate`)
    /checkpoint   slot0, slot1: the state at the end of the latest chunk and its neighbour
                  list (idx, reference position, capacities) with the loop counters; attr
                  current names the valid slot. Written by `simulate(out=...)` after every
                  chunk, alternating slots so that a run killed while writing one keeps the
                  other; `sphjax.engine.resume` continues from it bit for bit.

Crash safety: the file is open only while something is written, and is flushed and closed
after every chunk, so another process can read it between chunks and a killed run leaves a
readable file up to its last chunk. HDF5 locks a file while it is open: a reader holding it
open makes the writer wait (`ResultWriter` retries for up to ``OPEN_TIMEOUT`` seconds), and a
reader may get an OSError while the writer has it open — retry.

The sidecar ``<path>.xdmf`` is a temporal collection of Polyvertex grids that points into the
.h5 file (by its base name, so keep the two files side by side).
"""
from .files import OPEN_TIMEOUT, STATE_FIELDS, platform_info, versions
from .reader import (last_state, read_checkpoint, read_history, read_result, read_result_meta, read_snapshot,
                     scene_from_file)
from .writer import ResultWriter, write_result, write_xdmf

__all__ = ["OPEN_TIMEOUT", "STATE_FIELDS", "ResultWriter", "last_state", "platform_info", "read_checkpoint",
           "read_history", "read_result", "read_result_meta", "read_snapshot", "scene_from_file", "versions",
           "write_result", "write_xdmf"]
