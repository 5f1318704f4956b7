"""`hyreach img2act collect | train | eval`: the Img2Act baseline per scene (issue 5, item 5).

    hyreach img2act collect --scene open --count 800 --out out/control/img2act_open
    hyreach img2act train --scene open --data out/control/img2act_open [more dirs]
    hyreach img2act train --scene obstacle --data out/control/img2act_obstacle \
        --init workers/control/img2act/checkpoints/open.pt
    hyreach img2act eval --scene open --trials 20 --json
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any, Literal

from pydantic import ValidationError

from hyreach.errors import ConfigError

SCENES = ("open", "obstacle", "holes", "clutter")
HOME = (2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0)


def _positive(name: str, value: int) -> None:
    if value <= 0:
        raise ConfigError(f"--{name} must be a positive integer, got {value}")


def cmd_collect(args: argparse.Namespace) -> int:
    """Collect (resumably) the scene's image dataset by the sweep."""
    from workers.control.img2act.data import collect_images, load_meta
    from workers.control.sweep import SweepSpec

    _positive("count", args.count)
    _positive("chunk", args.chunk)
    spec = SweepSpec(n_samples=args.count, seed=args.seed)
    path = collect_images(
        spec, args.out, args.scene, chunk=args.chunk, start=args.start, stop=args.stop,
        scene_seed=args.scene_seed,
    )  # fmt: skip
    meta = load_meta(path)
    keys = ("n_samples", "n_usable", "n_contact", "samples_per_min_per_process")
    print(json.dumps({"dataset": str(path)} | {k: meta.get(k) for k in keys}))
    return 0


def _load_datasets(dirs: list[str]) -> tuple[Any, list[dict[str, Any]]]:
    from workers.control.img2act.data import concat_images, load_images, load_meta

    parts = [load_images(d) for d in dirs]
    return concat_images(parts), [load_meta(d) | {"path": str(d)} for d in dirs]


def cmd_train(args: argparse.Namespace) -> int:
    """Train (or fine-tune from --init) the scene's Img2Act network; write its checkpoint."""
    from workers.control.img2act.model import NetConfig
    from workers.control.img2act.policy import Img2ActPolicy, checkpoint_path
    from workers.control.img2act.train import TrainConfig, train_img2act
    from workers.control.sweep import SweepSpec

    _positive("epochs", args.epochs)
    _positive("threads", args.threads)
    if args.lr <= 0:
        raise ConfigError(f"--lr must be positive, got {args.lr}")
    try:
        cfg = TrainConfig(
            epochs=args.epochs, lr=args.lr, seed=args.seed, threads=args.threads,
            aux_pose_weight=args.aux_pose_weight, max_background=args.max_background,
            net=NetConfig(hw=(args.height, args.width), goal_only=args.goal_only),
        )  # fmt: skip
    except ValidationError as e:
        err = e.errors()[0]
        where = ".".join(str(x) for x in err["loc"])
        raise ConfigError(f"bad training setting {where}: {err['msg']}") from None
    ds, metas = _load_datasets(args.data)
    scenes = {str(m["scene"]) for m in metas if m.get("scene") is not None}
    if scenes and scenes != {args.scene}:
        raise ConfigError(f"--data holds scene(s) {sorted(scenes)}, not {args.scene!r}")
    init = Img2ActPolicy.load(args.init) if args.init else None
    lo, hi = SweepSpec().bounds()
    meta = {
        "scene": args.scene,
        "datasets": [
            {k: m.get(k) for k in ("path", "n_samples", "n_usable", "sweep")} for m in metas
        ],
        "init_checkpoint": str(args.init) if args.init else None,
    }
    policy = train_img2act(ds, lo, hi, cfg, init=init, meta=meta)
    out = Path(args.out) if args.out else checkpoint_path(args.scene)
    policy.save(out)
    i = policy.info
    keys = ("n_samples", "n_usable", "n_trained_on", "best_epoch", "val_loss", "test_loss",
            "mean_predictor_val_loss", "seconds", "n_params")  # fmt: skip
    print(json.dumps({"checkpoint": str(out), "bytes": out.stat().st_size}
                     | {k: i[k] for k in keys}, indent=2))  # fmt: skip
    return 0


