"""Controller benchmarks (issue 5): open- and closed-loop tip error on held-out goals, the
input-format ablation (the paper's Table V), inference latency on one core, data-collection
rate and training time.

    python -m bench.control_bench [--quick] [--no-write] [--trials N] [--ablation-trials M]

Goals are the dataset rows held out from training (the checkpoint's test split), replayed on
the simulated arm; each trial starts from the scene's home posture. The controller sees only
the tip pose sensor; the simulator's truth defines the goal pose and scores the result.
"""

from __future__ import annotations

import argparse
import io
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from bench.report import machine_line, write_section
from sim_backend.pybullet.backend import PyBulletArm
from workers.control.ablation import ABLATION_FORMATS, ablation_path, train_formats
from workers.control.dataset import load_dataset
from workers.control.evaluate import (
    Goal,
    evaluate,
    held_out_actuations,
    make_goals,
    summarise,
)
from workers.control.executor import ExecutorConfig
from workers.control.features import InputFormat
from workers.control.policy import DEFAULT_CHECKPOINT, Pose2ActPolicy
from workers.control.train import TrainConfig

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])
COMMAND = "python -m bench.control_bench"
DATASET = Path("out/control/open_sweep/dataset.npz")
ABLATION_DIR = Path("out/control/ablation")


def latency(policy: Pose2ActPolicy, n: int) -> tuple[float, float, float]:
    """(median ms, p95 ms) of one prediction on one thread, and batched predictions/s."""
    torch.set_num_threads(1)
    T = np.tile(np.eye(4), (2, 1, 1))
    T[1, :3, 3] = [0.6, 0.1, 0.2]
    for _ in range(50):
        policy.predict(T[0], T[1])
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        policy.predict(T[0], T[1])
        times.append(time.perf_counter() - t0)
    batch = np.tile(T, (512, 1, 1))
    t0 = time.perf_counter()
    policy.predict_batch(batch[0::2], batch[1::2])
    rate = 512 / (time.perf_counter() - t0)
    ms = np.asarray(times) * 1e3
    return float(np.median(ms)), float(np.percentile(ms, 95)), rate


def _row(label: str, s: dict[str, float], unit: str) -> str:
    return (
        f"| {label} | {s['median']:.2f} | {s['mean']:.2f} +- {s['std']:.2f} | {s['p95']:.2f} | "
        f"{s['max']:.2f} | {unit} |"
    )


def _ablation(
    ds: Any, base: TrainConfig, goals: list[Goal], train_missing: bool
) -> list[tuple[InputFormat, dict[str, Any], dict[str, Any]]]:
    if train_missing:
        train_formats(ds, base, ABLATION_DIR, formats=ABLATION_FORMATS[1:], log=io.StringIO())
    rows = []
    with PyBulletArm() as arm:
        arm.reset("open", 0)
        for fmt in ABLATION_FORMATS:
            path = (
                DEFAULT_CHECKPOINT if fmt is base.input_format else ablation_path(ABLATION_DIR, fmt)
            )
            if not path.exists():
                continue
            policy = Pose2ActPolicy.load(path)
            rows.append(
                (fmt, summarise(evaluate(arm, policy, goals, HOME)), policy.info["metrics"])
            )
    return rows


def _img2act(goals: list[Goal], lo: np.ndarray, hi: np.ndarray) -> tuple[dict[str, Any], dict]:
    """The committed open-scene Img2Act checkpoint (`hyreach img2act train`) on the same goals
    as the pose controller (goal images captured at the goal actuations). The per-scene
    figures are in the "img2act" section (`python -m bench.img2act_bench`)."""
    from workers.control.evaluate import stats
    from workers.control.img2act.policy import Img2ActPolicy, checkpoint_path
    from workers.control.img2act.run import evaluate_img2act

    policy = Img2ActPolicy.load(checkpoint_path("open"))
    with PyBulletArm() as arm:
        arm.reset("open", 0)
        acts = np.stack([g.actuation for g in goals])
        trials = evaluate_img2act(arm, policy, acts, HOME, limit=len(goals))
    cols = ("init_cm", "open_cm", "closed_cm", "closed_deg", "steps")
    return {c: stats([getattr(t, c) for t in trials]) for c in cols} | {
        "n": len(trials)
    }, policy.info


