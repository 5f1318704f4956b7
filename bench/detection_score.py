"""Scoring the goal detector on labelled rendered views: precision and recall over phrasings
of present objects, of objects out of view, and of objects in no scene at all."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from workers.perception.detection.detector import ColourShapeDetector, Detector
from workers.perception.detection.renders import LabelledView

# phrasings of things in no built-in scene: every detection of them is a false positive
ABSENT = (
    "the purple grape",
    "the white mug",
    "a black ball",
    "the giraffe",
    "a yellow lemon",
    "the pink ball",
    "the red mug",
    "the orange carrot",
    "a blue apple",
    "the green cucumber",
    "the silver can",
    "the brown bottle",
)


@dataclass
class DetectionScore:
    tp: int = 0
    fp: int = 0
    fn: int = 0
    tn: int = 0
    latencies: list[float] = field(default_factory=list)
    misses: list[str] = field(default_factory=list)

    def add(self, other: DetectionScore) -> None:
        """Count `other`'s outcomes, latencies and misses in this score too."""
        self.tp += other.tp
        self.fp += other.fp
        self.fn += other.fn
        self.tn += other.tn
        self.latencies += other.latencies
        self.misses += other.misses

    @property
    def precision(self) -> float:
        return self.tp / max(1, self.tp + self.fp)

    @property
    def recall(self) -> float:
        return self.tp / max(1, self.tp + self.fn)


def score_views(
    views: list[LabelledView],
    phrases: dict[str, list[tuple[str, str]]],
    detector: Detector | None = None,
    min_visible: int = 150,
    on_object: float = 0.5,
) -> DetectionScore:
    """`phrases[scene]` = [(phrase, goal name or "" for absent)]. A phrase whose object covers
    at least `min_visible` px is a positive: a true positive when the best detection has at
    least `on_object` of its pixels on it, else a miss (and a false positive if something else
    was reported). Otherwise every detection is a false positive, except one on a sliver of the
    object (under `min_visible` px), which is not counted either way."""
    det = detector or ColourShapeDetector()
    s = DetectionScore()
    for lv in views:
        for phrase, name in phrases[lv.scene]:
            t0 = time.perf_counter()
            found = det.detect(lv.view.rgb, phrase)
            s.latencies.append(time.perf_counter() - t0)
            mask = lv.objects.get(name) if name else None
            visible = mask is not None and int(mask.sum()) >= min_visible
            if mask is not None and not visible and found:
                best = found[0].mask
                if (best & mask).sum() >= on_object * best.sum():
                    continue  # a sliver of the object, found: neither credited nor counted
            if not visible:
                if found:
                    s.fp += 1
                    s.misses.append(f"{lv.scene}: {phrase!r} reported but not in view")
                else:
                    s.tn += 1
                continue
            if not found:
                s.fn += 1
                s.misses.append(f"{lv.scene}: {phrase!r} missed")
                continue
            best = found[0].mask
            assert mask is not None
            if (best & mask).sum() >= on_object * best.sum():
                s.tp += 1
            else:
                s.fp += 1
                s.fn += 1
                s.misses.append(f"{lv.scene}: {phrase!r} found the wrong thing")
    return s


def scene_phrases(
    scene_goals: dict[str, list[tuple[str, str, str, tuple[str, ...]]]],
) -> dict[str, list[tuple[str, str]]]:
    """Per scene: every goal's phrasings (positives where in view) plus the absent list."""
    from workers.perception.detection.renders import phrasings

    return {
        scene: phrasings(goals) + [(a, "") for a in ABSENT] for scene, goals in scene_goals.items()
    }


def goals_of(scene: str, seed: int = 0) -> list[tuple[str, str, str, tuple[str, ...]]]:
    from sim_backend.scenes import instantiate, load_scene

    inst = instantiate(load_scene(scene), seed)
    return [(g.name, g.category, g.colour, tuple(g.phrases)) for g in inst.goals]


def percentile_ms(values: list[float], q: float) -> float:
    return float(np.percentile(values, q) * 1000) if values else float("nan")
