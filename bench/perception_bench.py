"""Perception benchmarks (issue 3): reconstruction accuracy and completeness against the
simulator's true surfaces, goal localisation error, detection precision and recall over
phrasings, and the time of a 12-view reconstruction and of one detection.

    python -m bench.perception_bench [--quick] [--no-write] [--seeds N]

Perception sees only RGB and the sensed camera poses; the simulator's depth renders (at the
true camera poses) define the true surfaces and its object poses the true centres, for scoring.
"""

from __future__ import annotations

import argparse
import time
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from bench.detection_score import ABSENT, goals_of, percentile_ms, scene_phrases, score_views
from bench.report import machine_line, pct, write_section
from hyreach.state import CameraView
from sim_backend.pybullet.backend import PyBulletArm
from sim_backend.scenes import instantiate, load_scene
from workers.perception.detection.detector import ColourShapeDetector
from workers.perception.detection.renders import SCENES, scene_views
from workers.perception.exploration import initial_viewpoints
from workers.perception.fusion import backproject
from workers.perception.pipeline import perceive
from workers.perception.reconstructor import StereoReconstructor

SECTION = "perception"


def true_surface(arm: PyBulletArm, views: list[CameraView], stride: int = 2) -> np.ndarray:
    """Points (N, 3) m on the surfaces the views see: the simulator's depth rendered at each
    view's pose (here the TRUE camera pose), back-projected from it."""
    truth = arm.truth
    assert truth is not None
    pts = []
    for v in views:
        frame = truth.render(v.T_world_cam)
        d = np.asarray(frame.depth, dtype=float)
        d[d >= 0.999 * arm.arm.camera.far] = np.nan
        p = backproject(v, np.nan_to_num(d))[::stride, ::stride]
        pts.append(p[np.isfinite(d[::stride, ::stride])])
    return np.concatenate(pts)


def reconstruction_case(scene: str, seed: int) -> dict[str, float]:
    """Accuracy, completeness and time of the stereo reconstruction from the first 12 initial
    views (home and the 4 x 3 grid but one), on one scene instance, against the surface those
    12 views see."""
    inst = instantiate(load_scene(scene), seed)
    with PyBulletArm() as arm:
        arm.reset(inst.scene, seed)
        home = np.asarray(inst.scene.home, dtype=float)
        vps = initial_viewpoints(home, arm.arm)
        views, truth_views = [], []
        for u in vps:
            arm.actuate(u)
            v = arm.capture()
            views.append(v)
            # the same frame as the truth sees it: true camera pose, true depth
            assert arm.truth is not None
            T = arm.truth.true_camera_pose()
            truth_views.append(CameraView(v.rgb, T, v.K, v.stamp))
        # the surface those 12 views see (the up row and the rest see more than they reconstruct)
        surface = true_surface(arm, truth_views[:12])
    views12 = views[:12]
    recon = StereoReconstructor()
    t0 = time.perf_counter()
    cloud = recon.reconstruct(views12)
    dt = time.perf_counter() - t0
    d_acc, _ = cKDTree(surface).query(cloud.points)
    d_comp, _ = cKDTree(cloud.points).query(surface)
    return {
        "acc_med_cm": float(np.median(d_acc) * 100),
        "acc_p90_cm": float(np.percentile(d_acc, 90) * 100),
        "completeness": float((d_comp < 0.01).mean()),
        "points": float(len(cloud)),
        "time_s": dt,
    }


def localisation_case(scene: str, seed: int, goal: int) -> dict[str, Any]:
    """Full perception (with next-best views) for one goal of one scene instance."""
    inst = instantiate(load_scene(scene), seed)
    g = inst.goals[goal % len(inst.goals)]
    with PyBulletArm() as arm:
        arm.reset(inst.scene, seed)
        run = perceive(arm, f"the {g.name}", np.asarray(inst.scene.home, dtype=float))
        assert arm.truth is not None
        true_centre = np.asarray(arm.truth.goal_positions()[g.name])
    r = run.reply
    err = float(np.linalg.norm(np.asarray(r.target.position) - true_centre)) if r.target else None
    return {
        "goal": g.name,
        "found": r.found,
        "error_cm": None if err is None else err * 100,
        "views": len(run.views),
        "time_s": run.timings["total_s"],
    }


