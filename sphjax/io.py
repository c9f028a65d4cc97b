"""HDF5 output of runs, with an XDMF sidecar for ParaView, and reading runs back.

    write_result("drop.h5", result)          # one call, after a run
    w = ResultWriter("drop.h5", scene)        # or chunk by chunk, during a run
    w.append(history_row, state); ...; w.close()
    data = read_result("drop.h5")             # numpy arrays
    scene = scene_from_file("drop.h5")        # rebuilt from the stored builder name + kwargs
    state = last_state("drop.h5")

File layout::

    /scene        attrs: name, kwargs (JSON), model (JSON), info (JSON), stats (JSON),
                         sphjax_version, jax_version, versions (JSON: python, sphjax, jax,
                         jaxlib, jax_md, numpy, h5py), platform (JSON), seed (JSON null:
                         sphjax uses no random numbers), randomness, run (JSON: the plan of
                         `simulate`), status ("running", "finished", "failed", "interrupted"),
                         failure (JSON, when failed);  datasets /scene/params/<field>
    /particles    phase, mass, is_wall
    /history      one resizable dataset per history key, one row per record
    /snapshots/000000 ...  position, velocity, acceleration, density, pressure, phase;
                  attrs time (and step, record when written by `simulate`)
    /checkpoint   slot0, slot1: the state at the end of the latest chunk and its neighbour
                  list (idx, reference position, capacities) with the loop counters; attr
                  current names the valid slot. Written by `simulate(out=...)` after every
                  chunk, alternating slots so that a run killed while writing one keeps the
                  other; `sphjax.simulate.resume` continues from it bit for bit.

Crash safety: the file is open only while something is written, and is flushed and closed
after every chunk, so another process can read it between chunks and a killed run leaves a
readable file up to its last chunk. HDF5 locks a file while it is open: a reader holding it
open makes the writer wait (`ResultWriter` retries for up to ``OPEN_TIMEOUT`` seconds), and a
reader may get an OSError while the writer has it open — retry.

The sidecar ``<path>.xdmf`` is a temporal collection of Polyvertex grids that points into the
.h5 file (by its base name, so keep the two files side by side).
"""
from __future__ import annotations

import dataclasses
import importlib.metadata
import json
import platform
import sys
import time as _time
import warnings
from pathlib import Path

import h5py
import jax
import jax.numpy as jnp
import numpy as np

from . import xdmf
from .model import Params, Scene, State

SNAPSHOT_FIELDS = ("position", "velocity", "density", "pressure")  # what `last_state` reads
STATE_FIELDS = ("position", "velocity", "acceleration", "density", "pressure")
OPEN_TIMEOUT = 60.0  # seconds the writer waits for a file another process holds open
RANDOMNESS = "none: sphjax uses no random numbers (lattice starts, deterministic steps), so no seed"


def _open_file(path, mode: str, timeout: float = OPEN_TIMEOUT) -> h5py.File:
    """``h5py.File(path, mode)``, retrying while another process holds the file's lock."""
    deadline = _time.monotonic() + timeout
    delay = 0.01
    while True:
        try:
            return h5py.File(path, mode)
        except OSError as e:  # retry only HDF5's "unable to lock file" (another process has it open)
            if "lock" not in str(e).lower() or _time.monotonic() > deadline:
                raise
            _time.sleep(delay)
            delay = min(2 * delay, 0.5)


def versions() -> dict:
    """Versions of Python and the packages a run depends on."""
    import jaxlib
    import sphjax
    return {"python": sys.version.split()[0], "sphjax": sphjax.__version__, "jax": jax.__version__,
            "jaxlib": jaxlib.__version__, "jax_md": importlib.metadata.version("jax-md"),
            "numpy": np.__version__, "h5py": h5py.__version__}


def platform_info() -> dict:
    """Where the run ran (reproducibility is bit for bit only on the same machine and backend)."""
    try:
        device = str(jax.devices()[0].device_kind)
    except Exception:  # noqa: BLE001 - informational only
        device = "unknown"
    return {"system": platform.system(), "machine": platform.machine(), "node": platform.node(),
            "jax_backend": jax.default_backend(), "device": device,
            "x64": bool(jax.config.read("jax_enable_x64"))}


def _to_json(obj) -> str:
    """JSON text of ``obj``; numpy values become lists/floats, anything else its ``repr``."""
    def default(o):
        if isinstance(o, (np.ndarray, np.generic, jax.Array)):
            return np.asarray(o).tolist()
        return repr(o)
    return json.dumps(obj, default=default)


