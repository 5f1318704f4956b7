"""Img2Act execution and evaluation on an arm. Closed loop on images alone: capture, predict
from (current image, goal image), safety-filter, apply, for at most `max_steps` steps; it
stops early once the command stops changing (Img2Act has no pose feedback, so no tolerance).

Two update rules (`mode`):
  * "direct" (the paper's Img2Act): u_{k+1} = f(I_k, I_goal);
  * "delta": u_{k+1} = u_k + f(I_k, I_goal) - f(I_k, I_k), the network's own estimate of where
    the arm is subtracted, so its bias near the goal cancels (a visual-servo form; still images
    only plus the command the controller itself sent).

`reach_with_img2act` is the entry point for the evaluation harness (contract in the README);
`evaluate_img2act` scores trials from home to held-out goal actuations with the simulator's
truth (scoring only)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from hyreach.errors import ConfigError
from hyreach.se3 import Array
from workers.control.evaluate import stats, truth_error
from workers.control.img2act.data import downsample
from workers.control.img2act.policy import Img2ActPolicy
from workers.control.safety import RateLimits, SafetyFilter

if TYPE_CHECKING:
    from sim_backend.pybullet.backend import PyBulletArm

Mode = Literal["direct", "delta"]
MAX_STEPS = 12
STILL_JOINT, STILL_PRESSURE = 0.005, 1.0  # rad, kPa: "the command stopped changing"


@dataclass
class ImgReach:
    """One image-driven reach: `applied` (9,) the last command, `steps` taken, `trace` the
    command per step (steps, 9), and the safety filter's interventions."""

    applied: Array
    steps: int
    trace: Array
    rejected: int = 0
    clipped: int = 0
    rate_limited: int = 0
    stopped_still: bool = False


def capture_goal_image(arm: Any, goal_actuation: Array, hw: tuple[int, int]) -> np.ndarray:
    """Drive `arm` to `goal_actuation` (9,) and return its tip image (h, w, 3) uint8 there."""
    arm.actuate(np.asarray(goal_actuation, float))
    return downsample(arm.capture().rgb, hw)


def reach_with_img2act(
    arm: Any,
    policy: Img2ActPolicy,
    goal_image: np.ndarray | None = None,
    goal_actuation: Array | None = None,
    home: Array | None = None,
    max_steps: int = MAX_STEPS,
    mode: Mode = "direct",
    rate: RateLimits | None = None,
) -> ImgReach:
    """Run one Img2Act reach on `arm` (any backend with `actuate`, `capture`, `describe`).

    The goal is `goal_image` (H, W, 3) uint8 (any size), or `goal_actuation` (9,): then the
    arm is driven there to capture it first. The reach starts at `home` (9,) (driven there
    first), or where the arm is when `home` is None (its measured joints and pressures).
    Every command passes the `SafetyFilter` (operating box = the network's output range)."""
    if (goal_image is None) == (goal_actuation is None):
        raise ConfigError("give exactly one of goal_image and goal_actuation")
    if max_steps < 1:
        raise ConfigError(f"max_steps must be >= 1, got {max_steps}")
    if mode not in ("direct", "delta"):
        raise ConfigError(f"mode must be 'direct' or 'delta', got {mode!r}")
    if goal_image is None:
        goal_image = capture_goal_image(arm, np.asarray(goal_actuation, float), policy.hw)
    goal = downsample(np.asarray(goal_image, dtype=np.uint8), policy.hw)
    if home is not None:
        u = arm.actuate(np.asarray(home, float)).applied
    else:
        js = arm.joint_state()
        u = np.r_[js.positions, js.pressures]
    info = arm.describe()
    safety = SafetyFilter(info.lower, info.upper, rate or RateLimits(), policy.u_lo, policy.u_hi)
    out = ImgReach(u.copy(), 0, np.empty((0, 9)))
    trace = []
    for step in range(1, max_steps + 1):
        cur = downsample(arm.capture().rgb, policy.hw)
        if mode == "direct":
            pred = policy.predict(cur, goal)
        else:
            both = policy.predict_batch(np.stack([cur, cur]), np.stack([goal, cur]))
            pred = u + both[0] - both[1]
        cmd = safety(pred, u)
        out.rejected += int(cmd.rejected)
        out.clipped += int(cmd.clipped.any())
        out.rate_limited += int(cmd.rate_limited.any())
        u_old, u = u, arm.actuate(cmd.applied).applied
        trace.append(u.copy())
        out.steps = step
        change = np.abs(u - u_old)
        if change[:6].max() < STILL_JOINT and change[6:].max() < STILL_PRESSURE:
            out.stopped_still = True
            break
    out.applied, out.trace = u, np.asarray(trace)
    return out


