"""The pose-to-actuation network: an MLP of ResNet bottleneck blocks (the paper: 20 layers).

    x (B, in_dim) -> Linear(in_dim, width)
                  -> n_blocks x [h + Linear(bneck, width)(SiLU(Linear(width, bneck)(LN(h))))]
                  -> LN -> Linear(width, 9)  -> normalised actuations (B, 9), nominally [-1, 1]

With the default 9 blocks that is 1 + 18 + 1 = 20 linear layers. The paper's hidden size of
15,000 is a GPU budget; the defaults here (width 256, bottleneck 96) give about 0.45 M
parameters, under 2 MB, and well under a millisecond per prediction on one CPU core.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field
from torch import Tensor, nn

from hyreach.arm_description import N_ACTUATIONS


class NetConfig(BaseModel):
    """Network shape."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    in_dim: int = Field(18, gt=0)
    width: int = Field(256, gt=0)
    bottleneck: int = Field(96, gt=0)
    n_blocks: int = Field(9, ge=1)
    out_dim: int = N_ACTUATIONS

    @property
    def n_linear(self) -> int:
        return 2 * self.n_blocks + 2


class _Block(nn.Module):
    def __init__(self, width: int, bottleneck: int) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(width)
        self.down = nn.Linear(width, bottleneck)
        self.up = nn.Linear(bottleneck, width)
        self.act = nn.SiLU()
        nn.init.zeros_(self.up.weight)  # each block starts as the identity
        nn.init.zeros_(self.up.bias)

    def forward(self, h: Tensor) -> Tensor:
        return h + self.up(self.act(self.down(self.norm(h))))


class Pose2ActNet(nn.Module):
    """(B, in_dim) normalised inputs -> (B, 9) normalised actuations."""

    def __init__(self, config: NetConfig) -> None:
        super().__init__()
        self.config = config
        self.stem = nn.Linear(config.in_dim, config.width)
        self.blocks = nn.Sequential(
            *(_Block(config.width, config.bottleneck) for _ in range(config.n_blocks))
        )
        self.norm = nn.LayerNorm(config.width)
        self.head = nn.Linear(config.width, config.out_dim)

    def forward(self, x: Tensor) -> Tensor:
        return self.head(self.norm(self.blocks(self.stem(x))))

    def n_params(self) -> int:
        return sum(p.numel() for p in self.parameters())
