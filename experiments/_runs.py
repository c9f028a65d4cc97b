"""Pieces the drop experiments share: the wall tensions of a Young angle, and a run that keeps
what it computed when it fails."""
from __future__ import annotations

import math
import time

import sphjax


def wall_tensions(theta: float) -> tuple[float, float]:
    """(σ¹ʷ, σ²ʷ) = (0.75 − cos θ/2, 0.75 + cos θ/2) for σ¹² = 1: cos θ = σ²ʷ − σ¹ʷ (the paper's
    60° and 120° pairs are among them)."""
    c = math.cos(math.radians(theta))
    return 0.75 - c / 2, 0.75 + c / 2


def simulate_kept(scene, t_end: float, **kwargs):
    """``(result, failed, wall_s)``: `sphjax.simulate` to ``t_end``; a failed run keeps its records
    up to the failure (``failed`` is its message, else None); ``wall_s`` the wall time."""
    started = time.time()
    try:
        result, failed = sphjax.simulate(scene, t_end, **kwargs), None
    except sphjax.SimulationError as err:
        result, failed = err.result, str(err)
    return result, failed, time.time() - started
