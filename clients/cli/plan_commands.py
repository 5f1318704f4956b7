"""`hyreach plan`: plan a reach on a scene's ground-truth grid and show it."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from hyreach.errors import LimitError


def plan_on_scene(
    scene: str, seed: int, goal: str, tau: int, method: str, budget: float, out: Path
) -> dict[str, Any]:
    """Plan from the scene's home to `goal` on the true grid (an ablation-style oracle grid: the
    planner itself only ever reads a grid), write JSON and a picture, return the summary."""
    from hyreach.approach import approach_candidates
    from hyreach.arm_description import DEFAULT_ARM
    from hyreach.backbone import backbone_points
    from hyreach.primitive_sdf import bounding_box
    from sim_backend.ground_truth_grid import ground_truth_grid
    from sim_backend.pybullet.backend import PyBulletArm
    from sim_backend.pybullet.snapshot import draw_path, third_person_rgb, write_png
    from sim_backend.scenes import instantiate, load_scene
    from workers.planning.planner import plan_path
    from workers.planning.problem import PlannerSettings, PlanningError

    inst = instantiate(load_scene(scene), seed)
    if goal not in inst.goal_names:
        raise LimitError(f"no goal object {goal!r} in {inst.scene.name}; goals: {inst.goal_names}")
    obj = inst.goal(goal)
    lo, hi = bounding_box(obj.shape)
    centre, radius = (lo + hi) / 2, float(np.max(hi - lo) / 2)
    grid = ground_truth_grid(inst)
    cands = approach_candidates(grid, centre, radius, towards=np.array([0.3, 0.0, 0.5]))
    if not cands:
        raise LimitError(f"{goal!r} has no approach direction through free space")
    start = np.asarray(inst.scene.home, dtype=float)
    settings = PlannerSettings(method=method, tau=tau, time_budget=budget, seed=seed)
    label = f"{Path(scene).stem}_seed{seed}_{goal.replace(' ', '_')}_{method}"
    out.mkdir(parents=True, exist_ok=True)
    try:
        plan = plan_path(grid, DEFAULT_ARM, start, cands, settings)
    except PlanningError as exc:
        result = {
            "scene": inst.scene.name,
            "seed": seed,
            "goal": goal,
            "method": method,
            "ok": False,
            "reason": exc.reason,
            "message": str(exc),
        }
        (out / f"{label}.json").write_text(json.dumps(result, indent=2))
        return result
    with PyBulletArm() as arm:
        arm.reset(inst.scene, seed)
        picture = third_person_rgb(arm)
    bb = backbone_points(plan.waypoints, DEFAULT_ARM).points
    png = write_png(out / f"{label}.png", draw_path(picture, bb, plan.tip_poses[:, :3, 3]))
    result = {
        "scene": inst.scene.name,
        "seed": seed,
        "goal": goal,
        "method": method,
        "tau": tau,
        "ok": True,
        "goal_candidate": cands[plan.goal_index].model_dump(),
        "waypoints": plan.waypoints.round(5).tolist(),
        "tip_positions_m": plan.tip_poses[:, :3, 3].round(5).tolist(),
        "rigid_hits": plan.rigid_hits.tolist(),
        "soft_hits": plan.soft_hits.tolist(),
        "cost": plan.cost,
        "raw_cost": plan.raw_cost,
        "iterations": plan.iterations,
        "timings_s": plan.timings,
        "picture": str(png),
    }
    (out / f"{label}.json").write_text(json.dumps(result, indent=2))
    return result


def cmd_plan(args: argparse.Namespace) -> int:
    r = plan_on_scene(
        args.scene,
        args.seed,
        args.goal_object,
        args.tau,
        args.method,
        args.time_budget,
        Path(args.out),
    )
    brief = {k: v for k, v in r.items() if k not in ("waypoints", "tip_positions_m")}
    print(json.dumps(brief, indent=2))
    return 0 if r["ok"] else 1


def add_parsers(sub: Any) -> None:
    p = sub.add_parser("plan", help="plan a reach on a scene's ground-truth grid")
    p.add_argument("--scene", required=True, help="built-in scene name or scene file")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--goal-object", required=True, help='goal object name, e.g. "red apple"')
    p.add_argument("--tau", type=int, default=6, help="soft samples allowed in contact (0..25)")
    p.add_argument("--method", choices=("ours", "no-shape", "rigid-only"), default="ours")
    p.add_argument("--time-budget", type=float, default=3.0, help="s")
    p.add_argument("--out", default="out/plans")
    p.set_defaults(func=cmd_plan)
