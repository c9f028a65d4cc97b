"""HDF5 output of runs, with an XDMF sidecar for ParaView, and reading runs back.

    write_result("drop.h5", result)          # one call, after a run
    w = ResultWriter("drop.h5", scene)        # or chunk by chunk, during a run
    w.append(history_row, state); ...; w.close()
    data = read_result("drop.h5")             # numpy arrays
    scene = scene_from_file("drop.h5")        # rebuilt from the stored builder name + kwargs
    state = last_state("drop.h5")

File layout::

    /scene        attrs: name, kwargs (JSON), model (JSON), info (JSON), stats (JSON),
                         sphjax_version, jax_version;  datasets /scene/params/<field>
    /particles    phase, mass, is_wall
    /history      one resizable dataset per history key, one row per record
    /snapshots/000000 ...  position, velocity, density, pressure, phase; attr time

The sidecar ``<path>.xdmf`` is a temporal collection of Polyvertex grids that points into the
.h5 file (by its base name, so keep the two files side by side).
"""
from __future__ import annotations

import dataclasses
import json
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import h5py
import jax
import jax.numpy as jnp
import numpy as np

from .model import Params, Scene, State

SNAPSHOT_FIELDS = ("position", "velocity", "density", "pressure")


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
    """

    def __init__(self, path, scene: Scene):
        self.path = Path(path)
        self.scene = scene
        self._file: h5py.File | None = h5py.File(self.path, "w")
        _write_scene(self._file, scene)
        self._file.create_group("history")
        self._file.create_group("snapshots")
        self.n_rows = 0
        self.n_snapshots = 0
        self.flush()

    def _open(self) -> h5py.File:
        if self._file is None:
            self._file = h5py.File(self.path, "a")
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

    def add_snapshot(self, state: State):
        """Store ``state`` as the next /snapshots/NNNNNN group."""
        g = self._open()["snapshots"].create_group(f"{self.n_snapshots:06d}")
        for name in SNAPSHOT_FIELDS:
            g.create_dataset(name, data=np.asarray(getattr(state, name)))
        g.create_dataset("phase", data=np.asarray(self.scene.particles.phase))
        g.attrs["time"] = float(state.time)
        self.n_snapshots += 1

    def set_stats(self, stats: dict):
        """Store run statistics (steps, wall time, ...) as JSON in /scene attrs."""
        self._open()["scene"].attrs["stats"] = _to_json(stats)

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


def _data_item(parent, h5name: str, ds: h5py.Dataset):
    """A DataItem pointing at dataset ``ds`` of file ``h5name``."""
    kind = "Int" if np.issubdtype(ds.dtype, np.integer) else "Float"
    item = ET.SubElement(parent, "DataItem", Dimensions=" ".join(map(str, ds.shape)), NumberType=kind,
                         Precision=str(ds.dtype.itemsize), Format="HDF")
    item.text = f"{h5name}:{ds.name}"


def _xdmf_grid(collection, h5name: str, snap: h5py.Group):
    """One Polyvertex grid for one snapshot group."""
    pos = snap["position"]
    n, dim = pos.shape
    grid = ET.SubElement(collection, "Grid", Name=snap.name.rsplit("/", 1)[-1], GridType="Uniform")
    ET.SubElement(grid, "Time", Value=repr(float(snap.attrs["time"])))
    ET.SubElement(grid, "Topology", TopologyType="Polyvertex", NumberOfElements=str(n), NodesPerElement="1")
    geometry = ET.SubElement(grid, "Geometry", GeometryType="XYZ" if dim == 3 else "XY")
    _data_item(geometry, h5name, pos)
    for name in ("velocity", "density", "pressure", "phase"):
        ds = snap[name]
        attr = ET.SubElement(grid, "Attribute", Name=name, Center="Node",
                             AttributeType="Vector" if ds.ndim == 2 else "Scalar")
        _data_item(attr, h5name, ds)


def write_xdmf(path) -> Path:
    """Write ``<path>.xdmf`` describing the snapshots of HDF5 file ``path``; return its path."""
    path = Path(path)
    root = ET.Element("Xdmf", Version="2.0")
    domain = ET.SubElement(root, "Domain")
    collection = ET.SubElement(domain, "Grid", Name="particles", GridType="Collection", CollectionType="Temporal")
    with h5py.File(path, "r") as f:
        for key in sorted(f["snapshots"]):
            _xdmf_grid(collection, path.name, f["snapshots"][key])
    ET.indent(root)
    out = path.with_suffix(".xdmf")
    out.write_text('<?xml version="1.0" ?>\n<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>\n'
                   + ET.tostring(root, encoding="unicode") + "\n")
    return out


# ----------------------------------------------------------------------------- reading


def _read_group(g: h5py.Group) -> dict:
    return {k: g[k][()] for k in g}


def _scene_meta(f: h5py.File) -> dict:
    a = f["scene"].attrs
    meta = {key: json.loads(a[key]) for key in ("kwargs", "model", "info", "stats")}
    meta.update(name=str(a["name"]), sphjax_version=str(a["sphjax_version"]),
                jax_version=str(a["jax_version"]), params=_read_group(f["scene/params"]))
    return meta


def read_result_meta(path) -> dict:
    """Only the /scene metadata of a result file (no particle data is read)."""
    with h5py.File(path, "r") as f:
        return _scene_meta(f)


def read_result(path) -> dict:
    """Everything in a result file as plain Python / numpy.

    Returns ``{"scene": {name, kwargs, model, info, stats, params, sphjax_version, jax_version},
    "particles": {...}, "history": {...}, "snapshots": [{"time", "position", ...}, ...]}``.
    """
    with h5py.File(path, "r") as f:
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
    with h5py.File(path, "r") as f:
        keys = sorted(f["snapshots"])
        if not keys:
            raise ValueError(f"{path} holds no snapshot")
        snap = f["snapshots"][keys[-1]]
        fields = {name: jnp.asarray(snap[name][()]) for name in SNAPSHOT_FIELDS}
        time = jnp.asarray(snap.attrs["time"], dtype=fields["position"].dtype)
    return State(acceleration=jnp.zeros_like(fields["position"]), time=time, **fields)
