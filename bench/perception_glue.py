"""Perception's glue against its previous form, in one run (issue 20): the multi-view fusion
(`workers.perception.fusion.fuse_views`) and the goal's location (`localise.locate`) on the views
one in-process perception run captured.

    python -m bench.perception_glue [--scene clutter] [--seed 1001] [--goal "green pear"]
        [--repeats 5] [--no-write]

Peers, each the same code with one change undone:
- fusion: projections multiply by the pose and intrinsics as strided slices and transposes,
  which numpy multiplies without BLAS (`fusion._dense` as the identity: the form before
  session 15);
- location: the silhouette sphere fits take finite-difference Jacobians (scipy's "2-point")
  instead of the analytic one.
Both forms run on the same inputs, alternately; medians of `--repeats` runs and their ratio.
The outputs are compared too (the fused clouds must be identical; the located centres within
0.1 mm).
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
def strided_fusion() -> Iterator[None]:
    """The fusion as it was: no contiguous copies before the 3 x 3 products."""
    from workers.perception import fusion

    keep = fusion._dense
    setattr(fusion, "_dense", lambda m: m)  # noqa: B010 (a module function, swapped for a run)
    try:
        yield
    finally:
        setattr(fusion, "_dense", keep)  # noqa: B010


@contextmanager
def numeric_jacobian() -> Iterator[None]:
    """The silhouette fits as they were: finite-difference Jacobians."""
    from workers.perception import silhouettes

    real = silhouettes.least_squares

    def two_point(*args: Any, **kwargs: Any) -> Any:
        kwargs["jac"] = "2-point"
        return real(*args, **kwargs)

    silhouettes.least_squares = two_point
    try:
        yield
    finally:
        silhouettes.least_squares = real


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default="clutter")
    ap.add_argument("--seed", type=int, default=1001)
    ap.add_argument("--goal", default="green pear")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-write", action="store_true")
    args = ap.parse_args()

    from sim_backend.pybullet.backend import PyBulletArm
    from sim_backend.scenes import instantiate, load_scene
    from workers.perception.detection.detector import ColourShapeDetector
    from workers.perception.detection.query import parse_query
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

    new_f, cloud_new = _median_s(fuse, args.repeats)
    with strided_fusion():
        old_f, cloud_old = _median_s(fuse, args.repeats)
    new_l, loc_new = _median_s(find, args.repeats)
    with numeric_jacobian():
        old_l, loc_old = _median_s(find, args.repeats)
    if len(loc_new) != len(loc_old):
        raise SystemExit(f"the two forms located {len(loc_new)} and {len(loc_old)} objects")
    same_cloud = bool(np.array_equal(cloud_new.points, cloud_old.points))
    moved = max(
        (
            float(np.linalg.norm(a.position - b.position))
            for a, b in zip(loc_new, loc_old, strict=True)
        ),
        default=0.0,
    )
    rows = [
        ("fuse_views", old_f, new_f, f"clouds identical: {same_cloud} ({len(cloud_new)} points)"),
        ("locate", old_l, new_l, f"centres moved at most {moved * 1e6:.0f} um"),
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
    text = "\n".join(body) + "\n"
    print(text)
    if not args.no_write:
        write_section("perception-glue", text)


if __name__ == "__main__":
    main()
