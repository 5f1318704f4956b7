"""Perception results cached on disk for planning diagnostics: the grid, the target and the
detection reply one in-process perception run (`workers.perception.pipeline.perceive` on a
PyBullet arm, as the service runs it) produced for a scene instance, so planning can be rerun
on them in seconds.

Files: `<dir>/<scene>_<seed>.grid.npz` (the occupancy grid) and `<dir>/<scene>_<seed>.json`
(home (9,) rad/kPa, the reply, the true goal centre (m) for scoring, timings (s)).
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hyreach.occupancy import OccupancyGrid
from hyreach.se3 import Array
from sim_backend.ground_truth_grid import ground_truth_grid
from sim_backend.scenes import instantiate, load_scene
from workers.perception.messages import DetectionReply

CACHE_DIR = Path("out/planning_on_perception")


@dataclass(frozen=True)
class Perceived:
    """One perception run: `grid` as perception built it, `reply` its detection, `home` (9,)
    the start, `true_centre` (3,) m / `true_radius` m of the goal (scoring and the
    ground-truth comparison only), `timings` (s)."""

    scene: str
    seed: int
    goal: str
    home: Array
    grid: OccupancyGrid
    reply: DetectionReply
    true_centre: Array
    true_radius: float
    timings: dict[str, float]

    @property
    def error_m(self) -> float | None:
        """Located target centre to the true centre (m), None when not found."""
        t = self.reply.target
        if t is None:
            return None
        return float(np.linalg.norm(np.asarray(t.position) - self.true_centre))

    def truth_grid(self) -> OccupancyGrid:
        """The scene instance's ground-truth grid (an ablation's input, never the default)."""
        return ground_truth_grid(instantiate(load_scene(self.scene), self.seed))


def _goal_radius(scene: str, seed: int, goal: str) -> float:
    shape = instantiate(load_scene(scene), seed).goal(goal).shape
    r = getattr(shape, "radius", None)
    return float(r if r is not None else max(getattr(shape, "size", (0.05,))) / 2)


def run_perception(scene: str, seed: int, goal: str) -> Perceived:
    """Reset a PyBullet arm into `scene` instance `seed` and perceive "the <goal>" from home."""
    from sim_backend.pybullet.backend import PyBulletArm
    from workers.perception.pipeline import perceive

    inst = instantiate(load_scene(scene), seed)
    home = np.asarray(inst.scene.home, dtype=float)
    t0 = time.perf_counter()
    with PyBulletArm() as arm:
        arm.reset(inst.scene, seed)
        run = perceive(arm, f"the {goal}", home)
        assert arm.truth is not None
        true_centre = np.asarray(arm.truth.goal_positions()[goal], dtype=float)
    timings = dict(run.timings, wall_s=time.perf_counter() - t0, views=float(len(run.views)))
    return Perceived(
        scene,
        seed,
        goal,
        home,
        run.grid,
        run.reply,
        true_centre,
        _goal_radius(scene, seed, goal),
        timings,
    )


def save(p: Perceived, cache: Path = CACHE_DIR) -> Path:
    stem = cache / f"{p.scene}_{p.seed}"
    p.grid.save(stem.with_suffix(".grid.npz"))
    body = {
        "scene": p.scene,
        "seed": p.seed,
        "goal": p.goal,
        "home": p.home.tolist(),
        "reply": json.loads(p.reply.model_dump_json()),
        "true_centre": p.true_centre.tolist(),
        "true_radius": p.true_radius,
        "timings": p.timings,
    }
    path = stem.with_suffix(".json")
    path.write_text(json.dumps(body, indent=1))
    return path


def load(scene: str, seed: int, cache: Path = CACHE_DIR) -> Perceived | None:
    """The cached run, or None when there is none."""
    stem = cache / f"{scene}_{seed}"
    js, gp = stem.with_suffix(".json"), stem.with_suffix(".grid.npz")
    if not (js.exists() and gp.exists()):
        return None
    body = json.loads(js.read_text())
    return Perceived(
        body["scene"],
        int(body["seed"]),
        body["goal"],
        np.asarray(body["home"], dtype=float),
        OccupancyGrid.load(gp),
        DetectionReply.model_validate(body["reply"]),
        np.asarray(body["true_centre"], dtype=float),
        float(body["true_radius"]),
        {k: float(v) for k, v in body["timings"].items()},
    )


def perceived(
    scene: str, seed: int, goal: str = "red apple", refresh: bool = False, cache: Path = CACHE_DIR
) -> Perceived:
    """The cached perception run of (scene, seed), running and caching it when missing."""
    if not refresh:
        hit = load(scene, seed, cache)
        if hit is not None and hit.goal == goal:
            return hit
    p = run_perception(scene, seed, goal)
    save(p, cache)
    return p