def run(args: argparse.Namespace) -> str:
    policy = Pose2ActPolicy.load(args.checkpoint)
    ds = load_dataset(args.dataset)
    info = policy.info
    cfg = TrainConfig(**info["train_config"])
    with PyBulletArm() as arm:
        arm.reset("open", 0)
        goals = make_goals(arm, held_out_actuations(ds, policy, seed=0), HOME, args.trials)
        main = summarise(evaluate(arm, policy, goals, HOME))
        n_plain = max(1, args.trials // 2)
        plain = summarise(
            evaluate(arm, policy, goals[:n_plain], HOME, ExecutorConfig(goal_correction=0.0))
        )
    lat_med, lat_p95, batch_rate = latency(policy, 300 if args.quick else 2000)
    abl = _ablation(ds, cfg, goals[: args.ablation_trials], args.train_ablation)
    i2a = None
    if args.img2act:
        i2a = _img2act(goals[: args.ablation_trials], *policy.output_range)
    rates = (
        [json.loads(x) for x in (args.dataset.parent / "rates.jsonl").read_text().splitlines()]
        if (args.dataset.parent / "rates.jsonl").exists()
        else []
    )
    n_proc = len({r["start"] for r in rates}) or 1
    ex = ExecutorConfig()
    ckpt_mb = Path(args.checkpoint).stat().st_size / 1e6
    hist = info["history"]
    lines = [
        "## Learned controller (issue 5)",
        "",
        machine_line(),
        "",
        f"Command: `{COMMAND}{' --quick' * args.quick}{' --img2act' * args.img2act}"
        f" --trials {args.trials} --ablation-trials {args.ablation_trials}`. Open scene, "
        "PyBullet hybrid arm. Goals: "
        f"{len(goals)} dataset rows held out from training (test split), replayed on the arm to "
        "get their true tip pose; every trial starts at the home posture. The controller sees "
        "only the noisy tip pose sensor (1 mm, 0.5 deg); truth defines goals and scores.",
        "",
        "| figure | median | mean +- std | p95 | max | unit |",
        "| --- | --- | --- | --- | --- | --- |",
        _row("start-to-goal distance (Init. Delta)", main["init_cm"], "cm"),
        _row("open loop (one prediction), position error", main["open_cm"], "cm"),
        _row("open loop, orientation error", main["open_deg"], "deg"),
        _row("closed loop, position error", main["closed_cm"], "cm"),
        _row("closed loop, orientation error", main["closed_deg"], "deg"),
        _row("closed loop, control steps", main["steps"], "steps"),
        _row(
            f"closed loop without goal correction ({plain['n']} goals), position",
            plain["closed_cm"],
            "cm",
        ),
        _row(
            f"closed loop without goal correction ({plain['n']} goals), orientation",
            plain["closed_deg"],
            "deg",
        ),
        "",
        f"Closed loop reached the sensed tolerance ({ex.position_tolerance_m * 1000:.0f} mm) "
        f"in {main['reached_sensed']}/{main['n']} trials within {ex.max_steps} steps "
        f"(rate limits {ex.rate.max_joint_step} rad and "
        f"{ex.rate.max_pressure_step:.0f} kPa per step). Goal: closed-loop mean <= "
        "0.5 cm (the paper: 1.2 +- 1.7 cm in its open scene).",
        "",
        "### Input-format ablation (Table V)",
        "",
        f"Same dataset, split, pair draws, network, {cfg.epochs} epochs and seed for every format; "
        f"the first {args.ablation_trials} held-out goals above. Validation loss is Eq. 3 on "
        "normalised actuations (held-out pairs).",
        "",
        "| input | inputs | val. loss | open loop, cm (median / mean) | open loop, deg (median) "
        "| closed loop, cm (median / mean +- std) | closed loop, deg (median) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for fmt, s, metrics in abl:
        lines.append(
            f"| {fmt.value} | {fmt.dim} | {metrics.get('val_loss', float('nan')):.3f} | "
            f"{s['open_cm']['median']:.2f} / {s['open_cm']['mean']:.2f} | "
            f"{s['open_deg']['median']:.1f} | {s['closed_cm']['median']:.2f} / "
            f"{s['closed_cm']['mean']:.2f} +- {s['closed_cm']['std']:.2f} | "
            f"{s['closed_deg']['median']:.1f} |"
        )
    if i2a is not None:
        s, i2a_info = i2a
        lines += [
            "",
            "### Img2Act baseline (Kamtikar et al. 2022)",
            "",
            "The committed open-scene checkpoint (`workers/control/img2act/checkpoints/open.pt`"
            f", {i2a_info['n_trained_on']} images trained on, "
            f"{len(i2a_info['history'])} epochs in {i2a_info['seconds'] / 60:.1f} min; the "
            "paper used 5184). Closed loop on images (no pose feedback), at most 12 steps, same "
            f"safety filter; the first {s['n']} held-out goals above (the pose controller's), "
            "goal image captured at the goal. Per-scene figures, training and diagnosis: "
            "section 'Img2Act baseline per scene' below.",
            "",
            "| figure | median | mean +- std | p95 | max | unit |",
            "| --- | --- | --- | --- | --- | --- |",
            _row("Img2Act open loop, position error", s["open_cm"], "cm"),
            _row("Img2Act closed loop, position error", s["closed_cm"], "cm"),
            _row("Img2Act closed loop, orientation error", s["closed_deg"], "deg"),
        ]
    lines += [
        "",
        "### Cost",
        "",
        "| figure | value | note |",
        "| --- | --- | --- |",
        f"| inference latency per prediction, one core | {lat_med:.3f} ms (p95 {lat_p95:.3f}) | "
        f"`torch.set_num_threads(1)`, pose encoding + normalisation + network; goal <= 0.5 ms |",
        f"| batched inference, one core | {batch_rate:,.0f} predictions/s | batch of 512 |",
        f"| data collection rate | {ds.meta.get('samples_per_min_per_process', float('nan')):.0f} "
        f"samples/min per process | {len(ds)} samples ({int(ds.usable().sum())} contact-free and "
        f"settled) in {n_proc} processes on the 2 shared cores; each sample is one settled "
        "`actuate` |",
        f"| training time | {info['train_seconds'] / 60:.1f} min | {hist[-1]['epoch']} epochs, "
        f"batch {cfg.batch_size}, lr {cfg.lr:g} cosine, {cfg.threads} thread, "
        f"{info['metrics']['n_params']:,} parameters, checkpoint {ckpt_mb:.1f} MB |",
        f"| final losses (Eq. 3, normalised) | train {hist[-1]['train_loss']:.3f}, val "
        f"{info['metrics'].get('val_loss', float('nan')):.3f}, test "
        f"{info['metrics'].get('test_loss', float('nan')):.3f} | the loss floor is set by the "
        "arm's redundancy: 9 actuations for a 6-D pose |",
    ]
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="small counts, for a smoke run")
    ap.add_argument("--no-write", action="store_true", help="print only")
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--ablation-trials", type=int, default=20)
    ap.add_argument("--checkpoint", type=Path, default=DEFAULT_CHECKPOINT)
    ap.add_argument("--dataset", type=Path, default=DATASET)
    ap.add_argument("--img2act", action="store_true", help="also run the Img2Act baseline")
    ap.add_argument("--train-ablation", action="store_true", help="train missing formats first")
    args = ap.parse_args()
    if args.quick:
        args.trials, args.ablation_trials = min(args.trials, 4), min(args.ablation_trials, 2)
    body = run(args)
    print(body)
    if not args.no_write:
        print(f"\nwritten to {write_section('control', body)}")


if __name__ == "__main__":
    main()
