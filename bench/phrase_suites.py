"""Phrase suites on procedural scenes (`sim_backend.scenes.generator`, by default the test split):
does the detector's best detection land on the object the phrase names when something in the
same view could be confused with it?

- `colour distractor`: another object of the same colour family and another category is in
  view ("the red apple" beside a red brick);
- `category distractor`: another object of the same category and another colour is in view
  ("the red apple" beside a green apple);
- `paraphrase`: the object named with a synonym of its colour and of its category where the
  reader has them ("the scarlet aubergine"), or of one of the two.

    python -m bench.phrase_suites [--split test] [--scenes 40] [--weights PATH]

Views as `bench.detection_generated` (two per object, the object covering 150 px or more);
an object counts where it covers 150 px or more; a phrase passes when the best detection has
at least half its pixels on the named object. Nothing here is tuned on.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from dataclasses import dataclass, replace

from sim_backend.scenes import instantiate
from sim_backend.scenes.generator import generate, split_seeds
from workers.perception.detection.detector import ColourShapeDetector, Detector
from workers.perception.detection.renders import LabelledView, scene_views
from workers.perception.detection.vocabulary import CATEGORY_WORDS, COLOUR_WORDS

MIN_PIXELS = 150
SUITES = ("colour distractor", "category distractor", "paraphrase")


@dataclass
class SuiteScore:
    passed: int = 0
    total: int = 0

    @property
    def rate(self) -> float:
        return self.passed / max(1, self.total)


def synonyms(colour: str, category: str) -> tuple[list[str], list[str]]:
    """Other words the reader takes for the colour family and for the category."""
    colours = [w for w, b in COLOUR_WORDS.items() if b == (colour,) and w != colour]
    nouns = [w for w, c in CATEGORY_WORDS.items() if c == category and w != category]
    return colours, nouns


def paraphrase(colour: str, category: str, k: int) -> str | None:
    """The `k`-th paraphrase of "the COLOUR CATEGORY" (synonyms of both, else of one), or None
    when the reader knows no synonym of either."""
    colours, nouns = synonyms(colour, category)
    if not colours and not nouns:
        return None
    c = colours[k % len(colours)] if colours else colour
    n = nouns[k % len(nouns)] if nouns else category
    return f"the {c} {n}"


def cases(lv: LabelledView, colours: dict[str, str], k: int) -> list[tuple[str, str, str]]:
    """(suite, phrase, object name) for the objects well in view `lv`."""
    seen = [n for n, m in lv.objects.items() if int(m.sum()) >= MIN_PIXELS]
    out = []
    for name in seen:
        colour, category = colours[name], lv.categories[name]
        others = [o for o in seen if o != name]
        phrase = f"the {colour} {category}"
        if any(colours[o] == colour and lv.categories[o] != category for o in others):
            out.append(("colour distractor", phrase, name))
        if any(lv.categories[o] == category and colours[o] != colour for o in others):
            out.append(("category distractor", phrase, name))
        para = paraphrase(colour, category, k)
        if para is not None:
            out.append(("paraphrase", para, name))
    return out


def run(split: str, n: int, detector: Detector | None = None) -> dict[str, SuiteScore]:
    """Pass counts per suite over the first `n` scenes of `split`."""
    det = detector or ColourShapeDetector()
    scores: dict[str, SuiteScore] = defaultdict(SuiteScore)
    for seed in split_seeds(split, n):
        scene = generate(seed)
        colours = {g.name: g.colour for g in instantiate(scene, seed).goals}
        for k, lv in enumerate(scene_views(scene, seed, per_object=2, min_pixels=MIN_PIXELS)):
            for suite, phrase, name in cases(lv, colours, k):
                found = det.detect(lv.view.rgb, phrase)
                mask = lv.objects[name]
                ok = bool(found) and (found[0].mask & mask).sum() >= 0.5 * found[0].mask.sum()
                scores[suite].total += 1
                scores[suite].passed += int(ok)
    return dict(scores)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--split", default="test", choices=("train", "dev", "test"))
    ap.add_argument("--scenes", type=int, default=40)
    ap.add_argument("--weights", help="region classifier weights (default: the shipped ones)")
    args = ap.parse_args()
    det = ColourShapeDetector()
    if args.weights:
        det = replace(det, weights=args.weights)
    t0 = time.time()
    scores = run(args.split, args.scenes, det)
    print(f"{args.split} split, first {args.scenes} scenes, {time.time() - t0:.0f} s")
    print("| suite | phrases | passed |")
    print("| --- | --- | --- |")
    for suite in SUITES:
        s = scores.get(suite, SuiteScore())
        print(f"| {suite} | {s.total} | {s.rate:.3f} |")


if __name__ == "__main__":
    main()
