"""The goal detector on procedural scenes it was never fitted to (`sim_backend.scenes.generator`,
by default the first scenes of the test split): precision and recall over phrasings of every
object in view, and of colour-category pairs absent from the scene, overall and by colour
family, by shape and by whether the query reader knows the category's noun.

    python -m bench.detection_generated [--split test] [--scenes 40] [--per-object 2]

Views: cameras around each object, 20-35 cm away, from the robot's side, where it covers at
least 150 pixels (`workers.perception.detection.renders.scene_views`); scoring as
`bench.detection_score.score_views` scores the built-in scenes. Nothing here is tuned on.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from dataclasses import replace

import numpy as np

from bench.detection_score import DetectionScore, percentile_ms, score_views
from sim_backend.scenes import instantiate
from sim_backend.scenes.generator import COLOURS, KINDS, generate, split_seeds
from workers.perception.detection.detector import ColourShapeDetector
from workers.perception.detection.query import parse_query
from workers.perception.detection.renders import LabelledView, scene_views

ABSENT_PER_SCENE = 6


def known_noun(category: str) -> bool:
    """Whether the query reader understands the category's noun."""
    return not parse_query(f"the {category}").unknown


def phrases_of(seed: int) -> list[tuple[str, str]]:
    """(phrase, goal name, "" when absent) for the generated scene of `seed`: two phrasings
    of each object and `ABSENT_PER_SCENE` colour-category pairs no object of the scene has."""
    goals = instantiate(generate(seed), seed).goals  # the plant's fruits included
    out: list[tuple[str, str]] = []
    for g in goals:
        out.append((f"the {g.name}", g.name))
        out.append((f"reach the {g.colour} {g.category} please", g.name))
    present = {(g.colour, g.category) for g in goals}
    rng = np.random.default_rng([seed, 7])
    pairs = [(c, k) for k in sorted(KINDS) for c in KINDS[k].colours if (c, k) not in present]
    for i in rng.choice(len(pairs), ABSENT_PER_SCENE, replace=False):
        c, k = pairs[int(i)]
        out.append((f"the {c} {k}", ""))
    return out


def run(
    split: str, n: int, per_object: int, detector: ColourShapeDetector | None = None
) -> dict[str, DetectionScore]:
    """Scores keyed "all", "colour:<family>", "shape:<form>", "noun:known|unknown" (each
    positive phrasing counted under its object's attributes; absent ones under "all" only)."""
    det = detector or ColourShapeDetector()
    scores: dict[str, DetectionScore] = defaultdict(DetectionScore)
    for seed in split_seeds(split, n):
        scene = generate(seed)
        views: list[LabelledView] = list(scene_views(scene, seed, per_object=per_object))
        phrases = phrases_of(seed)
        goals = {g.name: g for g in instantiate(scene, seed).goals}
        all_score = score_views(views, {scene.name: phrases}, det)
        scores["all"].add(all_score)
        for name, g in goals.items():
            own = [(p, gn) for p, gn in phrases if gn == name]
            s = score_views(views, {scene.name: own}, det)
            for key in (
                f"colour:{g.colour}",
                f"shape:{KINDS[g.category].form}",
                f"noun:{'known' if known_noun(g.category) else 'unknown'}",
            ):
                scores[key].add(s)
    return dict(scores)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--split", default="test", choices=("train", "dev", "test"))
    ap.add_argument("--scenes", type=int, default=40)
    ap.add_argument("--per-object", type=int, default=2)
    ap.add_argument("--threshold", type=float, help="the detector's lowest score (its default)")
    ap.add_argument("--weights", help="region classifier weights (default: the shipped ones)")
    args = ap.parse_args()
    det = ColourShapeDetector()
    if args.threshold is not None:
        det = replace(det, threshold=args.threshold)
    if args.weights:
        det = replace(det, weights=args.weights)
    t0 = time.time()
    scores = run(args.split, args.scenes, args.per_object, det)
    print(f"{args.split} split, first {args.scenes} scenes, {time.time() - t0:.0f} s")
    print("| slice | positives | precision | recall | detect p50 (ms) |")
    print("| --- | --- | --- | --- | --- |")
    order = ["all", *sorted(k for k in scores if k.startswith("noun:"))]
    order += [f"colour:{c}" for c in COLOURS if f"colour:{c}" in scores]
    order += sorted(k for k in scores if k.startswith("shape:"))
    for k in order:
        s = scores[k]
        print(
            f"| {k} | {s.tp + s.fn} | {s.precision:.3f} | {s.recall:.3f} "
            f"| {percentile_ms(s.latencies, 50):.1f} |"
        )


if __name__ == "__main__":
    main()
