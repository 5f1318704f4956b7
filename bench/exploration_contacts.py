"""Contacts during exploration (issue 16): the viewpoints of a reach driven on the PyBullet arm,
each move's contacts with the scene read from the simulator's truth, and how far the physical
soft segment hangs below the constant-curvature model the planner checks.

    python -m bench.exploration_contacts [--scenes open,holes] [--seeds 1000-1003] [--rounds 1]

A case follows the service's exploration (`server.orchestrator.sensing`): the initial views,
back home, then (with `--rounds`) reconstruct, detect and, while the goal is not found or not
confirmed, one round of next-best views from home and back, as the perception worker serves
them. Development seeds are 1000-1019; the truth here scores, nothing the robot runs reads it.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from bench.eval.trials import draw_goal
from hyreach.backbone import soft_frames
from hyreach.occupancy import OccupancyGrid
from hyreach.se3 import Array
from sim_backend.pybullet.backend import PyBulletArm
from sim_backend.pybullet.contact_tally import ContactAccumulator
from sim_backend.scenes import instantiate, load_scene
from workers.perception.exploration import initial_viewpoints, next_best_views
from workers.perception.goal import find_goal
from workers.perception.grid_builder import build_grid
from workers.perception.reconstructor import StereoReconstructor

SCENES = ("open", "obstacle", "clutter", "holes")
DEV_SEEDS = range(1000, 1020)


@dataclass
class MoveRecord:
    """One commanded move: its contacts (soft segment with tip, rigid links) and the soft
    segment's departure from the CC model at the joint angles it held, m (truth)."""

    scene: str
    seed: int
    round: int
    index: int
    to: str  # "view" or "home"
    legs: int = 1  # commands the move took (transit steps and the target)
    soft_samples: int = 0
    rigid_samples: int = 0
    max_soft_links: int = 0
    soft_objects: list[str] = field(default_factory=list)
    rigid_objects: list[str] = field(default_factory=list)
    sag_m: float = 0.0  # most the body's lowest soft point lay below the model's
    deviation_m: float = 0.0  # farthest a soft link origin lay from the model's backbone
    swing_ratio: float = 0.0  # the most a soft point's deviation was of its arc length
    lowest_soft_z_m: float = 1.0  # lowest soft link origin, world z


class _Probe(ContactAccumulator):
    """The backend's contact tally, also measuring the soft body against the CC model at every
    sample (the true joint angles and the commanded pressures): each soft link's origin (arc
    length h/2 + k h, the tip at L) against the model's backbone point at the same arc length."""

    def __init__(self, arm: PyBulletArm) -> None:
        super().__init__()
        self.arm = arm
        self.sag = self.deviation = self.ratio = 0.0
        self.lowest = 1.0
        links = sorted(arm._soft_link_idx)
        n, length = len(links), arm.arm.soft.length
        self.links = [*links, arm._tip_idx]
        self.s = np.r_[(np.arange(n) + 0.5) * length / n, length]

    def sample(
        self,
        pb: Any,
        arm_id: int,
        soft_links: set[int],
        names: dict[int, str],
        link_names: dict[int, str] | None = None,
    ) -> None:
        super().sample(pb, arm_id, soft_links, names, link_names)
        if self._soft_now or self._rigid_now:
            return  # a contact bends the body: that is not the model's error
        a = self.arm
        q = [s[0] for s in pb.getJointStates(arm_id, a._rigid_idx)]
        true = np.array(
            [pb.getLinkState(arm_id, j, computeForwardKinematics=True)[4] for j in self.links]
        )
        model = soft_frames(np.r_[q, a._pressures][None], a.arm, self.s)[0, :, :3, 3]
        gap = np.linalg.norm(true - model, axis=1)
        self.sag = max(self.sag, float((model[:, 2] - true[:, 2]).max()))
        self.deviation = max(self.deviation, float(gap.max()))
        self.ratio = max(self.ratio, float((gap / self.s).max()))
        self.lowest = min(self.lowest, float(true[:, 2].min()))


def _move(arm: PyBulletArm, u: Array, rec: MoveRecord, safe: Any | None) -> Array:
    """Command `u` (9,), through `transit`'s steps from where the arm is when `safe` (a
    `SafeMoves`) is given (as the service does), else directly; `rec` gets the contacts."""
    probe = _Probe(arm)
    arm.contact_tally = probe
    ways = np.asarray(u, dtype=float)[None]
    if safe is not None:
        from workers.perception.safe_moves import transit

        js = arm.joint_state()
        ways = transit(np.r_[js.positions, js.pressures], u, safe)
    for way in ways:
        report = arm.actuate(way)
    t = probe.report()
    rec.legs = len(ways)
    rec.soft_samples, rec.rigid_samples = t.soft_samples, t.rigid_samples
    rec.max_soft_links = t.max_soft_links
    rec.soft_objects, rec.rigid_objects = list(t.soft_objects), list(t.rigid_objects)
    rec.sag_m, rec.deviation_m, rec.lowest_soft_z_m = probe.sag, probe.deviation, probe.lowest
    rec.swing_ratio = probe.ratio
    return np.asarray(report.applied, dtype=float)


