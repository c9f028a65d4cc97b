"""What the writer and the reader of result files share: opening a file while another process
may hold its HDF5 lock, the versions and platform stored with a run, JSON text of metadata, and
dataclasses (the `Model`) to and from JSON-ready dicts."""
from __future__ import annotations

import dataclasses
import importlib.metadata
import json
import platform
import sys
import time as _time
import typing

import h5py
import jax
import numpy as np

STATE_FIELDS = ("position", "velocity", "acceleration", "density", "pressure")  # a snapshot's / checkpoint's State
OPEN_TIMEOUT = 60.0  # seconds the writer waits for a file another process holds open


def open_file(path, mode: str, timeout: float = OPEN_TIMEOUT) -> h5py.File:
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


def to_json(obj) -> str:
    """JSON text of ``obj``; numpy values become lists/floats, anything else its ``repr``."""
    def default(o):
        if isinstance(o, (np.ndarray, np.generic, jax.Array)):
            return np.asarray(o).tolist()
        return repr(o)
    return json.dumps(obj, default=default)


def is_jsonable(value) -> bool:
    """Whether `to_json` stores ``value`` as data (numbers, strings, lists, dicts, numpy arrays)
    rather than as the ``repr`` of an object (a function, a class instance)."""
    def default(o):
        if isinstance(o, (np.ndarray, np.generic, jax.Array)):
            return np.asarray(o).tolist()
        raise TypeError(type(o).__name__)
    try:
        json.dumps(value, default=default)
    except (TypeError, ValueError):
        return False
    return True


def dataclass_from_dict(cls, d: dict):
    """Rebuild dataclass ``cls`` from ``dataclasses.asdict`` output read back from JSON: a field
    whose type is a dataclass is rebuilt from its dict (the Model's Domain), JSON lists become
    tuples (the fields of a hashable Model are). ValueError naming the keys that ``cls`` lacks."""
    if not isinstance(d, dict):
        raise ValueError(f"{cls.__name__}: expected a dict of its fields, got {type(d).__name__}")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(d) - names)
    if unknown:
        raise ValueError(f"{cls.__name__} has no field(s) {unknown} (the file was written by a sphjax whose "
                         f"{cls.__name__} had other fields); its fields: {sorted(names)}")
    hints = typing.get_type_hints(cls)

    def value(kind, v):
        if dataclasses.is_dataclass(kind) and isinstance(v, dict):
            return dataclass_from_dict(kind, v)
        if isinstance(v, list):
            return tuple(value(None, e) for e in v)
        return v

    return cls(**{name: value(hints.get(name), v) for name, v in d.items()})
