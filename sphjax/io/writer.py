"""Writing a run into one HDF5 file, after the run (`write_result`) or chunk by chunk during it
(`ResultWriter`), and its XDMF sidecar (`write_xdmf`); the layout is in `sphjax.io`."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import h5py
import jax
import numpy as np

from .. import xdmf
from ..model import Scene, State
from .files import STATE_FIELDS, is_jsonable, open_file, platform_info, to_json, versions

RANDOMNESS = "none: sphjax uses no random numbers (lattice starts, deterministic steps), so no seed"


def _info_json(info: dict) -> str:
    """The JSON-able part of a scene's ``info`` (entries holding functions or objects are left out)."""
    return to_json({k: v for k, v in info.items() if is_jsonable(v)})


def _write_arrays(g: h5py.Group, obj):
    """One dataset per field of the dataclass of arrays ``obj`` (a State, Particles or Params)."""
    for field in dataclasses.fields(obj):
        g.create_dataset(field.name, data=np.asarray(getattr(obj, field.name)))


def _write_scene(f: h5py.File, scene: Scene):
    """The /scene group (metadata; what `scene_from_file` rebuilds the scene from: the initial
    State and the Params as datasets, the Model, walls, scales and observables as JSON) and the
    /particles group (every `Particles` field)."""
    import sphjax
    g = f.create_group("scene")
    g.attrs["name"] = scene.name
    g.attrs["kwargs"] = to_json(scene.info.get("kwargs", {}))
    g.attrs["model"] = to_json(dataclasses.asdict(scene.model))
    g.attrs["walls"] = to_json(None if scene.walls is None else scene.walls.as_dict())
    g.attrs["scales"] = to_json(None if scene.scales is None else scene.scales.as_dict())
    g.attrs["observables"] = to_json(list(scene.observables))
    g.attrs["info"] = _info_json(scene.info)
    g.attrs["stats"] = "{}"
    g.attrs["sphjax_version"] = sphjax.__version__
    g.attrs["jax_version"] = jax.__version__
    g.attrs["versions"] = to_json(versions())
    g.attrs["platform"] = to_json(platform_info())
    g.attrs["seed"] = "null"
    g.attrs["randomness"] = RANDOMNESS
    g.attrs["status"] = "finished"
    _write_arrays(g.create_group("params"), scene.params)
    _write_arrays(g.create_group("state"), scene.state)
    _write_arrays(f.create_group("particles"), scene.particles)


