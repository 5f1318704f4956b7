"""`hyreach scenes` (the scenes an arm node serves by name) and `hyreach sim ...`: look at the
simulated world."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hyreach.errors import HyReachError
from hyreach.se3 import matrix_to_quat

if TYPE_CHECKING:
    from sim_backend.scenes import SceneCatalog


def _pose_json(T: Any) -> dict[str, list[float]]:
    return {
        "position_m": [round(float(x), 5) for x in T[:3, 3]],
        "quaternion_xyzw": [round(float(x), 6) for x in matrix_to_quat(T[:3, :3])],
    }


def scene_rows(catalog: SceneCatalog) -> list[dict[str, Any]]:
    """Every scene `catalog` resolves, by name: its description and goal objects, and where it
    comes from (`source`: "built-in" or the file); a file that does not load has `error`."""
    from sim_backend.scenes.catalog import one_line

    files = catalog.files()
    rows: list[dict[str, Any]] = []
    for name in catalog.names():
        source = str(files[name][0]) if name in files else "built-in"
        try:
            scene = catalog.load(name)
        except HyReachError as exc:
            rows.append({"name": name, "source": source, "error": one_line(exc)})
            continue
        goals = [g.name for g in scene.goals] + (
            [f.name for f in scene.plant.fruits] if scene.plant else []
        )
        row = {"name": name, "source": source, "description": scene.description, "goals": goals}
        rows.append(row)
    return rows


def cmd_scenes(args: argparse.Namespace) -> int:
    """List the scenes an arm node would serve: the scene files of `--scenes-dir` (else
    HYREACH_SCENES_DIR) by stem, and the built-ins. Exit 1 when a file there does not load."""
    from clients.cli.worker_commands import scene_catalog

    rows = scene_rows(scene_catalog(args.scenes_dir))
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        for r in rows:
            print(f"{r['name']:<10} {r.get('description', '')}".rstrip())
            if r["source"] != "built-in":
                print(f"{'':<10} file: {r['source']}")
            if "error" in r:
                print(f"{'':<10} does not load: {r['error']}")
            else:
                print(f"{'':<10} goals: {', '.join(r['goals'])}")
    return 1 if any("error" in r for r in rows) else 0


def snapshot(scene: str, seed: int, out: Path, backend: str = "pybullet") -> dict[str, Any]:
    """Reset a simulated arm in `scene` and write the tip-camera and third-person PNGs."""
    from sim_backend.config import PyBulletConfig, RigidOnlyConfig
    from sim_backend.pybullet.backend import PyBulletArm
    from sim_backend.pybullet.snapshot import third_person_rgb, write_png

    config = RigidOnlyConfig() if backend == "rigid-only" else PyBulletConfig()
    with PyBulletArm(config) as arm:
        pose = arm.reset(scene, seed)
        view = arm.capture()
        label = Path(scene).stem
        tip_png = write_png(out / f"{label}_seed{seed}_tip.png", view.rgb)
        world_png = write_png(out / f"{label}_seed{seed}_world.png", third_person_rgb(arm))
        return {
            "scene": label,
            "seed": seed,
            "backend": backend,
            "files": {"tip_camera": str(tip_png), "third_person": str(world_png)},
            "tip_pose_sensed": _pose_json(pose.T_world_tip),
            "camera_pose_sensed": _pose_json(view.T_world_cam),
        }


def cmd_snapshot(args: argparse.Namespace) -> int:
    scenes = args.scene
    results = []
    for scene in scenes:
        results.append(snapshot(scene, args.seed, Path(args.out), args.backend))
    print(json.dumps(results[0] if len(results) == 1 else results, indent=2))
    return 0


def cmd_calibrate(args: argparse.Namespace) -> int:
    """Fit the CC pressure -> curvature map to the simulated segment and report the model error."""
    from dataclasses import asdict

    from sim_backend.calibration import calibrate
    from sim_backend.pybullet.backend import PyBulletArm

    with PyBulletArm() as arm:
        report = calibrate(
            arm, scene=args.scene, levels=args.levels, n_poses=args.poses, seed=args.seed
        )
    text = json.dumps(asdict(report), indent=2)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text + "\n")
    print(text)
    return 0


def cmd_urdf(args: argparse.Namespace) -> int:
    """Write the arm's URDF (loadable by RViz and other simulators)."""
    from hyreach.arm_description import DEFAULT_ARM
    from sim_backend.config import SoftPhysics
    from sim_backend.pybullet.urdf import build_urdf

    text, _ = build_urdf(DEFAULT_ARM, SoftPhysics(), rigid_only=args.rigid_only)
    if args.out == "-":
        sys.stdout.write(text)
    else:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text)
        print(json.dumps({"urdf": args.out, "rigid_only": args.rigid_only}))
    return 0


def add_parsers(sub: Any) -> None:
    """Register `scenes` and `sim` on the top-level subparsers."""
    p = sub.add_parser(
        "scenes", help="list the scenes by name: the scenes directories' files, the built-ins"
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument(
        "--scenes-dir",
        action="append",
        default=None,
        metavar="DIR",
        help="also list the scene files here, by stem (repeatable, searched first, as an arm "
        "node does; default HYREACH_SCENES_DIR, os.pathsep-separated)",
    )
    p.set_defaults(func=cmd_scenes)

    sim = sub.add_parser("sim", help="the simulated arm").add_subparsers(
        dest="sim_cmd", required=True
    )
    s = sim.add_parser("snapshot", help="tip-camera and third-person PNGs of a scene")
    s.add_argument(
        "--scene",
        action="append",
        required=True,
        help="built-in scene name or scene file; repeat for several",
    )
    s.add_argument("--seed", type=int, default=0, help="trial seed (randomisation, noise)")
    s.add_argument("--out", default="out/snapshots", help="output folder")
    s.add_argument("--backend", choices=("pybullet", "rigid-only"), default="pybullet")
    s.set_defaults(func=cmd_snapshot)

    c = sim.add_parser("calibrate", help="fit the CC model to the simulated soft segment")
    c.add_argument("--levels", type=int, default=5, help="pressure levels per chamber")
    c.add_argument("--poses", type=int, default=4, help="working poses for the error report (<= 4)")
    c.add_argument("--scene", default="open", help="scene to calibrate in")
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--out", default=None, help="also write the JSON report here")
    c.set_defaults(func=cmd_calibrate)

    r = sim.add_parser("urdf", help="write the hybrid arm's URDF")
    r.add_argument("--out", default="-", help="file, or - for standard output")
    r.add_argument("--rigid-only", action="store_true", help="the Rigid Only variant")
    r.set_defaults(func=cmd_urdf)


def run_guarded(func: Any, args: argparse.Namespace) -> int:
    """Run a command; a HyReach error becomes a one-line message and exit code 2."""
    try:
        return int(func(args))
    except HyReachError as exc:
        print(f"hyreach: error: {exc}", file=sys.stderr)
        return 2
