"""Network inputs: tip poses as position + 6-D rotation, and the four input formats of the
paper's Table V.

Rotation representation: the first two columns of the rotation matrix, R[:, 0] and R[:, 1]
(6 numbers, Zhou et al. 2019), continuous over SO(3), unlike Euler angles or quaternions.
A pose (4, 4) becomes 9 numbers: p (3, metres, world frame) then R[:, 0], R[:, 1].

Relative pose to the goal, expressed in world axes and anchored at the current tip:
    dp = p_goal - p_cur (3, metres, world axes),  R_rel = R_goal R_cur^T (world axes)
so that goal = (p_cur + dp, R_rel R_cur); also 9 numbers.

Formats (the paper's Table V, format 1 is the controller's):
    current+relative  [pose(cur), rel(cur, goal)]   18
    goal              [pose(goal)]                   9
    current+goal      [pose(cur), pose(goal)]       18
    relative          [rel(cur, goal)]               9
Every function works on numpy arrays and on torch tensors with leading batch dimensions.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Any, TypeVar

import numpy as np

POSE_DIM = 9
T = TypeVar("T")


class InputFormat(StrEnum):
    CURRENT_RELATIVE = "current+relative"
    GOAL = "goal"
    CURRENT_GOAL = "current+goal"
    RELATIVE = "relative"

    @property
    def dim(self) -> int:
        """Input width of the network for this format."""
        return (
            2 * POSE_DIM
            if self in (InputFormat.CURRENT_RELATIVE, InputFormat.CURRENT_GOAL)
            else POSE_DIM
        )


def _cat(parts: list[Any]) -> Any:
    if isinstance(parts[0], np.ndarray):
        return np.concatenate(parts, axis=-1)
    import torch

    return torch.cat(parts, dim=-1)


def rot6d(R: Any) -> Any:
    """Rotation (..., 3, 3) -> 6-D representation (..., 6): [R[:, 0], R[:, 1]]."""
    return _cat([R[..., :, 0], R[..., :, 1]])


def pose_vector(T_world_tip: Any) -> Any:
    """Pose (..., 4, 4) -> (..., 9): position (m, world) + 6-D rotation."""
    return _cat([T_world_tip[..., :3, 3], rot6d(T_world_tip[..., :3, :3])])


def relative_vector(T_cur: Any, T_goal: Any) -> Any:
    """Relative pose cur -> goal (..., 9): dp (m, world axes) + 6-D of R_goal R_cur^T."""
    dp = T_goal[..., :3, 3] - T_cur[..., :3, 3]
    R_rel = T_goal[..., :3, :3] @ T_cur[..., :3, :3].swapaxes(-1, -2)
    return _cat([dp, rot6d(R_rel)])


def build_input(fmt: InputFormat | str, T_cur: Any, T_goal: Any) -> Any:
    """Network input (..., fmt.dim) from current and goal tip poses (..., 4, 4)."""
    fmt = InputFormat(fmt)
    if fmt is InputFormat.CURRENT_RELATIVE:
        return _cat([pose_vector(T_cur), relative_vector(T_cur, T_goal)])
    if fmt is InputFormat.GOAL:
        return pose_vector(T_goal)
    if fmt is InputFormat.CURRENT_GOAL:
        return _cat([pose_vector(T_cur), pose_vector(T_goal)])
    return relative_vector(T_cur, T_goal)
