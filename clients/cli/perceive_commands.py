"""`hyreach perceive`: explore, reconstruct and find a goal on the simulated arm, and write what
perception saw (point cloud, grid, annotated tip images, JSON)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np


def perceive_on_scene(
    scene: str, seed: int, goal: str, out: Path, reconstructor: str = "stereo", rounds: int = 2
) -> dict[str, Any]:
    """Run perception in a fresh instance of `scene` and write its outputs under `out`."""
    import cv2

    from sim_backend.pybullet.backend import PyBulletArm
    from sim_backend.pybullet.snapshot import write_png
    from sim_backend.scenes import instantiate, load_scene
    from workers.perception.detection.query import parse_query
    from workers.perception.pipeline import perceive
    from workers.perception.reconstructor import make_reconstructor

    parse_query(goal)  # a malformed goal fails before the simulator starts
    inst = instantiate(load_scene(scene), seed)
    out.mkdir(parents=True, exist_ok=True)
    with PyBulletArm() as arm:
        arm.reset(inst.scene, seed)
        home = np.asarray(inst.scene.home, dtype=float)
        recon = make_reconstructor(reconstructor, arm.truth if reconstructor == "oracle" else None)
        run = perceive(arm, goal, home, reconstructor=recon, max_rounds=rounds)
        assert arm.truth is not None
        truth_goals = arm.truth.goal_positions()
    run.cloud.save_ply(out / "cloud.ply")
    run.grid.save(out / "grid.npz")
    images = []
    for i, (view, dets) in enumerate(zip(run.views, run.detections, strict=True)):
        img = view.rgb.copy()
        for d in dets:
            x0, y0, x1, y1 = d.box
            cv2.rectangle(img, (x0, y0), (x1, y1), (255, 255, 0), 1)
            cv2.putText(
                img,
                f"{d.score:.2f}",
                (x0, max(8, y0 - 2)),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.3,
                (255, 255, 0),
                1,
            )
        images.append(str(write_png(out / f"view_{i:02d}.png", img)))
    reply = run.reply
    result: dict[str, Any] = {
        "scene": inst.scene.name,
        "seed": seed,
        "goal": goal,
        "reconstructor": reconstructor,
        "found": reply.found,
        "label": reply.label,
        "target": reply.target.model_dump() if reply.target else None,
        "candidates": [c.model_dump() for c in reply.candidates],
        "touch_candidates": [c.model_dump() for c in reply.touch],
        "detections": [d.model_dump() for d in reply.detections],
        "views": len(run.views),
        "rounds": run.rounds,
        "points": len(run.cloud),
        "timings_s": run.timings,
        "outputs": {
            "cloud": str(out / "cloud.ply"),
            "grid": str(out / "grid.npz"),
            "images": images,
        },
    }
    if reply.target is not None:  # scoring only, from the simulator's truth (never used above)
        t = np.asarray(reply.target.position)
        result["truth_error_m"] = {
            name: round(float(np.linalg.norm(np.asarray(p) - t)), 4)
            for name, p in truth_goals.items()
        }
    (out / "perception.json").write_text(json.dumps(result, indent=2))
    return result


def cmd_perceive(args: argparse.Namespace) -> int:
    r = perceive_on_scene(
        args.scene, args.seed, args.goal, Path(args.out), args.reconstructor, args.rounds
    )
    brief = {k: v for k, v in r.items() if k not in ("detections", "outputs")}
    print(json.dumps(brief, indent=2))
    return 0 if r["found"] else 1


def add_parsers(sub: Any) -> None:
    p = sub.add_parser("perceive", help="explore, reconstruct and find a goal on the simulated arm")
    p.add_argument("--scene", required=True, help="built-in scene name or scene file")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--goal", required=True, help='what to find, e.g. "the red apple"')
    p.add_argument(
        "--reconstructor",
        choices=("stereo", "oracle"),
        default="stereo",
        help="stereo (RGB only, the default) or oracle (ablation: the simulator's depth)",
    )
    p.add_argument("--rounds", type=int, default=2, help="next-best-view rounds when not found")
    p.add_argument("--out", default="out/perception")
    p.set_defaults(func=cmd_perceive)
