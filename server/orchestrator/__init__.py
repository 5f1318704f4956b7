"""The reach orchestrator: the DESIGN.md state machine (EXPLORING -> RECONSTRUCTING ->
DETECTING -> PLANNING -> EXECUTING -> DONE / FAILED / CANCELLED) over live zenoh workers."""

from server.orchestrator.context import JobContext, ReachFailedError
from server.orchestrator.manager import (
    IdempotencyConflictError,
    JobManager,
    MissingWorkersError,
    QueueFullError,
)
from server.orchestrator.reach import run_reach

__all__ = [
    "IdempotencyConflictError",
    "JobContext",
    "JobManager",
    "MissingWorkersError",
    "QueueFullError",
    "ReachFailedError",
    "run_reach",
]
