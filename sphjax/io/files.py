"""What the writer and the reader of result files share: opening a file while another process
may hold its HDF5 lock, the versions and platform stored with a run, and JSON text of metadata."""
from __future__ import annotations

import dataclasses
import importlib.metadata
import json
import platform
import sys
import time as _time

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


def model_dict(model) -> dict:
    """The `Model` fields (domain included) as plain JSON-compatible values."""
    return json.loads(to_json(dataclasses.asdict(model)))
