"""`hyreach collect`, `hyreach train-controller`, `hyreach control-eval`: the learned
hybrid-arm controller (issue 5)."""

from __future__ import annotations

import argparse
import json
from typing import Any

DEFAULT_DATA = "out/control/open_sweep"
HOME = (2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0)


def cmd_collect(args: argparse.Namespace) -> int:
    """Collect (resumably) and/or merge the sweep dataset."""
    from workers.control.collect import collect_range, merge_chunks
    from workers.control.sweep import SweepSpec

    if not args.merge_only:
        spec = SweepSpec(n_samples=args.samples, seed=args.seed)
        collect_range(spec, args.out, args.start, args.stop, scene=args.scene)
    path = merge_chunks(args.out)
    meta = json.loads(path.with_suffix(".json").read_text())
    print(
        json.dumps(
            {"dataset": str(path)}
            | {k: meta[k] for k in ("n_samples", "n_usable", "samples_per_min_per_process")}
        )
    )
    return 0


def _train_config(args: argparse.Namespace) -> Any:
    from workers.control.train import TrainConfig

    return TrainConfig(
        input_format=args.format,
        epochs=args.epochs,
        batch_size=args.batch_size,
        lr=args.lr,
        width=args.width,
        bottleneck=args.bottleneck,
        n_blocks=args.blocks,
        seed=args.seed,
        threads=args.threads,
    )


def cmd_train(args: argparse.Namespace) -> int:
    """Train the controller from a dataset and write its checkpoint."""
    from workers.control.dataset import load_dataset
    from workers.control.policy import save_checkpoint
    from workers.control.train import train

    ds = load_dataset(args.dataset)
    result = train(ds, _train_config(args))
    path = save_checkpoint(result, args.out, ds.meta)
    last = result.history[-1]
    summary = {
        "checkpoint": str(path),
        "bytes": path.stat().st_size,
        "epochs": last["epoch"],
        "train_loss": last["train_loss"],
        "seconds": round(result.seconds, 1),
    } | result.metrics
    print(json.dumps(summary, indent=2))
    return 0


def cmd_eval(args: argparse.Namespace) -> int:
    """Open- and closed-loop errors on reachable goals in the simulated arm (truth-scored)."""
    import numpy as np

    from sim_backend.pybullet.backend import PyBulletArm
    from workers.control.evaluate import (
        evaluate,
        held_out_actuations,
        make_goals,
        random_goal_actuations,
        summarise,
    )
    from workers.control.policy import DEFAULT_CHECKPOINT, Pose2ActPolicy
    from workers.control.sweep import SweepSpec

    policy = Pose2ActPolicy.load(args.checkpoint or DEFAULT_CHECKPOINT)
    home = np.asarray(HOME)
    if args.goals == "held-out":
        from workers.control.dataset import load_dataset

        candidates = held_out_actuations(load_dataset(args.dataset), policy, args.seed)
    else:
        candidates = random_goal_actuations(SweepSpec(), 4 * args.trials + 10, args.seed)
    with PyBulletArm() as arm:
        arm.reset(args.scene, args.seed)
        goals = make_goals(arm, candidates, home, args.trials)
        trials = evaluate(arm, policy, goals, home, closed_loop=not args.open_loop_only)
    out = summarise(trials)
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        for key in ("init_cm", "open_cm", "open_deg", "closed_cm", "closed_deg", "steps"):
            s = out[key]
            print(
                f"{key:<11} median {s['median']:7.2f}  mean {s['mean']:7.2f} +- {s['std']:6.2f}"
                f"  p95 {s['p95']:7.2f}"
            )
        print(f"trials {out['n']}, reached (sensed tolerance) {out['reached_sensed']}")
    return 0


def add_parsers(sub: Any) -> None:
    """Register `collect`, `train-controller` and `control-eval`."""
    c = sub.add_parser("collect", help="collect the controller's dataset on the simulated arm")
    c.add_argument("--out", default=DEFAULT_DATA, help="dataset folder (chunks + dataset.npz)")
    c.add_argument("--samples", type=int, default=9536, help="sweep size (the paper: 9536)")
    c.add_argument("--seed", type=int, default=0, help="sweep seed")
    c.add_argument("--start", type=int, default=0, help="first sweep index (multiple of 100)")
    c.add_argument("--stop", type=int, default=None, help="one past the last sweep index")
    c.add_argument("--scene", default="open")
    c.add_argument("--merge-only", action="store_true", help="only merge collected chunks")
    c.set_defaults(func=cmd_collect)

    t = sub.add_parser("train-controller", help="train the pose-to-actuation network")
    t.add_argument("--dataset", default=f"{DEFAULT_DATA}/dataset.npz")
    t.add_argument("--out", default="workers/control/checkpoints/pose2act.pt")
    t.add_argument(
        "--format",
        default="current+relative",
        choices=("current+relative", "goal", "current+goal", "relative"),
    )
    t.add_argument("--epochs", type=int, default=40)
    t.add_argument("--batch-size", type=int, default=1024)
    t.add_argument("--lr", type=float, default=1e-3)
    t.add_argument("--width", type=int, default=256)
    t.add_argument("--bottleneck", type=int, default=96)
    t.add_argument("--blocks", type=int, default=9, help="ResNet blocks (2 layers each)")
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--threads", type=int, default=1)
    t.set_defaults(func=cmd_train)

    e = sub.add_parser("control-eval", help="open/closed-loop error on reachable goals")
    e.add_argument("--trials", type=int, default=10)
    e.add_argument("--checkpoint", default=None, help="default: the committed checkpoint")
    e.add_argument("--goals", choices=("random", "held-out"), default="random")
    e.add_argument("--dataset", default=f"{DEFAULT_DATA}/dataset.npz", help="for held-out")
    e.add_argument("--scene", default="open")
    e.add_argument("--seed", type=int, default=0)
    e.add_argument("--open-loop-only", action="store_true")
    e.add_argument("--json", action="store_true")
    e.set_defaults(func=cmd_eval)
