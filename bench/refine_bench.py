"""The last waypoint's closed-loop correction: the network's differences against the arm
model's local inverse, on planned configurations inside and outside the network's training
range (`ExecutorConfig.refine`, `workers.control.model_step`).

    python -m bench.refine_bench [--quick] [--no-write]

Each trial feeds a straight path from home to a configuration forward (as the service runs a
plan), then refines on the model's tip pose of that configuration (the planner's waypoint).
Configurations are drawn around two postures: the final configuration of a clutter reach
(wrist_1 and wrist_3 far outside the sweep) and one inside the sweep. The open scene at seed 3;
the true tip scores the result, the executor sees only the tip pose sensor.
"""

from __future__ import annotations

import time

import numpy as np

from bench.report import machine_line, section_main
from hyreach import DEFAULT_ARM
from hyreach.backbone import tip_pose
from sim_backend.pybullet.backend import PyBulletArm
from workers.control.executor import Executor, ExecutorConfig
from workers.control.guarded import GuardedApproach
from workers.control.policy import Pose2ActPolicy

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])
POSTURES = (
    np.array([2.887, -0.593, 1.582, -4.024, -1.918, -1.269, 47.1, 68.9, 0.0]),
    HOME + np.array([0.3, 0.9, -0.6, -0.2, 0.1, 0.0, 30.0, 0.0, 20.0]),
)
SPREAD = np.r_[[0.25] * 6, [20.0] * 3]  # rad x6, kPa x3
MODES = ("network", "model", "auto")


def _configurations(n: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out: list[np.ndarray] = []
    while len(out) < n:
        u = POSTURES[len(out) % 2] + rng.uniform(-1.0, 1.0, 9) * SPREAD
        u[6:] = np.clip(u[6:], 0.0, 100.0)
        if tip_pose(u, DEFAULT_ARM)[0, 2, 3] >= 0.1:  # above the table
            out.append(u)
    return out


def run(quick: bool) -> str:
    policy = Pose2ActPolicy.load()
    lo, hi = policy.output_range
    configs = _configurations(4 if quick else 16, seed=0)
    rows: dict[tuple[str, bool], list[tuple[float, int]]] = {}
    t0 = time.perf_counter()
    with PyBulletArm() as arm:
        arm.reset("open", seed=3)
        for u in configs:
            inside = bool(np.all(u >= lo) and np.all(u <= hi))
            goal = tip_pose(u, DEFAULT_ARM)[0]
            path = HOME + np.linspace(0.0, 1.0, 5)[1:, None] * (u - HOME)
            for mode in MODES:
                arm.actuate(HOME)
                cfg = ExecutorConfig(refine=mode, approach=GuardedApproach(depth_m=0.0))
                result = Executor(arm, policy, cfg).run(
                    list(tip_pose(path, DEFAULT_ARM)), actuations=path
                )
                truth = arm.truth
                assert truth is not None
                err = float(np.linalg.norm(truth.true_tip_pose()[:3, 3] - goal[:3, 3]))
                rows.setdefault((mode, inside), []).append((100 * err, result.waypoints[-1].steps))
    lines = [
        "## Last-waypoint refinement: network against the model's local inverse",
        "",
        machine_line(),
        "",
        f"`python -m bench.refine_bench` ({len(configs)} configurations, "
        f"{time.perf_counter() - t0:.0f} s). True tip to the planned tip pose after the "
        "refinement, cm; steps of the last waypoint (feedforward included).",
        "",
        "| refine | planned configuration | n | median cm | max cm | median steps |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for mode in MODES:
        for inside in (True, False):
            v = np.array(rows.get((mode, inside), []), float).reshape(-1, 2)
            if len(v) == 0:
                continue
            where = "inside the training range" if inside else "outside it"
            lines.append(
                f"| {mode} | {where} | {len(v)} | {np.median(v[:, 0]):.2f} | "
                f"{v[:, 0].max():.2f} | {np.median(v[:, 1]):.0f} |"
            )
    return "\n".join(lines)


if __name__ == "__main__":
    section_main("refine", __doc__, run)