def run_bench(quick: bool, seeds: int) -> str:
    n_seeds = 2 if quick else seeds
    lines = [
        "## Perception",
        "",
        machine_line(),
        "",
        f"Command: `python -m bench.perception_bench{' --quick' if quick else ''} --seeds {seeds}`",
        "",
        "### Reconstruction (stereo, 12 views at 320x240, sensed camera poses)",
        "",
        "Accuracy: distance from each reconstructed point to the true visible surface (the",
        "simulator's depth at the true camera poses); completeness: share of true surface points",
        "within 1 cm of a reconstructed point. Goal: median <= 1.0 cm, completeness >= 70 %,",
        "time <= 2 s.",
        "",
        "| scene | seeds | accuracy median (cm) | accuracy p90 (cm) | completeness | points "
        "| time median (s) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    all_times: list[float] = []
    for scene in SCENES:
        cases = [reconstruction_case(scene, s) for s in range(n_seeds)]
        times = [c["time_s"] for c in cases]
        all_times += times
        lines.append(
            f"| {scene} | {len(cases)} | {np.median([c['acc_med_cm'] for c in cases]):.2f} | "
            f"{np.median([c['acc_p90_cm'] for c in cases]):.2f} | "
            f"{np.median([c['completeness'] for c in cases]) * 100:.0f} % | "
            f"{np.median([c['points'] for c in cases]):.0f} | {np.median(times):.2f} |"
        )
    lines += [
        "",
        f"12-view reconstruction time over all cases: median {np.median(all_times):.2f} s, "
        f"p90 {pct(all_times, 90):.2f} s (two matching threads).",
        "",
        "### Goal localisation (full perception: initial views, next-best views when not found)",
        "",
        "Error: distance from the located target centre to the true object centre. Goal: median",
        "<= 1.5 cm. A trial whose goal is not found counts as a miss, not as an error.",
        "",
        "| scene | trials | found | error median (cm) | error p90 (cm) | views median "
        "| time median (s) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    misses: list[str] = []
    for scene in SCENES:
        cases = []
        for s in range(n_seeds):
            c = localisation_case(scene, s, s)
            cases.append(c)
            err = "not found" if c["error_cm"] is None else f"{c['error_cm']:.2f} cm"
            print(
                f"# {scene} seed {s} {c['goal']}: {err}, {c['views']} views, {c['time_s']:.1f} s",
                flush=True,
            )
        errs = [c["error_cm"] for c in cases if c["error_cm"] is not None]
        misses += [f"{scene} seed {i}: {c['goal']}" for i, c in enumerate(cases) if not c["found"]]
        lines.append(
            f"| {scene} | {len(cases)} | {sum(c['found'] for c in cases)} | "
            f"{np.median(errs) if errs else float('nan'):.2f} | "
            f"{pct(errs, 90) if errs else float('nan'):.2f} | "
            f"{np.median([c['views'] for c in cases]):.0f} | "
            f"{np.median([c['time_s'] for c in cases]):.1f} |"
        )
    if misses:
        lines += ["", "Not found: " + "; ".join(misses) + "."]
    views = [v for s in SCENES for seed in range(n_seeds) for v in scene_views(s, seed, 2)]
    phrases = scene_phrases({s: goals_of(s) for s in SCENES})
    det = ColourShapeDetector()
    sc = score_views(views, phrases, det)
    n_phr = len({p for ps in phrases.values() for p, _ in ps})
    lines += [
        "",
        "### Detection (rendered views around every goal object, seeds "
        f"0-{n_seeds - 1}; classifier trained on seeds 100+)",
        "",
        f"{len(views)} views x the phrasings of their scene: {n_phr} distinct phrasings (each",
        "goal's name, its scene-file phrases, 'reach the COLOUR CATEGORY please', and",
        f"{len(ABSENT)} phrasings of objects in no scene). A phrase whose object covers >= 150 px",
        "is a positive (true positive when the best detection lies >= 50 % on it); otherwise any",
        "detection is a false positive. Goal: precision and recall >= 0.95, <= 50 ms.",
        "",
        "| precision | recall | TP | FP | FN | TN | latency p50 (ms) | p90 (ms) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
        f"| {sc.precision:.3f} | {sc.recall:.3f} | {sc.tp} | {sc.fp} | {sc.fn} | {sc.tn} | "
        f"{percentile_ms(sc.latencies, 50):.1f} | {percentile_ms(sc.latencies, 90):.1f} |",
    ]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--no-write", action="store_true")
    ap.add_argument("--seeds", type=int, default=10)
    args = ap.parse_args()
    body = run_bench(args.quick, args.seeds)
    print(body)
    if not args.no_write:
        print(f"written to {write_section(SECTION, body)}")


if __name__ == "__main__":
    main()
