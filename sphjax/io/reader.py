"""Reading result files back: metadata, arrays, snapshots as `State`, the checkpoint, and the
scene rebuilt from its builder's name and keyword arguments."""
from __future__ import annotations

import dataclasses
import json
import warnings

import h5py
import jax.numpy as jnp
import numpy as np

from ..model import Scene, State
from .files import STATE_FIELDS, model_dict, open_file

SNAPSHOT_FIELDS = ("position", "velocity", "density", "pressure")  # what every snapshot holds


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


def scene_from_file(path) -> Scene:
    """Rebuild the scene of a result file with its builder: ``scenes.get(name)(**kwargs)``.

    Warns if the rebuilt Model or Params differ from the stored ones (e.g. a newer sphjax
    chooses scales differently), since the run would then not be reproduced exactly.
    """
    from .. import scenes
    meta = read_result_meta(path)
    scene = scenes.get(meta["name"])(**meta["kwargs"])
    if model_dict(scene.model) != meta["model"]:
        warnings.warn(f"{path}: the rebuilt Model differs from the stored one", stacklevel=2)
    for name, stored in meta["params"].items():
        if not np.allclose(np.asarray(getattr(scene.params, name)), stored, rtol=1e-12, atol=0):
            warnings.warn(f"{path}: the rebuilt Params.{name} differs from the stored one", stacklevel=2)
    return scene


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
