"""Img2Act baseline per scene (issue 5, item 5): open- and closed-loop tip error from the home
posture to each checkpoint's held-out goals, goal image captured at the goal (as the paper).

    python -m bench.img2act_bench --scenes open,obstacle --trials 10      # measure, keep JSON
    python -m bench.img2act_bench --report-only                          # write the section

Each scene's result is kept in out/control/img2act_eval/<scene>.json, so scenes can be run in
separate processes; `--report-only` assembles the docs/BENCHMARKS.md section "img2act" from
them. The network sees only images; the simulator's truth defines the goals and scores.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

from bench.report import machine_line, write_section

OUT = Path("out/control/img2act_eval")
SCENES = ("open", "obstacle", "holes", "clutter")
HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])
PAPER = {"open": "1.6 +- 1.8 cm, SR@2cm 81.8 %"}


def measure(scene: str, trials: int, seed: int, modes: tuple[str, ...]) -> dict[str, Any]:
    from sim_backend.pybullet.backend import PyBulletArm
    from workers.control.img2act.policy import Img2ActPolicy, checkpoint_path
    from workers.control.img2act.run import evaluate_img2act, summarise_img

    policy = Img2ActPolicy.load(checkpoint_path(scene))
    goals = np.random.default_rng(seed).permutation(np.asarray(policy.info["test_actuations"]))
    with PyBulletArm() as arm:
        arm.reset(scene, seed)
        res = evaluate_img2act(arm, policy, goals, HOME, limit=trials, modes=modes)  # type: ignore[arg-type]
    info = {k: v for k, v in policy.info.items() if k not in ("history", "split_test",
                                                              "test_actuations")}  # fmt: skip
    info["epochs_run"] = len(policy.info["history"])
    info["bytes"] = checkpoint_path(scene).stat().st_size
    return summarise_img(res) | {"scene": scene, "modes": list(modes), "checkpoint": info}


def measure_objects(scene: str, trials: int, seed: int) -> dict[str, Any]:
    """The paper's task: goal image at a goal configuration for a goal object (evaluation-only
    IK on truth, `goal_configuration_by_ik`), fresh scene, reach from home; scored with the
    truth snapshot (surface distance, SR@2cm) as bench/eval scores every method."""
    from hyreach.scoring import sr_2cm
    from sim_backend.pybullet.backend import PyBulletArm
    from workers.control.evaluate import stats
    from workers.control.img2act.goal_config import goal_configuration_by_ik
    from workers.control.img2act.policy import Img2ActPolicy, checkpoint_path
    from workers.control.img2act.run import capture_goal_image, reach_with_img2act

    policy = Img2ActPolicy.load(checkpoint_path(scene))
    rows: list[dict[str, Any]] = []
    with PyBulletArm() as arm:
        for k in range(trials):
            arm.reset(scene, seed + k)
            names = arm.scene_instance.goal_names
            goal = names[k % len(names)]
            assert arm.truth is not None  # the simulator's truth scores the benchmark
            start = 100 * arm.truth.snapshot(goal).surface_distance_m
            gc = goal_configuration_by_ik(arm, goal, policy.u_lo, policy.u_hi, HOME, seed=k)
            if gc is None:
                rows.append({"goal": goal, "start_cm": start, "no_goal_config": True})
                continue
            img = capture_goal_image(arm, gc.actuation, policy.hw)
            arm.reset(scene, seed + k)
            reach_with_img2act(arm, policy, goal_image=img)
            assert arm.truth is not None
            end = arm.truth.snapshot(goal)
            rows.append({"goal": goal, "start_cm": start, "goal_image_cm": 100 * gc.surface_m,
                         "end_cm": 100 * max(0.0, end.surface_distance_m),
                         "sr_2cm": sr_2cm(end)})  # fmt: skip
    done = [r for r in rows if "end_cm" in r]
    return {
        "n": len(rows),
        "n_with_goal_image": len(done),
        "start_cm": stats([r["start_cm"] for r in rows]),
        "end_cm": stats([r["end_cm"] for r in done]),
        "sr_2cm": sum(r["sr_2cm"] for r in done) / len(rows) if rows else float("nan"),
        "trials": rows,
    }


def _cell(s: dict[str, float]) -> str:
    if not np.isfinite(s["median"]):
        return "-"
    return f"{s['median']:.1f} / {s['mean']:.1f} +- {s['std']:.1f}"


def report(results: dict[str, dict[str, Any]]) -> str:
    lines = [
        "## Img2Act baseline per scene (issue 5)",
        "",
        machine_line(),
        "",
        "Commands: `python -m bench.img2act_bench --scenes <scene> --trials <n>` per scene, then "
        "`python -m bench.img2act_bench --report-only`. Equivalent: `hyreach img2act eval "
        "--scene <scene> --trials <n> --json`. Goals: rows of the scene's image dataset held "
        "out from training (their actuations are in the checkpoint), replayed on the arm in "
        "the scene; the goal image is captured there, then every trial starts at home. Open "
        "loop: one prediction from the home image; closed loop ('direct', the paper's rule): "
        "predict from (current image, goal image) and apply, at most 12 steps, rate-limited. "
        "Position/orientation error from the simulator's truth (tip pose vs the goal's tip "
        "pose). '<= 2 cm' is the share of goals whose closed-loop tip is within 2 cm of the "
        "goal tip position (SR@2cm-style, without the visibility term). Data counts are "
        "scaled down from the paper's 5184 / 1344 / 1344 / 5696 for CPU time; why the network "
        "stays ~20 cm off (it reads the tip's orientation from an image but hardly its "
        "position): workers/control/README.md, 'Img2Act baseline'.",
        "",
        "| scene | model | images (usable / trained on) | trials | start distance, cm "
        "(median / mean +- std) | open loop, cm (median / mean +- std) | closed loop, cm "
        "(median / mean +- std) | closed loop, deg (median) | <= 2 cm | delta rule, cm "
        "(median) | paper |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for scene in SCENES:
        r = results.get(scene)
        if r is None:
            continue
        c = r["checkpoint"]
        model = (
            f"fine-tuned from open, {c['epochs_run']} epochs"
            if c.get("init_checkpoint")
            else f"from scratch, {c['epochs_run']} epochs"
        )
        delta = r.get("delta_cm", {}).get("median", float("nan"))
        lines.append(
            f"| {scene} | {model} | {c['n_samples']} ({c['n_usable']} / {c['n_trained_on']}) | "
            f"{r['n']} | {_cell(r['init_cm'])} | {_cell(r['open_cm'])} | {_cell(r['closed_cm'])} "
            f"| {r['closed_deg']['median']:.0f} | {100 * r['share_within_2cm']:.0f} % | "
            f"{delta:.1f} | {PAPER.get(scene, '-')} |"
        )
    obj = [(s, results[s]["objects"]) for s in SCENES if "objects" in results.get(s, {})]
    if obj:
        lines += [
            "",
            "Goal objects (the paper's task): scene seeds 0.., goal objects in turn; goal image "
            "at a goal configuration from `goal_configuration_by_ik` (evaluation-only: model IK "
            "on the true goal, checked on the arm, tip within 2 cm of the surface), fresh scene, "
            "reach from home; SR@2cm as bench/eval scores it (surface distance <= 2 cm and "
            "goal visible); a trial without a goal configuration inside the network's output "
            "range (the sweep's box) counts as a failure.",
            "",
            "| scene | trials (with a goal image) | start, cm to surface (median) | end, cm to "
            "surface (median / mean +- std) | SR@2cm |",
            "| --- | --- | --- | --- | --- |",
        ]
        for scene, o in obj:
            lines.append(
                f"| {scene} | {o['n']} ({o['n_with_goal_image']}) | "
                f"{o['start_cm']['median']:.1f} | {_cell(o['end_cm'])} | "
                f"{100 * o['sr_2cm']:.0f} % |"
            )
    lines += [
        "",
        "| scene | training (1 thread) | best epoch | val. loss (Eq. 3) | mean-predictor val. "
        "loss | test loss | tip position read from a held-out image (aux. head), median cm "
        "(guessing the mean) | parameters | checkpoint |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for scene in SCENES:
        if scene in results:
            c = results[scene]["checkpoint"]
            lines.append(
                f"| {scene} | {c['seconds'] / 60:.1f} min | {c['best_epoch']} | "
                f"{c['val_loss']:.3f} | {c['mean_predictor_val_loss']:.3f} | "
                f"{c['test_loss']:.3f} | {c['val_pose_from_image_cm']['median']:.1f} "
                f"({c['val_pose_from_image_cm']['mean_guess_median']:.1f}) | "
                f"{c['n_params']:,} | {c['bytes'] / 1e6:.2f} MB |"
            )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--modes", default="direct,delta", help="closed-loop rules, first scored")
    ap.add_argument("--objects", type=int, default=0, help="also N goal-object trials")
    ap.add_argument("--objects-only", action="store_true", help="keep the held-out results")
    ap.add_argument("--report-only", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()
    OUT.mkdir(parents=True, exist_ok=True)
    if not args.report_only:
        for scene in args.scenes.split(","):
            path = OUT / f"{scene}.json"
            if args.objects_only and path.exists():
                r = json.loads(path.read_text())
            else:
                r = measure(scene, args.trials, args.seed, tuple(args.modes.split(",")))
            if args.objects:
                r["objects"] = measure_objects(scene, args.objects, args.seed)
            path.write_text(json.dumps(r, indent=2) + "\n")
            print(json.dumps({k: r[k] for k in ("scene", "n", "open_cm", "closed_cm")}))
        return
    results = {p.stem: json.loads(p.read_text()) for p in OUT.glob("*.json")}
    body = report(results)
    print(body)
    if not args.no_write:
        write_section("img2act", body)


if __name__ == "__main__":
    main()
