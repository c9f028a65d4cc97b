"""The run engine: one chunked-scan driver, one neighbour allocator, one host loop.

    scan.chunked_scan        K steps as one pure function (observation, failure guard,
                             checkpointing, batched or not): every driver below is it
    neighbour_lists          the cached search per model, allocation, the growth rule,
                             the re-allocation loop `with_room`, restore from a checkpoint
    steps                    the (damped) Verlet step and the batched step
    host                     the host loop of simulate/resume (`compiled_chunk`: the guarded chunk)
    simulation               `simulate`, `resume`, `prepare`, `plan_run`
    rollout                  `make_rollout` (pure, differentiable), `rollout.run` (host)
    result                   `Result`, `SimulationError`
"""
from .host import compiled_chunk
from .neighbour_lists import MAX_REALLOCATIONS, allocate, allocate_batch, search
from .result import Result, SimulationError
from .rollout import make_rollout
from .scan import chunked_scan
from .simulation import plan_run, prepare, resume, simulate

__all__ = ["chunked_scan", "compiled_chunk", "search", "allocate", "allocate_batch", "MAX_REALLOCATIONS",
           "make_rollout", "simulate", "resume", "prepare", "plan_run", "Result", "SimulationError"]
