"""What a run returns: `Result`, and `SimulationError` for a run that failed."""
from __future__ import annotations

import dataclasses

import numpy as np

from ..model import Scene, State


class SimulationError(RuntimeError):
    """A run failed; ``result`` holds everything computed up to the last good state.

    ``cause``  the first failure cause by priority (`sphjax.failures.CAUSES`: "nan",
               "left_domain", "wall_penetration", "density", "kinetic_energy"; or
               "neighbour_overflow"); ``causes`` all causes raised at that step;
    ``step``   the number of the failing step (the last good state is after step − 1);
    ``time``   the time the failing step reached; ``worst`` `failures.diagnose` entries
               (cause, text, worst particles); ``path`` the output file, if any.
    """

    def __init__(self, message: str, result: "Result", cause: str | None = None, step: int | None = None,
                 time: float | None = None, causes: tuple = (), worst: list | None = None, path=None):
        super().__init__(message)
        self.result = result
        self.cause = cause
        self.causes = tuple(causes) or ((cause,) if cause else ())
        self.step = step
        self.time = time
        self.worst = worst or []
        self.path = path


@dataclasses.dataclass
class Result:
    """Final `State`, the history of recorded observables (numpy arrays, one row per record),
    the scene, and run statistics (steps, neighbour rebuilds and re-allocations, wall time)."""

    state: State
    history: dict
    scene: Scene
    stats: dict


def stack_rows(rows: list[dict], axis: int = 0) -> dict:
    """``{name: array}`` of the recorded rows stacked along ``axis`` (a batch keeps its leading
    axis with ``axis=1``); ``{}`` for no rows."""
    return {k: np.stack([np.asarray(r[k]) for r in rows], axis=axis) for k in rows[0]} if rows else {}
