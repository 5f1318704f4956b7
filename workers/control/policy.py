"""The trained controller as the executor uses it: checkpoint I/O and prediction.

A checkpoint (`torch.save` of a plain dict, loaded with `weights_only=True`) holds the network
config and weights, the input format, the normalisation statistics, the training config, the
learning curve, the metrics, the held-out split (sweep indices) and a dataset summary, so that
one file is all a fresh clone needs.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch

from hyreach.errors import ConfigError
from hyreach.se3 import Array
from workers.control.features import InputFormat, build_input
from workers.control.model import NetConfig, Pose2ActNet
from workers.control.normalise import Normaliser
from workers.control.train import TrainResult

DEFAULT_CHECKPOINT = Path(__file__).resolve().parent / "checkpoints" / "pose2act.pt"
CHECKPOINT_VERSION = 1


def save_checkpoint(
    result: TrainResult, path: str | Path, dataset_meta: dict[str, Any] | None = None
) -> Path:
    """Write a trained network and everything needed to use and audit it (float32 weights)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = dataset_meta or {}
    payload = {
        "version": CHECKPOINT_VERSION,
        "net_config": result.net.config.model_dump(),
        "input_format": str(result.config.input_format),
        "state_dict": {k: v.detach().clone() for k, v in result.net.state_dict().items()},
        "normaliser": result.normaliser.state(),
        "train_config": result.config.model_dump(mode="json"),
        "history": result.history,
        "metrics": result.metrics,
        "train_seconds": result.seconds,
        "split": {k: torch.as_tensor(v) for k, v in result.split.items()},
        "dataset": {k: meta.get(k) for k in ("scene", "date", "n_samples", "n_usable", "sweep")},
    }
    tmp = path.with_suffix(".tmp")
    torch.save(payload, tmp)
    tmp.replace(path)
    return path


class Pose2ActPolicy:
    """Predicts the nine actuations (rad, kPa) that take the tip from `T_cur` to `T_goal`.

    The output is the raw network prediction in physical units: NOT clipped or validated; the
    executor's safety filter does that before anything reaches an arm."""

    def __init__(
        self,
        net: Pose2ActNet,
        normaliser: Normaliser,
        fmt: InputFormat,
        info: dict[str, Any] | None = None,
    ) -> None:
        self.net = net.eval()
        self.normaliser = normaliser
        self.input_format = InputFormat(fmt)
        self.info = info or {}
        self._fast: Any = None
        self._in_mean = normaliser.in_mean.numpy().astype(np.float64)
        self._in_std = normaliser.in_std.numpy().astype(np.float64)
        self._u_lo, self._u_hi = (
            t.numpy().astype(np.float64) for t in (normaliser.u_lo, normaliser.u_hi)
        )

    @classmethod
    def from_result(cls, result: TrainResult) -> Pose2ActPolicy:
        return cls(result.net, result.normaliser, result.config.input_format)

    @classmethod
    def load(cls, path: str | Path = DEFAULT_CHECKPOINT) -> Pose2ActPolicy:
        path = Path(path)
        if not path.exists():
            raise ConfigError(
                f"controller checkpoint {path} not found; run `hyreach train-controller`"
            )
        data = torch.load(path, map_location="cpu", weights_only=True)
        if data.get("version") != CHECKPOINT_VERSION:
            raise ConfigError(
                f"checkpoint {path} has version {data.get('version')}, "
                f"expected {CHECKPOINT_VERSION}"
            )
        net = Pose2ActNet(NetConfig(**data["net_config"]))
        net.load_state_dict(data["state_dict"])
        info = {k: v for k, v in data.items() if k not in ("state_dict", "normaliser")}
        return cls(net, Normaliser.from_state(data["normaliser"]), data["input_format"], info)

    @property
    def output_range(self) -> tuple[Array, Array]:
        """The actuation range (9,) the network was trained on (rad, kPa)."""
        return (
            self.normaliser.u_lo.numpy().astype(float),
            self.normaliser.u_hi.numpy().astype(float),
        )

    def _compiled(self) -> Any:
        """The network traced and frozen for inference (about 2x less per-call overhead at
        batch 1 than eager mode); built on first use."""
        if self._fast is None:
            self._fast = self.net.eval()
            try:
                with torch.inference_mode(), warnings.catch_warnings():
                    warnings.simplefilter("ignore", DeprecationWarning)  # trace: still supported
                    example = torch.zeros(1, self.input_format.dim)
                    self._fast = torch.jit.freeze(torch.jit.trace(self.net.eval(), example))
            except (RuntimeError, AttributeError):  # no TorchScript: eager mode, same numbers
                pass
        return self._fast

    @torch.inference_mode()
    def predict_batch(self, T_cur: Array, T_goal: Array) -> Array:
        """(B, 4, 4) current and goal tip poses (world, m) -> (B, 9) actuations."""
        x = build_input(self.input_format, np.asarray(T_cur, float), np.asarray(T_goal, float))
        x = (x - self._in_mean) / self._in_std
        y = self._compiled()(torch.from_numpy(x.astype(np.float32))).numpy().astype(np.float64)
        return self._u_lo + 0.5 * (y + 1.0) * (self._u_hi - self._u_lo)

    def predict(self, T_cur: Array, T_goal: Array) -> Array:
        """(4, 4) current and goal tip poses -> (9,) actuations."""
        return self.predict_batch(np.asarray(T_cur)[None], np.asarray(T_goal)[None])[0]
