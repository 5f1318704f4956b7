"""The Img2Act baseline as the paper runs it: no planner, a goal image given. In-process on a
PyBullet arm: the goal image is taken at a goal configuration for the goal object (the planner's
goal on the scene's true grid: the operator's "here is what the goal looks like", which the
paper's baseline needs), the scene is reset, and the per-scene network drives the arm in
closed loop on images alone; the simulator's truth scores the end as for every method.

A scene without a trained per-scene model is recorded "not run (no model)": no numbers are
made up for it."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from bench.eval.records import TrialRecord
from bench.eval.trials import BUILTINS, TrialSpec
from hyreach.errors import HyReachError
from hyreach.scene.schema import Scene
from hyreach.scoring import sr_2cm, sr_touch
from sim_backend.scenes import SceneCatalog

MAX_STEPS = 12  # closed-loop image steps, as workers.control.img2act.run


def default_models() -> str:
    """The committed per-scene checkpoints' pattern, wherever the package is (a checkout or
    site-packages)."""
    from workers.control.img2act.policy import CHECKPOINT_DIR

    return str(CHECKPOINT_DIR / "{scene}.pt")


def model_path(pattern: str, scene: str) -> Path:
    return Path(pattern.format(scene=scene))


def _goal_actuation(scene: Scene, seed: int, goal: str) -> np.ndarray | None:
    """(9,) a collision-checked goal configuration for `goal` planned on the true grid (the
    goal image's pose), or None when none is found."""
    from hyreach.approach import approach_candidates
    from hyreach.arm_description import DEFAULT_ARM
    from hyreach.primitive_sdf import bounding_box
    from sim_backend.ground_truth_grid import ground_truth_grid
    from sim_backend.scenes import instantiate
    from workers.planning.planner import plan_path
    from workers.planning.problem import PlannerSettings, PlanningError

    inst = instantiate(scene, seed)
    lo, hi = bounding_box(inst.goal(goal).shape)
    grid = ground_truth_grid(inst)
    cands = approach_candidates(
        grid, (lo + hi) / 2, float(np.max(hi - lo) / 2), towards=np.array([0.3, 0.0, 0.5])
    )
    if not cands:
        return None
    try:
        plan = plan_path(
            grid, DEFAULT_ARM, np.asarray(inst.scene.home, float), cands[:4],
            PlannerSettings(seed=seed % 1000, time_budget=4.0),
        )  # fmt: skip
    except PlanningError:
        return None
    return np.asarray(plan.waypoints[-1], float)


def run_img2act_trial(
    spec: TrialSpec, out: Path, pattern: str, scenes: SceneCatalog = BUILTINS
) -> TrialRecord:
    """One Img2Act trial (see the module docstring); `scenes` resolves its scene's name."""
    path = model_path(pattern, spec.scene)
    if not path.exists():
        return TrialRecord.for_spec(
            spec, status="not_run", note=f"no Img2Act model for scene {spec.scene} ({path})"
        )
    from sim_backend.pybullet.backend import PyBulletArm
    from workers.control.img2act.data import downsample
    from workers.control.img2act.train import Img2ActPolicy
    from workers.control.safety import RateLimits, SafetyFilter

    try:
        policy = Img2ActPolicy.load(path)
    except (HyReachError, ValueError, RuntimeError, KeyError) as exc:
        return TrialRecord.for_spec(
            spec, status="not_run", note=f"no usable Img2Act model for scene {spec.scene}: {exc}"
        )
    started, t0 = time.time(), time.perf_counter()
    scene = scenes.load(spec.scene)
    u_goal = _goal_actuation(scene, spec.scene_seed, spec.goal_object)
    t_goal = time.perf_counter() - t0
    with PyBulletArm() as arm:
        arm.reset(scene, spec.scene_seed)
        assert arm.truth is not None
        home = arm.joint_state()
        u = np.r_[home.positions, home.pressures]
        if u_goal is None:
            why = "no goal configuration for the goal image"
            rec = TrialRecord.for_spec(spec, status="done", state="FAILED", reason=why)
            return rec.model_copy(update={"wall_s": round(time.perf_counter() - t0, 3)})
        arm.actuate(u_goal)
        goal_img = downsample(arm.capture().rgb)
        at_goal = arm.truth.snapshot(spec.goal_object)  # how good the goal image's pose is
        arm.reset(scene, spec.scene_seed)  # the trial starts from a fresh scene
        init = arm.truth.snapshot(spec.goal_object)
        info = arm.describe()
        rate = SafetyFilter(info.lower, info.upper, RateLimits(), policy.u_lo, policy.u_hi)
        t_run = time.perf_counter()
        steps = 0
        for steps in range(1, MAX_STEPS + 1):  # noqa: B007
            cmd = rate(policy.predict(downsample(arm.capture().rgb), goal_img), u)
            u_old, u = u, arm.actuate(cmd.applied).applied
            if np.abs(u - u_old)[:6].max() < 0.005 and np.abs(u - u_old)[6:].max() < 1.0:
                break
        end = arm.truth.snapshot(spec.goal_object)
    return TrialRecord.for_spec(
        spec,
        status="done",
        state="DONE",
        reason=f"{steps} image steps",
        scored=True,
        sr_2cm=sr_2cm(end),
        sr_touch=sr_touch(end),
        trans_err_cm=round(100 * max(0.0, end.surface_distance_m), 3),
        init_delta_cm=round(100 * init.surface_distance_m, 3),
        rigid_contacts=end.tally.rigid_motions,
        soft_contacts=end.tally.soft_motions,
        self_contacts=end.tally.self_motions,
        self_pairs=list(end.tally.self_pairs),
        visible_pixels=end.visible_pixels,
        timings_s={
            "goal_image": round(t_goal, 3),
            "executing": round(time.perf_counter() - t_run, 3),
        },
        wall_s=round(time.perf_counter() - t0, 3),
        started=started,
        note=(
            "in-process (Img2Act has no planner); goal image at a true-grid goal configuration "
            f"{100 * at_goal.surface_distance_m:.1f} cm from the goal's surface"
            f"{'' if sr_2cm(at_goal) else ' (itself not SR@2cm)'}"
        ),
    )
