"""Input standardisation and output scaling of the network, stored in its checkpoint."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch


@dataclass(frozen=True)
class Normaliser:
    """Inputs: (x - in_mean) / in_std, per feature. Outputs: actuations u (9,) (rad, kPa) map to
    2 (u - u_lo) / (u_hi - u_lo) - 1, so the collected range is [-1, 1]."""

    in_mean: torch.Tensor
    in_std: torch.Tensor
    u_lo: torch.Tensor
    u_hi: torch.Tensor

    @classmethod
    def fit(cls, x: torch.Tensor, u_lo: np.ndarray, u_hi: np.ndarray) -> Normaliser:
        """From raw training features `x` (P, D) and the actuation range (9,)."""
        return cls(
            in_mean=x.mean(0),
            in_std=x.std(0).clamp_min(1e-3),
            u_lo=torch.as_tensor(u_lo, dtype=torch.float32),
            u_hi=torch.as_tensor(u_hi, dtype=torch.float32),
        )

    def inputs(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.in_mean) / self.in_std

    def outputs(self, u: torch.Tensor) -> torch.Tensor:
        return 2.0 * (u - self.u_lo) / (self.u_hi - self.u_lo) - 1.0

    def denormalise(self, y: torch.Tensor) -> torch.Tensor:
        return self.u_lo + 0.5 * (y + 1.0) * (self.u_hi - self.u_lo)

    def state(self) -> dict[str, Any]:
        return {k: getattr(self, k).clone() for k in ("in_mean", "in_std", "u_lo", "u_hi")}

    @classmethod
    def from_state(cls, state: dict[str, Any]) -> Normaliser:
        return cls(**{k: torch.as_tensor(state[k], dtype=torch.float32) for k in state})