def _info_json(info: dict) -> str:
    """The JSON-friendly part of a scene's ``info`` (callables such as observables are dropped)."""
    return _to_json({k: v for k, v in info.items() if not callable(v) and k != "observables"})


def _model_dict(model) -> dict:
    """The `Model` fields (domain included) as plain JSON-compatible values."""
    return json.loads(_to_json(dataclasses.asdict(model)))


def _write_scene(f: h5py.File, scene: Scene):
    """The /scene group (metadata, Params) and the /particles group."""
    import sphjax
    g = f.create_group("scene")
    g.attrs["name"] = scene.info.get("name", "scene")
    g.attrs["kwargs"] = _to_json(scene.info.get("kwargs", {}))
    g.attrs["model"] = _to_json(dataclasses.asdict(scene.model))
    g.attrs["info"] = _info_json(scene.info)
    g.attrs["stats"] = "{}"
    g.attrs["sphjax_version"] = sphjax.__version__
    g.attrs["jax_version"] = jax.__version__
    g.attrs["versions"] = _to_json(versions())
    g.attrs["platform"] = _to_json(platform_info())
    g.attrs["seed"] = "null"
    g.attrs["randomness"] = RANDOMNESS
    g.attrs["status"] = "finished"
    p = g.create_group("params")
    for field in dataclasses.fields(Params):
        p.create_dataset(field.name, data=np.asarray(getattr(scene.params, field.name)))
    parts = f.create_group("particles")
    for name in ("phase", "mass", "is_wall"):
        parts.create_dataset(name, data=np.asarray(getattr(scene.particles, name)))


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
        self._file = _open_file(self.path, "w")
        _write_scene(self._file, scene)
        if run is not None:
            self._file["scene"].attrs["run"] = _to_json(run)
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
            f["scene"].attrs["run"] = _to_json(run)
        w.n_rows, w.n_snapshots = n_rows, n_snapshots
        w.flush()
        return w

    def _open(self) -> h5py.File:
        if self._file is None:
            self._file = _open_file(self.path, "a")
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
        slot.attrs["meta"] = _to_json(meta)
        slot.attrs["nbr_max_occupancy"] = int(nbrs.max_occupancy)
        slot.attrs["nbr_cell_list_capacity"] = -1 if nbrs.cell_list_capacity is None else int(nbrs.cell_list_capacity)
        self.flush()
        self._open()["checkpoint"].attrs["current"] = 1 - current
        self.flush()

    def set_stats(self, stats: dict):
        """Store run statistics (steps, wall time, ...) as JSON in /scene attrs."""
        self._open()["scene"].attrs["stats"] = _to_json(stats)

    def set_status(self, status: str, failure: dict | None = None):
        """Store the run's status ("running", "finished", "failed", "interrupted") and, for a
        failed run, what failed (JSON in attr ``failure``)."""
        attrs = self._open()["scene"].attrs
        attrs["status"] = status
        if failure is not None:
            attrs["failure"] = _to_json(failure)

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
    with _open_file(path, "r") as f:
        text = xdmf.describe_snapshots(f, path.name)
    out = path.with_suffix(".xdmf")
    out.write_text(text)
    return out


# ----------------------------------------------------------------------------- reading


def _read_group(g: h5py.Group) -> dict:
    return {k: g[k][()] for k in g if isinstance(g[k], h5py.Dataset)}


def _scene_meta(f: h5py.File) -> dict:
    a = f["scene"].attrs
    meta = {key: json.loads(a[key]) for key in ("kwargs", "model", "info", "stats")}
    meta.update(name=str(a["name"]), sphjax_version=str(a["sphjax_version"]),
                jax_version=str(a["jax_version"]), params=_read_group(f["scene/params"]))
    for key in ("versions", "platform", "seed", "run", "failure"):
        if key in a:
            meta[key] = json.loads(a[key])
    meta["status"] = str(a.get("status", "finished"))
    meta["randomness"] = str(a.get("randomness", ""))
    return meta


def read_result_meta(path) -> dict:
    """Only the /scene metadata of a result file (no particle data is read): name, kwargs,
    model, info, stats, params, versions, platform, seed, status, and run / failure if present."""
    with _open_file(path, "r") as f:
        return _scene_meta(f)


