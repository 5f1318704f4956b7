"""Perception's glue against its previous form, in one run (issue 20): the multi-view fusion
(`workers.perception.fusion.fuse_views`) and a round of next-best views
(`exploration.next_best_views`, four views, no hint) on the views and grid one in-process
perception run made, and the goal's location (`localise.locate`) on them for reference.

    python -m bench.perception_glue [--scene clutter] [--seed 1001] [--goal "green pear"]
        [--repeats 5] [--no-write]

The peer is the same code with one change undone: projections multiply by the pose and
intrinsics as strided slices and transposes, which numpy multiplies without BLAS
(`fusion._dense` as the identity: the form before session 15); the next-best views' candidate
cameras solve their look IK one at a time (`exploration.look_ik_batch` called per candidate:
the form before session 19). Both forms run on the same inputs; medians of `--repeats` runs and
their ratio; the fused clouds and the chosen views are compared (identical).
`locate` is timed as it is (its silhouette fits' finite-difference Jacobians are most of it: an
analytic one halved it but moved holes centres by up to 1 mm, which changed two holes reaches;
docs/RESULTS.md, session 15).
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from bench.report import machine_line, write_section


def _median_s(fn: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


@contextmanager
def one_look_at_a_time() -> Iterator[None]:
    """The next-best views' look IK as it was: each candidate camera solved alone."""
    from workers.perception import exploration

    batch = exploration.look_ik_batch

    def alone(u0: Any, positions: Any, looks: Any, arm: Any, *rest: Any) -> tuple[Any, Any]:
        one = [
            batch(u0[i : i + 1], positions[i : i + 1], looks[i : i + 1], arm, *rest)
            for i in range(len(u0))
        ]
        return np.concatenate([u for u, _ in one]), np.concatenate([r for _, r in one])

    setattr(exploration, "look_ik_batch", alone)  # noqa: B010 (swapped for a run)
    try:
        yield
    finally:
        setattr(exploration, "look_ik_batch", batch)  # noqa: B010


@contextmanager
def strided_fusion() -> Iterator[None]:
    """The fusion as it was: no contiguous copies before the 3 x 3 products."""
    from workers.perception import fusion

    keep = fusion._dense
    setattr(fusion, "_dense", lambda m: m)  # noqa: B010 (a module function, swapped for a run)
    try:
        yield
    finally:
        setattr(fusion, "_dense", keep)  # noqa: B010


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default="clutter")
    ap.add_argument("--seed", type=int, default=1001)
    ap.add_argument("--goal", default="green pear")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()

    from hyreach import DEFAULT_ARM
    from sim_backend.pybullet.backend import PyBulletArm
    from sim_backend.scenes import instantiate, load_scene
    from workers.perception.detection.detector import ColourShapeDetector
    from workers.perception.detection.query import parse_query
    from workers.perception.exploration import next_best_views
    from workers.perception.fusion import fuse_pairs, fuse_views
    from workers.perception.localise import locate
    from workers.perception.pipeline import perceive
    from workers.perception.stereo import StereoSettings, pair_depth, pair_graph

    inst = instantiate(load_scene(args.scene), args.seed)
    with PyBulletArm() as arm:
        arm.reset(inst.scene, args.seed)
        run = perceive(arm, f"the {args.goal}", np.asarray(inst.scene.home, dtype=float))
    views = run.views
    settings = StereoSettings()
    pairs = [
        pair_depth(views[a], views[b], a, b, settings) for a, b in pair_graph(views, settings, 4)
    ]
    shape = views[0].rgb.shape[:2]
    fused = [fuse_pairs(shape, [p for p in pairs if p.ref == i]) for i in range(len(views))]
    depths, agreement = [d for d, _ in fused], [n for _, n in fused]
    query = parse_query(f"the {args.goal}")
    detections = [ColourShapeDetector().detect(v.rgb, query) for v in views]

    def fuse() -> Any:
        return fuse_views(views, depths, agreement)

    def find() -> Any:
        return locate(query, views, detections, run.cloud)

    home = np.asarray(inst.scene.home, dtype=float)

    def look_again() -> Any:
        return next_best_views(run.grid, home, run.visited, DEFAULT_ARM, 4)

    new_f, cloud_new = _median_s(fuse, args.repeats)
    with strided_fusion():
        old_f, cloud_old = _median_s(fuse, args.repeats)
    new_n, views_new = _median_s(look_again, args.repeats)
    with one_look_at_a_time():
        old_n, views_old = _median_s(look_again, args.repeats)
    loc_s, located = _median_s(find, args.repeats)
    same_cloud = bool(
        np.array_equal(cloud_new.points, cloud_old.points)
        and np.array_equal(cloud_new.colors, cloud_old.colors)
        and np.array_equal(cloud_new.confidence, cloud_old.confidence)
    )
    rows = [
        ("fuse_views", old_f, new_f, f"clouds identical: {same_cloud} ({len(cloud_new)} points)"),
        (
            "next_best_views",
            old_n,
            new_n,
            f"views identical: {bool(np.array_equal(views_new[0], views_old[0]))} "
            f"({len(views_new[0])} views)",
        ),
    ]
    body = [
        "## Perception glue against its previous form (issue 20)",
        "",
        machine_line(),
        "",
        f"Command: `python -m bench.perception_glue --scene {args.scene} --seed {args.seed} "
        f'--goal "{args.goal}" --repeats {args.repeats}` ({len(views)} views of one in-process '
        "perception run; both forms on the same inputs, in one run)",
        "",
        "| step | before (s, median) | now (s, median) | ratio | outputs |",
        "| --- | --- | --- | --- | --- |",
    ]
    body += [f"| {n} | {o:.3f} | {w:.3f} | {o / w:.1f}x | {note} |" for n, o, w, note in rows]
    body += [
        "",
        f"`locate` on the same views, as it is: median {loc_s:.2f} s ({len(located)} found).",
    ]
    text = "\n".join(body) + "\n"
    print(text)
    if not args.no_write:
        write_section("perception-glue", text)


if __name__ == "__main__":
    main()
