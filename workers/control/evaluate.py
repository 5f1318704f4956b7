"""Evaluation of the controller on the simulated arm: open loop (one prediction from the home
pose) and closed loop (the `Executor`), from the scene's home posture to reachable goals.

Goals are made by driving the arm to a goal actuation and reading the simulator's truth tip
pose (reachable by construction), then returning home. The truth is used here only to define
goals and to score, never by the controller, which sees the sensed pose alone.
Goal actuations are either uniform random draws over the sweep's domain (`random_goal_actuations`:
new points, not in the dataset) or the dataset rows held out from training (`held_out_actuations`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from hyreach.se3 import Array, rotation_angle
from sim_backend.pybullet.backend import PyBulletArm
from workers.control.executor import Executor, ExecutorConfig
from workers.control.policy import Pose2ActPolicy
from workers.control.safety import RateLimits, SafetyFilter
from workers.control.sweep import SweepSpec


@dataclass(frozen=True)
class Goal:
    """A reachable goal: its actuation (9,) and the true tip pose there (4, 4), world, m."""

    actuation: Array
    T_world_tip: Array


@dataclass
class Trial:
    """Scored from truth: errors in cm and degrees; `init_cm` is the start-to-goal distance."""

    init_cm: float
    open_cm: float
    open_deg: float
    closed_cm: float
    closed_deg: float
    steps: int
    reached_sensed: bool


def random_goal_actuations(spec: SweepSpec, n: int, seed: int) -> Array:
    """(n, 9) uniform random actuations over the sweep's domain (rad, kPa)."""
    c = np.random.default_rng(seed).uniform(0.0, 1.0, size=(n, 10))
    return spec.to_actuation(c)


def make_goals(arm: PyBulletArm, actuations: Array, home: Array, limit: int) -> list[Goal]:
    """Drive to each actuation, keep the contact-free settled ones (truth), at most `limit`."""
    goals: list[Goal] = []
    assert arm.truth is not None
    for u in actuations:
        rep = arm.actuate(u)
        c = arm.truth.contacts()
        if rep.settled and not (c.rigid or c.soft):
            goals.append(Goal(rep.applied.copy(), arm.truth.true_tip_pose()))
        if len(goals) >= limit:
            break
    arm.actuate(home)
    return goals


def truth_error(arm: PyBulletArm, T_goal: Array) -> tuple[float, float]:
    """Scoring only (simulator truth): true tip position error (cm) and rotation error (deg)
    to the goal pose T_goal (4, 4)."""
    assert arm.truth is not None
    T = arm.truth.true_tip_pose()
    cm = 100.0 * float(np.linalg.norm(T[:3, 3] - T_goal[:3, 3]))
    return cm, float(np.degrees(rotation_angle(T[:3, :3], T_goal[:3, :3])))


def evaluate(
    arm: PyBulletArm,
    policy: Pose2ActPolicy,
    goals: list[Goal],
    home: Array,
    config: ExecutorConfig | None = None,
    closed_loop: bool = True,
) -> list[Trial]:
    """One trial per goal, each starting from `home` (9,)."""
    info = arm.describe()
    one_shot = SafetyFilter(
        info.lower, info.upper, RateLimits(max_joint_step=10, max_pressure_step=1e3)
    )
    executor = Executor(arm, policy, config)
    trials = []
    assert arm.truth is not None
    for g in goals:
        start = arm.actuate(home).pose.T_world_tip
        init_cm = 100.0 * float(
            np.linalg.norm(arm.truth.true_tip_pose()[:3, 3] - g.T_world_tip[:3, 3])
        )
        cmd = one_shot(policy.predict(start, g.T_world_tip), home)
        arm.actuate(cmd.applied)
        open_cm, open_deg = truth_error(arm, g.T_world_tip)
        closed_cm = closed_deg = float("nan")
        steps, reached = 0, False
        if closed_loop:
            arm.actuate(home)
            result = executor.run([g.T_world_tip])
            closed_cm, closed_deg = truth_error(arm, g.T_world_tip)
            steps, reached = result.steps, result.reached
        trials.append(Trial(init_cm, open_cm, open_deg, closed_cm, closed_deg, steps, reached))
    arm.actuate(home)
    return trials


def stats(values: list[float] | Array) -> dict[str, float]:
    """median, mean, std, p95, max of finite values."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if not len(v):
        return {k: float("nan") for k in ("median", "mean", "std", "p95", "max")}
    return {
        "median": float(np.median(v)),
        "mean": float(v.mean()),
        "std": float(v.std()),
        "p95": float(np.percentile(v, 95)),
        "max": float(v.max()),
    }


def summarise(trials: list[Trial]) -> dict[str, Any]:
    """Summary statistics of every trial field, plus the trials themselves."""
    cols = ("init_cm", "open_cm", "open_deg", "closed_cm", "closed_deg", "steps")
    out: dict[str, Any] = {c: stats([getattr(t, c) for t in trials]) for c in cols}
    out["n"] = len(trials)
    out["reached_sensed"] = int(sum(t.reached_sensed for t in trials))
    out["trials"] = [asdict(t) for t in trials]
    return out


def held_out_actuations(ds: Any, policy: Pose2ActPolicy, seed: int) -> Array:
    """Actuations (M, 9) of the dataset rows the policy's training held out (its test split),
    shuffled by `seed`."""
    split = policy.info.get("split", {})
    test = np.asarray(split.get("test", []))
    rows = np.flatnonzero(np.isin(ds.index, test) & ds.usable())
    rows = np.random.default_rng(seed).permutation(rows)
    return np.asarray(ds.applied[rows], dtype=float)