def cmd_eval(args: argparse.Namespace) -> int:
    """Open- and closed-loop Img2Act from home to the checkpoint's held-out goals (truth-scored)."""
    import numpy as np

    from sim_backend.pybullet.backend import PyBulletArm
    from workers.control.img2act.policy import Img2ActPolicy, checkpoint_path
    from workers.control.img2act.run import evaluate_img2act, summarise_img

    _positive("trials", args.trials)
    _positive("max-steps", args.max_steps)
    policy = Img2ActPolicy.load(args.checkpoint or checkpoint_path(args.scene))
    if policy.info.get("scene") not in (None, args.scene):
        raise ConfigError(
            f"the checkpoint was trained for scene {policy.info['scene']!r}, not {args.scene!r}"
        )
    goals = np.asarray(policy.info.get("test_actuations", []), float)
    if not len(goals):
        raise ConfigError("the checkpoint holds no held-out goals (test_actuations)")
    goals = np.random.default_rng(args.seed).permutation(goals)
    modes: tuple[Literal["direct", "delta"], ...] = (
        ("direct", "delta") if args.mode == "both" else (args.mode,)
    )
    with PyBulletArm() as arm:
        arm.reset(args.scene, args.seed)
        trials = evaluate_img2act(arm, policy, goals, np.asarray(HOME), args.max_steps,
                                  args.trials, modes)  # fmt: skip
    out = summarise_img(trials) | {"scene": args.scene, "modes": list(modes)}
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    for key, s in out.items():
        if isinstance(s, dict) and "median" in s:
            print(f"{key:<12} median {s['median']:7.2f}  mean {s['mean']:7.2f} +- {s['std']:6.2f}")
    print(f"trials {out['n']}, closed loop within 2 cm {100 * out['share_within_2cm']:.0f} %")
    return 0


def add_parsers(sub: Any) -> None:
    """Register `img2act` with its `collect`, `train` and `eval` subcommands."""
    p = sub.add_parser("img2act", help="the Img2Act baseline: collect, train, eval per scene")
    s = p.add_subparsers(dest="img2act_command", required=True)

    c = s.add_parser("collect", help="collect a scene's tip images by the sweep (resumable)")
    c.add_argument("--scene", required=True, choices=SCENES)
    c.add_argument("--count", type=int, required=True, help="sweep samples")
    c.add_argument("--out", required=True, help="dataset folder (chunks + images.npz)")
    c.add_argument("--seed", type=int, default=1, help="sweep seed")
    c.add_argument("--scene-seed", type=int, default=0, help="first chunk's scene instance")
    c.add_argument("--chunk", type=int, default=100)
    c.add_argument("--start", type=int, default=0, help="first sweep index (multiple of chunk)")
    c.add_argument("--stop", type=int, default=None, help="one past the last sweep index")
    c.set_defaults(func=cmd_collect)

    t = s.add_parser("train", help="train a scene's network (fine-tune with --init)")
    t.add_argument("--scene", required=True, choices=SCENES)
    t.add_argument("--data", required=True, nargs="+", help="image dataset folder(s)")
    t.add_argument("--init", default=None, help="checkpoint to fine-tune from")
    t.add_argument("--out", default=None, help="default: the committed checkpoint path")
    t.add_argument("--epochs", type=int, default=40)
    t.add_argument("--lr", type=float, default=2e-3)
    t.add_argument("--aux-pose-weight", type=float, default=1.0)
    t.add_argument(
        "--max-background",
        type=float,
        default=0.9,
        help="drop images with more empty background than this share (1: keep all)",
    )
    t.add_argument("--goal-only", action="store_true", help="ablation: ignore the current image")
    t.add_argument("--height", type=int, default=60, help="network input height, px")
    t.add_argument("--width", type=int, default=80, help="network input width, px")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--threads", type=int, default=1)
    t.set_defaults(func=cmd_train)

    e = s.add_parser("eval", help="open/closed loop on the checkpoint's held-out goals")
    e.add_argument("--scene", required=True, choices=SCENES)
    e.add_argument("--trials", type=int, default=10)
    e.add_argument("--checkpoint", default=None, help="default: the committed checkpoint")
    e.add_argument("--mode", choices=("direct", "delta", "both"), default="direct",
                   help="closed-loop rule (both: direct scored first, delta as extra)")  # fmt: skip
    e.add_argument("--max-steps", type=int, default=12)
    e.add_argument("--seed", type=int, default=0, help="scene instance and goal order")
    e.add_argument("--json", action="store_true")
    e.set_defaults(func=cmd_eval)