def read_result(path) -> dict:
    """Everything in a result file as plain Python / numpy.

    Returns ``{"scene": {name, kwargs, model, info, stats, params, sphjax_version, jax_version},
    "particles": {...}, "history": {...}, "snapshots": [{"time", "position", ...}, ...]}``.
    """
    with _open_file(path, "r") as f:
        snapshots = [dict(_read_group(f["snapshots"][k]), time=float(f["snapshots"][k].attrs["time"]))
                     for k in sorted(f["snapshots"])]
        return {"scene": _scene_meta(f), "particles": _read_group(f["particles"]),
                "history": _read_group(f["history"]), "snapshots": snapshots}


def scene_from_file(path) -> Scene:
    """Rebuild the scene of a result file with its builder: ``scenes.get(name)(**kwargs)``.

    Warns if the rebuilt Model or Params differ from the stored ones (e.g. a newer sphjax
    chooses scales differently), since the run would then not be reproduced exactly.
    """
    from . import scenes
    meta = read_result_meta(path)
    scene = scenes.get(meta["name"])(**meta["kwargs"])
    if _model_dict(scene.model) != meta["model"]:
        warnings.warn(f"{path}: the rebuilt Model differs from the stored one", stacklevel=2)
    for name, stored in meta["params"].items():
        if not np.allclose(np.asarray(getattr(scene.params, name)), stored, rtol=1e-12, atol=0):
            warnings.warn(f"{path}: the rebuilt Params.{name} differs from the stored one", stacklevel=2)
    return scene


def last_state(path) -> State:
    """The last snapshot of a result file as a `State` (acceleration zero, time from the file)."""
    with _open_file(path, "r") as f:
        keys = sorted(f["snapshots"])
        if not keys:
            raise ValueError(f"{path} holds no snapshot")
        snap = f["snapshots"][keys[-1]]
        fields = {name: jnp.asarray(snap[name][()]) for name in SNAPSHOT_FIELDS}
        time = jnp.asarray(snap.attrs["time"], dtype=fields["position"].dtype)
    return State(acceleration=jnp.zeros_like(fields["position"]), time=time, **fields)


def read_snapshot(path, index: int = -1) -> tuple[State, dict]:
    """Snapshot ``index`` of a result file as a full `State` (its stored acceleration, or zeros
    in files that have none) and the snapshot's attributes (time, step, record, ...)."""
    with _open_file(path, "r") as f:
        keys = sorted(f["snapshots"])
        if not keys:
            raise ValueError(f"{path} holds no snapshot")
        snap = f["snapshots"][keys[index]]
        fields = {name: jnp.asarray(snap[name][()]) for name in SNAPSHOT_FIELDS}
        acc = jnp.asarray(snap["acceleration"][()]) if "acceleration" in snap else jnp.zeros_like(fields["position"])
        attrs = {k: (v.item() if hasattr(v, "item") else v) for k, v in snap.attrs.items()}
    time = jnp.asarray(attrs["time"], dtype=fields["position"].dtype)
    return State(acceleration=acc, time=time, **fields), attrs


def read_checkpoint(path) -> dict | None:
    """The latest checkpoint of a file written by `simulate(out=...)`, or None if it has none.

    ``{"state": State (exact time), "nbrs": {"idx", "reference_position", "max_occupancy",
    "cell_list_capacity"}, "meta": {step, chunk, n_rows, n_snapshots, reallocations, ...}}``.
    """
    with _open_file(path, "r") as f:
        cp = f.get("checkpoint")
        if cp is None or "current" not in cp.attrs:
            return None
        slot = cp[f"slot{int(cp.attrs['current'])}"]
        state = State(**{name: jnp.asarray(slot[name][()]) for name in STATE_FIELDS},
                      time=jnp.asarray(slot["time"][()]))
        cap = int(slot.attrs["nbr_cell_list_capacity"])
        nbrs = {"idx": jnp.asarray(slot["nbr_idx"][()]),
                "reference_position": jnp.asarray(slot["nbr_reference_position"][()]),
                "max_occupancy": int(slot.attrs["nbr_max_occupancy"]),
                "cell_list_capacity": None if cap < 0 else cap}
        return {"state": state, "nbrs": nbrs, "meta": json.loads(slot.attrs["meta"])}


def read_history(path, n_rows: int | None = None) -> dict:
    """The /history datasets (the first ``n_rows`` rows if given) as numpy arrays."""
    with _open_file(path, "r") as f:
        return {k: f["history"][k][slice(n_rows)] for k in f["history"]}
