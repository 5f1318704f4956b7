"""The paper's Table V: the four controller input formats, trained with the same budget (same
data, split, pair draws, network, epochs and seed) and evaluated on the same goals."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import TextIO

from workers.control.dataset import PoseActDataset
from workers.control.features import InputFormat
from workers.control.policy import save_checkpoint
from workers.control.train import TrainConfig, train

ABLATION_FORMATS = (
    InputFormat.CURRENT_RELATIVE,
    InputFormat.GOAL,
    InputFormat.CURRENT_GOAL,
    InputFormat.RELATIVE,
)


def ablation_path(out: str | Path, fmt: InputFormat) -> Path:
    return Path(out) / f"pose2act_{fmt.value.replace('+', '_')}.pt"


def train_formats(
    ds: PoseActDataset,
    base: TrainConfig,
    out: str | Path,
    formats: tuple[InputFormat, ...] = ABLATION_FORMATS,
    log: TextIO = sys.stdout,
    overwrite: bool = False,
) -> dict[InputFormat, Path]:
    """Train one checkpoint per format under `out` (existing ones kept unless `overwrite`)."""
    paths = {}
    for fmt in formats:
        path = ablation_path(out, fmt)
        if overwrite or not path.exists():
            print(f"[ablation] training {fmt.value}", file=log, flush=True)
            result = train(ds, base.model_copy(update={"input_format": fmt}), log=log)
            save_checkpoint(result, path, ds.meta)
        paths[fmt] = path
    return paths