class ResultWriter:
    """Write a run into one HDF5 file chunk by chunk.

    The file is opened only while writing: after each `append` it is flushed and closed, so
    another process may read it at any time (and nothing is lost if the run dies).
    History datasets are created, resizable, from the first row's keys and shapes.

    ``run`` (a dict, stored as JSON in /scene attrs) is the plan of a `simulate` run; a writer
    given one starts with status "running". `ResultWriter.reopen` continues an existing file.
    """

    def __init__(self, path, scene: Scene, run: dict | None = None, *, _reopen: bool = False):
        self.path = Path(path)
        self.scene = scene
        self._file: h5py.File | None = None
        if _reopen:
            return
        self._file = open_file(self.path, "w")
        _write_scene(self._file, scene)
        if run is not None:
            self._file["scene"].attrs["run"] = to_json(run)
            self._file["scene"].attrs["status"] = "running"
        self._file.create_group("history")
        self._file.create_group("snapshots")
        self.n_rows = 0
        self.n_snapshots = 0
        self.flush()

    @classmethod
    def reopen(cls, path, scene: Scene, n_rows: int, n_snapshots: int, run: dict | None = None) -> "ResultWriter":
        """Continue writing ``path``: keep its first ``n_rows`` history rows and ``n_snapshots``
        snapshots (what a checkpoint saw), drop later ones (written after the checkpoint by a run
        that then died), set status "running" and, if given, the new ``run`` plan."""
        w = cls(path, scene, _reopen=True)
        f = w._open()
        hist = f["history"]
        for key in hist:
            if hist[key].shape[0] > n_rows:
                hist[key].resize(n_rows, axis=0)
        snaps = f["snapshots"]
        for key in sorted(snaps):
            if int(key) >= n_snapshots:
                del snaps[key]
        f["scene"].attrs["status"] = "running"
        if "failure" in f["scene"].attrs:
            del f["scene"].attrs["failure"]
        if run is not None:
            f["scene"].attrs["run"] = to_json(run)
        w.n_rows, w.n_snapshots = n_rows, n_snapshots
        w.flush()
        return w

    def _open(self) -> h5py.File:
        if self._file is None:
            self._file = open_file(self.path, "a")
        return self._file

    def append_rows(self, history: dict):
        """Append a block of history rows ``{key: array [n, ...]}`` (all keys, same n)."""
        hist = self._open()["history"]
        blocks = {k: np.asarray(v) for k, v in history.items()}
        lengths = {v.shape[0] for v in blocks.values()}
        if len(lengths) != 1:
            raise ValueError(f"history blocks of different lengths: {sorted(lengths)}")
        if self.n_rows and set(blocks) != set(hist):
            raise ValueError(f"history keys {sorted(blocks)} differ from the file's {sorted(hist)}")
        n = lengths.pop()
        for key, block in blocks.items():
            if key not in hist:
                hist.create_dataset(key, shape=(0,) + block.shape[1:], maxshape=(None,) + block.shape[1:],
                                    dtype=block.dtype, chunks=True)
            ds = hist[key]
            ds.resize(self.n_rows + n, axis=0)
            ds[self.n_rows:] = block
        self.n_rows += n

    def add_snapshot(self, state: State, **attrs):
        """Store ``state`` (acceleration included) as the next /snapshots/NNNNNN group; extra
        ``attrs`` (e.g. step, record) are stored as group attributes."""
        g = self._open()["snapshots"].create_group(f"{self.n_snapshots:06d}")
        for name in STATE_FIELDS:
            g.create_dataset(name, data=np.asarray(getattr(state, name)))
        g.create_dataset("phase", data=np.asarray(self.scene.particles.phase))
        g.attrs["time"] = float(state.time)
        for key, value in attrs.items():
            g.attrs[key] = value
        self.n_snapshots += 1

    def write_checkpoint(self, state: State, nbrs, meta: dict):
        """Store the loop state of `simulate` after a chunk: ``state`` (with its exact time), the
        neighbour list ``nbrs`` (jax-md NeighborList) and the counters ``meta`` (JSON).

        Two slots alternate: the data go into the slot not in use, the file is closed, and only
        then is /checkpoint's ``current`` attribute switched to it (and the file closed again).
        """
        f = self._open()
        cp = f.require_group("checkpoint")
        current = int(cp.attrs.get("current", 1))
        slot = cp.require_group(f"slot{1 - current}")
        arrays = {name: np.asarray(getattr(state, name)) for name in STATE_FIELDS}
        arrays["time"] = np.asarray(state.time)
        arrays["nbr_idx"] = np.asarray(nbrs.idx)
        arrays["nbr_reference_position"] = np.asarray(nbrs.reference_position)
        for name, a in arrays.items():
            if name in slot and (slot[name].shape != a.shape or slot[name].dtype != a.dtype):
                del slot[name]
            if name in slot:
                slot[name][...] = a
            else:
                slot.create_dataset(name, data=a)
        slot.attrs["meta"] = to_json(meta)
        slot.attrs["nbr_max_occupancy"] = int(nbrs.max_occupancy)
        slot.attrs["nbr_cell_list_capacity"] = -1 if nbrs.cell_list_capacity is None else int(nbrs.cell_list_capacity)
        self.flush()
        self._open()["checkpoint"].attrs["current"] = 1 - current
        self.flush()

    def set_stats(self, stats: dict):
        """Store run statistics (steps, wall time, ...) as JSON in /scene attrs."""
        self._open()["scene"].attrs["stats"] = to_json(stats)

    def set_status(self, status: str, failure: dict | None = None):
        """Store the run's status ("running", "finished", "failed", "interrupted") and, for a
        failed run, what failed (JSON in attr ``failure``)."""
        attrs = self._open()["scene"].attrs
        attrs["status"] = status
        if failure is not None:
            attrs["failure"] = to_json(failure)

    def append(self, history_row: dict, state: State | None = None):
        """Append one history row (scalars or arrays per key), optionally a snapshot; flush."""
        self.append_rows({k: np.asarray(v)[None] for k, v in history_row.items()})
        if state is not None:
            self.add_snapshot(state)
        self.flush()

    def flush(self):
        """Write everything to disk and release the file (reopened by the next write)."""
        if self._file is not None:
            self._file.flush()
            self._file.close()
            self._file = None

    def close(self):
        """Flush and write the XDMF sidecar."""
        self.flush()
        write_xdmf(self.path)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def write_result(path, result, snapshots=None):
    """Write a `Result` (scene, history, stats) and snapshots: the states in ``snapshots``
    (if any) followed by the final state, which is skipped only if the last given state is
    at the same time. Also writes the XDMF sidecar. Returns the path."""
    states = list(snapshots or [])
    if not states or float(states[-1].time) != float(result.state.time):
        states.append(result.state)
    writer = ResultWriter(path, result.scene)
    if result.history:
        writer.append_rows(result.history)
    for s in states:
        writer.add_snapshot(s)
    writer.set_stats(result.stats)
    writer.close()
    return Path(path)


# ----------------------------------------------------------------------------- XDMF


def write_xdmf(path) -> Path:
    """Write ``<path>.xdmf`` describing the snapshots of HDF5 file ``path`` (`sphjax.xdmf`); return its path."""
    path = Path(path)
    with open_file(path, "r") as f:
        text = xdmf.describe_snapshots(f, path.name)
    out = path.with_suffix(".xdmf")
    out.write_text(text)
    return out
