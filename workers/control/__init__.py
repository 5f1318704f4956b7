"""The learned hybrid-arm controller (issue 5): data collection on the simulated arm, the
pose-to-actuation network, its training, closed-loop execution and evaluation.

Modules: `sweep` (which actuations are collected), `collect` and `dataset` (collection and the
file format), `features` (pose encoding, the four input formats), `model`, `normalise`,
`pairs`, `train`, `policy` (checkpoints, prediction), `safety` (validation, clipping, rate
limits), `executor` (closed loop), `evaluate` and `ablation` (Table V).

Public names are imported lazily so that collecting data never imports torch.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "SweepSpec": "sweep",
    "PoseActDataset": "dataset",
    "load_dataset": "dataset",
    "save_dataset": "dataset",
    "collect_range": "collect",
    "merge_chunks": "collect",
    "InputFormat": "features",
    "build_input": "features",
    "NetConfig": "model",
    "Pose2ActNet": "model",
    "TrainConfig": "train",
    "train": "train",
    "Pose2ActPolicy": "policy",
    "save_checkpoint": "policy",
    "DEFAULT_CHECKPOINT": "policy",
    "RateLimits": "safety",
    "SafetyFilter": "safety",
    "Executor": "executor",
    "ExecutorConfig": "executor",
    "ExecutionResult": "executor",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"workers.control.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'workers.control' has no attribute {name!r}")
