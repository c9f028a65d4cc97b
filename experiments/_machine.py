"""What every benchmark records about the machine it ran on, and how it times (shared by the
benchmark scripts).

Timings on a shared machine are noisy: each result file carries the load average before and
after the run, the CPU model, the core count and the library versions, so a reader can tell a
quiet run from a loaded one. Compare only numbers measured in the same run (ratios): `timer`
interleaves the functions it compares.
"""
from __future__ import annotations

import os
import platform
import resource
import time


def cpu_model() -> str:
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_info() -> dict:
    import jax
    import numpy as np
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        affinity = os.cpu_count()
    mem_gb = None
    try:
        with open("/proc/meminfo") as f:
            mem_gb = round(int(f.readline().split()[1]) / 2**20, 1)
    except (OSError, ValueError, IndexError):
        pass
    return {"platform": platform.platform(), "cpu": cpu_model(), "cores": os.cpu_count(),
            "cores_usable": affinity, "memory_gb": mem_gb, "python": platform.python_version(),
            "jax": jax.__version__, "numpy": np.__version__, "jax_backend": jax.default_backend(),
            "date": time.strftime("%Y-%m-%d %H:%M:%S"), "load_average": list(os.getloadavg())}


def cpu_seconds() -> float:
    """User + system CPU time of this process and its finished children (all threads)."""
    s, c = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return s.ru_utime + s.ru_stime + c.ru_utime + c.ru_stime


def proc_times() -> tuple[float, float]:
    """(user, system) CPU seconds of this process so far, all threads. XLA:CPU faults in fresh
    pages for its buffers on every executable call (kernel time, counted as system): user time
    is the steadier measure of the work itself, user + system what the call really costs."""
    r = resource.getrusage(resource.RUSAGE_SELF)  # microsecond resolution (os.times() ticks at 10 ms)
    return r.ru_utime, r.ru_stime


def max_rss_mb() -> float:
    """Peak resident memory of this process in MiB (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def pin_to_one_core():
    """Restrict this process to one CPU (call before importing jax: XLA sizes its pool then)."""
    os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})


def write_results(path, data: dict):
    """Record the load average at the end in ``data`` and write it as JSON to ``path``."""
    import json
    import pathlib
    data["load_average_end"] = list(os.getloadavg())
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1))
    print(f"wrote {path}")


def timer(fns: dict, args_of: dict, repeats: int) -> dict:
    """Best-of-``repeats`` wall, CPU (user + system) and user time (ms) of each jitted fn,
    interleaved so that a burst of load hits all of them alike."""
    import jax
    for k, f in fns.items():
        jax.block_until_ready(f(*args_of[k]))
    wall = {k: [] for k in fns}
    cpu = {k: [] for k in fns}
    user = {k: [] for k in fns}
    for _ in range(repeats):
        for k, f in fns.items():
            t0, (u0, s0) = time.perf_counter(), proc_times()
            jax.block_until_ready(f(*args_of[k]))
            wall[k].append(time.perf_counter() - t0)
            u1, s1 = proc_times()
            cpu[k].append(u1 - u0 + s1 - s0)
            user[k].append(u1 - u0)
    return {k: {"wall_ms": 1e3 * min(wall[k]), "cpu_ms": 1e3 * min(cpu[k]), "user_ms": 1e3 * min(user[k])}
            for k in fns}
