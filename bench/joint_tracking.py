"""How closely the simulated arm's rigid joints follow the straight joint-space line the planner
checks, under each `PyBulletConfig.joint_profile`: a chain of equal steps from HOME to a goal
configuration near `obstacle`'s apple (IK), and per step the largest distance of any DH frame
(world, every physics step) from the frames along the commanded line, and the largest joint
overshoot past its target (the last step ends pressing on what it reaches, which can push a
joint past its target under either profile).

    python -m bench.joint_tracking [--steps 15]
"""

from __future__ import annotations

import argparse
import itertools
from typing import Any

import numpy as np

from hyreach import DEFAULT_ARM
from hyreach.arm_description import N_JOINTS
from hyreach.ik import solve_ik
from hyreach.rigid_fk import rigid_fk
from hyreach.se3 import Array
from sim_backend.config import PyBulletConfig
from sim_backend.pybullet.backend import PyBulletArm

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])
GOAL_TIP = np.array([0.82, 0.05, 0.10])  # m, above obstacle's apple, behind the crate
GOAL_APPROACH = np.array([0.2, 0.0, -0.98])


def goal_configuration() -> Array:
    """A configuration (9,) with the tip at `GOAL_TIP` along `GOAL_APPROACH` (IK near HOME)."""
    rng = np.random.default_rng(0)
    seeds = HOME[None].repeat(8, 0) + rng.normal(0, 0.1, (8, 9)) * np.r_[np.ones(6), np.zeros(3)]
    arm = DEFAULT_ARM
    u, pe, _ = solve_ik(
        arm, GOAL_TIP, GOAL_APPROACH, seeds, arm.actuation_lower, arm.actuation_upper
    )
    return u[int(np.argmin(pe))]


def track(profile: str, steps: int) -> list[tuple[float, float]]:
    """Per step of the chain: (largest frame distance from the line, m; overshoot, rad)."""
    goal = goal_configuration()
    chain = [HOME + (goal - HOME) * t for t in np.linspace(0.0, 1.0, steps + 1)]
    out = []
    with PyBulletArm(PyBulletConfig(joint_profile=profile)) as arm:
        arm.reset("obstacle", 1000)
        seen: list[Array] = []
        step = arm._control_step

        def recording(pb: Any, m: tuple[float, float]) -> float:
            seen.append(arm.joint_state().positions)
            return step(pb, m)

        for a, b in itertools.pairwise(chain):
            arm.actuate(a)
            seen.clear()
            arm._control_step = recording  # type: ignore[method-assign,assignment]
            try:
                arm.actuate(b)
            finally:
                del arm._control_step
            q = np.array(seen)
            line = a[:N_JOINTS] + np.linspace(0, 1, 101)[:, None] * (b - a)[:N_JOINTS]
            frames_line = rigid_fk(line, DEFAULT_ARM)[:, :, :3, 3]
            frames = rigid_fk(q, DEFAULT_ARM)[:, :, :3, 3]
            off = np.linalg.norm(frames_line[None] - frames[:, None], axis=-1).min(axis=1).max()
            d = (b - a)[:N_JOINTS]
            past = np.where(np.abs(d) > 1e-9, (q - b[:N_JOINTS]) * np.sign(d), 0.0).max()
            out.append((float(off), float(max(past, 0.0))))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=15)
    args = ap.parse_args()
    print(
        "| profile | steps | frame off the line, max / median (cm) | overshoot max / median (mrad)"
        " |"
    )
    print("| --- | --- | --- | --- |")
    for profile in ("target", "min-jerk"):
        rows = track(profile, args.steps)
        off = np.array([r[0] for r in rows]) * 100
        past = np.array([r[1] for r in rows]) * 1000
        print(
            f"| {profile} | {len(rows)} | {off.max():.2f} / {np.median(off):.2f} "
            f"| {past.max():.1f} / {np.median(past):.1f} |"
        )


if __name__ == "__main__":
    main()