def _safe(grid: OccupancyGrid | None, arm: PyBulletArm, direct: bool) -> Any | None:
    if direct:
        return None
    from workers.perception.safe_moves import SafeMoves

    return SafeMoves(grid, arm.arm)


def explore_case(
    scene: str, seed: int, rounds: int = 0, views: int = 16, extra: int = 6, direct: bool = False
) -> list[MoveRecord]:
    """Every move of one reach's exploration on scene instance `seed`: `views` initial views
    and home, then up to `rounds` rounds of `extra` next-best views (each from home, back home)
    while the goal is not found or not confirmed. Each move goes through `transit`'s steps, as
    the service moves the arm; `direct`: one command per move (the service before issue 16)."""
    inst = instantiate(load_scene(scene), seed)
    _, phrase = draw_goal(scene, seed)
    out: list[MoveRecord] = []
    with PyBulletArm() as arm:
        arm.reset(inst.scene, seed)
        home = np.asarray(inst.scene.home, dtype=float)
        visited: list[Array] = []
        captures = []
        plan = initial_viewpoints(home, arm.arm)[:views]
        grid: OccupancyGrid | None = None
        for r in range(rounds + 1):
            safe = _safe(grid, arm, direct)
            for u in plan:
                rec = MoveRecord(scene, seed, r, len(out), "view")
                visited.append(_move(arm, u, rec, safe))
                captures.append(arm.capture())
                out.append(rec)
            rec = MoveRecord(scene, seed, r, len(out), "home")
            _move(arm, home, rec, safe)
            out.append(rec)
            if r == rounds:
                break
            cloud = StereoReconstructor().reconstruct(captures)
            grid = build_grid(cloud, captures, None, np.array(visited), arm.arm)
            reply, _ = find_goal(phrase, captures, cloud, grid)
            if reply.found and reply.hint is None:
                break
            hint = None if reply.hint is None else np.asarray(reply.hint)
            plan, _ = next_best_views(grid, home, np.array(visited), arm.arm, extra, hint)
            if len(plan) == 0:
                break
    return out


def summary(records: list[MoveRecord]) -> str:
    """A markdown table per scene: moves (and the commands they took), moves with soft / rigid
    contact, soft contact samples per move, the most soft links in contact at once, the worst
    departure of the contact-free body from the CC model."""
    lines = [
        "| scene | cases | moves (commands) | soft-contact moves | soft samples / move "
        "| rigid-contact moves | max soft links | objects | max deviation (cm) "
        "| max deviation / arc length | lowest soft z (cm) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for scene in dict.fromkeys(r.scene for r in records):
        rs = [r for r in records if r.scene == scene]
        objects = sorted({o for r in rs for o in r.soft_objects + r.rigid_objects})
        lines.append(
            f"| {scene} | {len({r.seed for r in rs})} | {len(rs)} ({sum(r.legs for r in rs)}) "
            f"| {sum(r.soft_samples > 0 for r in rs)} "
            f"| {sum(r.soft_samples for r in rs) / len(rs):.2f} "
            f"| {sum(r.rigid_samples > 0 for r in rs)} "
            f"| {max(r.max_soft_links for r in rs)} | {', '.join(objects) or '-'} "
            f"| {100 * max(r.deviation_m for r in rs):.1f} | {max(r.swing_ratio for r in rs):.2f} "
            f"| {100 * min(r.lowest_soft_z_m for r in rs):.1f} |"
        )
    return "\n".join(lines)


def _seeds(text: str) -> list[int]:
    if "-" in text:
        lo, hi = (int(x) for x in text.split("-"))
        return list(range(lo, hi + 1))
    return [int(x) for x in text.split(",")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--seeds", default="1000-1003", help="e.g. 1000-1003 or 1000,1007")
    ap.add_argument("--rounds", type=int, default=0, help="next-best-view rounds (perception)")
    ap.add_argument("--direct", action="store_true", help="one command per move (no transit)")
    ap.add_argument("--json", action="store_true", help="every move's record as JSON lines")
    args = ap.parse_args()
    seeds = _seeds(args.seeds)
    if any(s not in DEV_SEEDS for s in seeds):
        ap.error("use development seeds 1000-1019 only")
    records = []
    for scene in args.scenes.split(","):
        for seed in seeds:
            case = explore_case(scene, seed, args.rounds, direct=args.direct)
            records += case
            if args.json:
                for r in case:
                    print(json.dumps(asdict(r)))
            bad = [f"{r.index}:{r.to}({r.max_soft_links})" for r in case if r.soft_samples]
            print(f"# {scene} {seed}: {len(case)} moves, soft contact in {bad or 'none'}")
    print(summary(records))


if __name__ == "__main__":
    main()
