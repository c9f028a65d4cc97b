"""Reading result files back: metadata, arrays, snapshots as `State`, the checkpoint, and the
scene rebuilt from what the file stores (never from its builder, whose defaults may change)."""
from __future__ import annotations

import dataclasses
import json

import h5py
import jax
import jax.numpy as jnp
import numpy as np

from .. import geometry
from ..model import Model, Params, Particles, Scales, Scene, State
from .files import STATE_FIELDS, dataclass_from_dict, open_file

SNAPSHOT_FIELDS = ("position", "velocity", "density", "pressure")  # what every snapshot holds


def _read_group(g: h5py.Group) -> dict:
    return {k: g[k][()] for k in g if isinstance(g[k], h5py.Dataset)}


def _scene_meta(f: h5py.File) -> dict:
    a = f["scene"].attrs
    meta = {key: json.loads(a[key]) for key in ("kwargs", "model", "info", "stats")}
    meta.update(name=str(a["name"]), sphjax_version=str(a["sphjax_version"]),
                jax_version=str(a["jax_version"]), params=_read_group(f["scene/params"]))
    for key in ("versions", "platform", "seed", "run", "failure", "walls", "scales", "observables"):
        if key in a:
            meta[key] = json.loads(a[key])
    meta["status"] = str(a.get("status", "finished"))
    meta["randomness"] = str(a.get("randomness", ""))
    return meta


def read_result_meta(path) -> dict:
    """Only the /scene metadata of a result file (no particle data is read): name, kwargs,
    model, info, stats, params, versions, platform, seed, status, and run / failure / walls /
    scales / observables if present."""
    with open_file(path, "r") as f:
        return _scene_meta(f)


def read_result(path) -> dict:
    """Everything in a result file as plain Python / numpy.

    Returns ``{"scene": {name, kwargs, model, info, stats, params, sphjax_version, jax_version},
    "particles": {...}, "history": {...}, "snapshots": [{"time", "position", ...}, ...]}``.
    """
    with open_file(path, "r") as f:
        snapshots = [dict(_read_group(f["snapshots"][k]), time=float(f["snapshots"][k].attrs["time"]))
                     for k in sorted(f["snapshots"])]
        return {"scene": _scene_meta(f), "particles": _read_group(f["particles"]),
                "history": _read_group(f["history"]), "snapshots": snapshots}


def _arrays(cls, g: h5py.Group, defaults=None):
    """The dataclass of arrays ``cls`` (State, Particles, Params) from the datasets of ``g``;
    ``defaults(data)`` gives the fields that older files lack (a dict)."""
    data = _read_group(g)
    data = {**(defaults(data) if defaults else {}), **data}
    missing = [f.name for f in dataclasses.fields(cls) if f.name not in data]
    if missing:
        raise ValueError(f"{g.file.filename}: {g.name} lacks the {cls.__name__} field(s) {missing}")
    if not jax.config.read("jax_enable_x64") and any(np.asarray(v).dtype == np.float64 for v in data.values()):
        raise ValueError(f"{g.file.filename}: the scene is float64, which needs JAX's 64-bit mode: call "
                         f'jax.config.update("jax_enable_x64", True) or set JAX_ENABLE_X64=1 before reading it')
    return cls(**{f.name: jnp.asarray(data[f.name]) for f in dataclasses.fields(cls)})


def _particle_defaults(data: dict) -> dict:
    """Files written before wall particles had weights: ``wall_weight`` ones (lattice walls)."""
    if "wall_ids" not in data or "mass" not in data:
        return {}
    return {"wall_weight": np.ones(len(data["wall_ids"]), dtype=np.asarray(data["mass"]).dtype)}


def scene_from_file(path) -> Scene:
    """The initial `Scene` of a result file, from the file alone: the State, Particles and Params
    arrays as stored (``Particles.wall_weight`` ones in files that lack it), the Model
    (`io.files.dataclass_from_dict`), walls (`geometry.from_dict`, which also reads the old
    ``{"planes": [...]}``),
    scales (`Scales.from_dict`), the observables' names and the JSON-able ``info``. The builder is
    not called, so a default changed since the file was written cannot change a resumed run.

    ValueError for files written before the scene was stored (they hold no /scene/state; rebuild
    such a scene with ``scenes.get(meta["name"])(**meta["kwargs"])`` from `read_result_meta`).
    """
    with open_file(path, "r") as f:
        if "state" not in f["scene"]:
            raise ValueError(f"{path} stores no scene arrays (/scene/state): it was written by an older sphjax; "
                             f"rebuild its scene with sphjax.scenes.get(name)(**kwargs) from io.read_result_meta")
        state = _arrays(State, f["scene/state"])
        particles = _arrays(Particles, f["particles"], _particle_defaults)
        params = _arrays(Params, f["scene/params"])
        meta = _scene_meta(f)
    walls, scales = meta.get("walls"), meta.get("scales")
    return Scene(state=state, particles=particles, params=params, model=dataclass_from_dict(Model, meta["model"]),
                 info=meta["info"], walls=None if walls is None else geometry.from_dict(walls),
                 scales=None if scales is None else Scales.from_dict(scales),
                 observables=tuple(meta.get("observables", ())))


def last_state(path) -> State:
    """The last snapshot of a result file as a `State` with zero acceleration (`read_snapshot`
    keeps the stored one), time from the file."""
    state, _ = read_snapshot(path)
    return dataclasses.replace(state, acceleration=jnp.zeros_like(state.position))


def read_snapshot(path, index: int = -1) -> tuple[State, dict]:
    """Snapshot ``index`` of a result file as a full `State` (its stored acceleration, or zeros
    in files that have none) and the snapshot's attributes (time, step, record, ...)."""
    with open_file(path, "r") as f:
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
    with open_file(path, "r") as f:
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
    with open_file(path, "r") as f:
        return {k: f["history"][k][slice(n_rows)] for k in f["history"]}