@dataclass
class ImgTrial:
    """Truth-scored: position error (cm) and orientation error (deg) to the goal's true tip
    pose; `init_cm` start-to-goal distance."""

    init_cm: float
    open_cm: float
    open_deg: float
    closed_cm: float
    closed_deg: float
    steps: int
    extra: dict[str, float] = field(default_factory=dict)


def evaluate_img2act(
    arm: PyBulletArm,
    policy: Img2ActPolicy,
    goal_actuations: Array,
    home: Array,
    max_steps: int = MAX_STEPS,
    limit: int = 10,
    modes: tuple[Mode, ...] = ("direct",),
) -> list[ImgTrial]:
    """Trials from `home` to the contact-free, settled goals reached by `goal_actuations`
    (M, 9), at most `limit`; the goal image is captured at each goal (as the paper). Open loop:
    one `direct` prediction from home, applied without rate limits; closed loop: the first of
    `modes` (the others go to `extra` as `<mode>_cm` / `<mode>_deg`)."""
    assert arm.truth is not None
    info = arm.describe()
    one_shot = SafetyFilter(
        info.lower, info.upper, RateLimits(max_joint_step=10, max_pressure_step=1e3),
        policy.u_lo, policy.u_hi,
    )  # fmt: skip
    trials = []
    for u_goal in goal_actuations:
        rep = arm.actuate(u_goal)
        c = arm.truth.contacts()
        if not rep.settled or c.rigid or c.soft:
            continue
        T_goal = arm.truth.true_tip_pose()
        goal_img = downsample(arm.capture().rgb, policy.hw)
        arm.actuate(home)
        init = truth_error(arm, T_goal)[0]
        cmd = one_shot(policy.predict(downsample(arm.capture().rgb, policy.hw), goal_img), home)
        arm.actuate(cmd.applied)
        open_cm, open_deg = truth_error(arm, T_goal)
        scores: dict[str, tuple[float, float, int]] = {}
        for mode in modes:
            r = reach_with_img2act(arm, policy, goal_img, home=home, max_steps=max_steps,
                                   mode=mode)  # fmt: skip
            scores[mode] = (*truth_error(arm, T_goal), r.steps)
        cm, deg, steps = scores[modes[0]]
        extra = {
            f"{m}_{k}": v
            for m in modes[1:]
            for k, v in zip(("cm", "deg"), scores[m][:2], strict=True)
        }
        trials.append(ImgTrial(init, open_cm, open_deg, cm, deg, steps, extra))
        if len(trials) >= limit:
            break
    arm.actuate(home)
    return trials


def summarise_img(trials: list[ImgTrial], within_cm: float = 2.0) -> dict[str, Any]:
    """Statistics per field, the share of closed-loop trials within `within_cm` (position,
    SR@2cm-style), and the trials."""
    cols = ("init_cm", "open_cm", "open_deg", "closed_cm", "closed_deg", "steps")
    out: dict[str, Any] = {c: stats([getattr(t, c) for t in trials]) for c in cols}
    for key in sorted({k for t in trials for k in t.extra}):
        out[key] = stats([t.extra.get(key, float("nan")) for t in trials])
    n = len(trials)
    out["n"] = n
    out[f"share_within_{within_cm:g}cm"] = (
        sum(t.closed_cm <= within_cm for t in trials) / n if n else float("nan")
    )
    out[f"open_share_within_{within_cm:g}cm"] = (
        sum(t.open_cm <= within_cm for t in trials) / n if n else float("nan")
    )
    out["trials"] = [asdict(t) for t in trials]
    return out
