"""Img2Act execution and evaluation on the simulated arm. Closed loop on images: capture,
predict from (current image, goal image), safety-filter, apply, for a fixed step budget (Img2Act
has no pose feedback; it stops early once the command stops changing). The goal image is
captured at the goal actuation beforehand (Img2Act needs it at inference); truth scores."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from hyreach.se3 import Array
from workers.control.evaluate import truth_error
from workers.control.img2act.data import downsample
from workers.control.img2act.train import Img2ActPolicy
from workers.control.safety import RateLimits, SafetyFilter

if TYPE_CHECKING:
    from sim_backend.pybullet.backend import PyBulletArm


@dataclass
class ImgTrial:
    init_cm: float
    open_cm: float
    closed_cm: float
    closed_deg: float
    steps: int


def evaluate_img2act(
    arm: PyBulletArm,
    policy: Img2ActPolicy,
    goal_actuations: Array,
    home: Array,
    max_steps: int = 12,
    limit: int = 10,
) -> list[ImgTrial]:
    """Trials from `home` to contact-free goals reached by `goal_actuations` (M, 9)."""
    a = arm
    assert a.truth is not None
    info = a.describe()
    rate = SafetyFilter(info.lower, info.upper, RateLimits(), policy.u_lo, policy.u_hi)
    one_shot = SafetyFilter(
        info.lower, info.upper, RateLimits(max_joint_step=10, max_pressure_step=1e3)
    )
    trials = []
    for u_goal in goal_actuations:
        rep = a.actuate(u_goal)
        c = a.truth.contacts()
        if not rep.settled or c.rigid or c.soft:
            continue
        T_goal = a.truth.true_tip_pose()
        goal_img = downsample(a.capture().rgb)
        a.actuate(home)
        init = truth_error(a, T_goal)[0]
        cmd = one_shot(policy.predict(downsample(a.capture().rgb), goal_img), home)
        a.actuate(cmd.applied)
        open_cm = truth_error(a, T_goal)[0]
        u_prev = a.actuate(home).applied
        steps = 0
        for steps in range(1, max_steps + 1):  # noqa: B007
            cmd = rate(policy.predict(downsample(a.capture().rgb), goal_img), u_prev)
            u_prev_old, u_prev = u_prev, a.actuate(cmd.applied).applied
            if (
                np.abs(u_prev - u_prev_old)[:6].max() < 0.005
                and np.abs(u_prev - u_prev_old)[6:].max() < 1.0
            ):
                break
        cm, deg = truth_error(a, T_goal)
        trials.append(ImgTrial(init, open_cm, cm, deg, steps))
        if len(trials) >= limit:
            break
    a.actuate(home)
    return trials
