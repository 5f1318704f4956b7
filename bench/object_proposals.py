"""Object proposals from the reconstruction alone (`workers.perception.objects`, issue 17), on
generated scenes the project never fitted to.

Per scene (`sim_backend.scenes.generator`, a split's first seeds): one round of the reach's
exploration from home on the PyBullet arm (16 views), the stereo reconstruction, then the
proposals. A scene object counts as found when its true centre lies within a proposal's
footprint (its points' horizontal extent, 1 cm margin); its proposal's colour name and shape
class are then compared with the object's (a capsule is "elongated"). The reconstruction of
each scene is kept under `--cache` (delete it to measure again).

    python -m bench.object_proposals [--split test] [--scenes 40] [--no-write]
"""

from __future__ import annotations

import argparse
import pickle
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bench.report import machine_line, write_section
from sim_backend.scenes.generator import generate, split_seeds
from workers.perception.cloud import PointCloud
from workers.perception.objects import ObjectProposal, propose_objects

CACHE = Path("out/bench/object_proposals")
FORM = {"sphere": "sphere", "box": "box", "cylinder": "cylinder", "disc": "disc"}
FORM["capsule"] = "elongated"


def perceived(seed: int, cache: Path) -> dict[str, Any]:
    """The cloud one exploration round reconstructs in generated scene `seed`, and the true
    objects (name, colour, form, centre (3,) m); cached."""
    path = cache / f"{seed}.pkl"
    if path.exists():
        with path.open("rb") as f:
            return dict(pickle.load(f))
    from sim_backend.pybullet.backend import PyBulletArm
    from workers.perception.pipeline import perceive

    scene = generate(seed)
    with PyBulletArm() as arm:
        arm.reset(scene, 0)
        run = perceive(arm, "the red ball", np.asarray(scene.home, float), max_rounds=0)
        assert arm.truth is not None  # the simulated arm always serves its truth
        truth = arm.truth.goal_positions()
    objects = [
        (g.name, g.colour, FORM[g.shape.type], np.asarray(truth[g.name], float))
        for g in scene.goals
    ]
    out = {"points": run.cloud.points, "colors": run.cloud.colors, "objects": objects}
    cache.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as f:
        pickle.dump(out, f)
    return out


def covering(props: list[ObjectProposal], points: np.ndarray, c: np.ndarray) -> int:
    """The index of the proposal whose footprint (1 cm margin) holds `c` (3,) and whose centre
    is nearest it; -1 when none does."""
    best, best_d = -1, np.inf
    for k, o in enumerate(props):
        xy = points[o.index, :2]
        if np.all(c[:2] >= xy.min(axis=0) - 0.01) and np.all(c[:2] <= xy.max(axis=0) + 0.01):
            d = float(np.linalg.norm(o.centre[:2] - c[:2]))
            if d < best_d:
                best, best_d = k, d
    return best


@dataclass
class Tally:
    objects: int = 0
    found: int = 0
    colour: int = 0
    shape: int = 0
    proposals: int = 0
    scenes: int = 0
    centre_cm: list[float] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)
    by_colour: dict[str, list[int]] = field(default_factory=dict)  # colour: [objects, found]
    by_form: dict[str, list[int]] = field(default_factory=dict)  # form: [found, shape right]


def score(seeds: list[int], cache: Path) -> Tally:
    t = Tally()
    for seed in seeds:
        d = perceived(seed, cache)
        cloud = PointCloud(d["points"], d["colors"], np.ones(len(d["points"]), np.float32))
        t0 = time.perf_counter()
        props = propose_objects(cloud)
        t.seconds.append(time.perf_counter() - t0)
        t.scenes += 1
        t.proposals += len(props)
        for _, colour, form, c in d["objects"]:
            t.objects += 1
            row = t.by_colour.setdefault(colour, [0, 0])
            row[0] += 1
            k = covering(props, cloud.points, c)
            if k < 0:
                continue
            o = props[k]
            t.found += 1
            row[1] += 1
            t.colour += o.colour == colour
            t.shape += o.shape == form
            f = t.by_form.setdefault(form, [0, 0])
            f[0] += 1
            f[1] += o.shape == form
            t.centre_cm.append(100 * float(np.linalg.norm(o.centre - c)))
    return t


def _pct(a: int, b: int) -> str:
    return f"{a}/{b} ({100 * a / max(b, 1):.0f} %)"


def report(split: str, seeds: list[int], t: Tally) -> str:
    colours = " ".join(
        f"{name} {found}/{n}," for name, (n, found) in sorted(t.by_colour.items())
    ).rstrip(",")
    forms = " ".join(
        f"{name} {right}/{n}," for name, (n, right) in sorted(t.by_form.items())
    ).rstrip(",")
    return "\n".join(
        [
            "## Object proposals from the reconstruction (issue 17)",
            "",
            machine_line(),
            "",
            f"`python -m bench.object_proposals --split {split} --scenes {len(seeds)}`: generated"
            f" {split}-split scenes {seeds[0]}-{seeds[-1]}, one exploration round from home (16",
            "views), the stereo reconstruction, `objects.propose_objects`. Found: the object's",
            "true centre lies in a proposal's footprint (1 cm margin). Its thresholds were set on",
            "dev-split scenes 10,000-10,011, never on these.",
            "",
            "| measure | value |",
            "| --- | --- |",
            f"| objects found | {_pct(t.found, t.objects)} |",
            f"| colour name right (of found) | {_pct(t.colour, t.found)} |",
            f"| shape class right (of found) | {_pct(t.shape, t.found)} |",
            f"| centre error, median (cm) | {statistics.median(t.centre_cm or [0.0]):.1f} |",
            f"| proposals per scene | {t.proposals / max(t.scenes, 1):.1f} |",
            f"| proposal time per scene, median (ms) | "
            f"{1000 * statistics.median(t.seconds or [0.0]):.0f} |",
            "",
            f"Found by colour: {colours}. Shape right by form: {forms}.",
        ]
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--split", default="test", choices=("train", "dev", "test"))
    ap.add_argument("--scenes", type=int, default=40)
    ap.add_argument("--cache", type=Path, default=CACHE)
    ap.add_argument("--no-write", action="store_true", help="print only")
    args = ap.parse_args()
    seeds = split_seeds(args.split, args.scenes)
    body = report(args.split, seeds, score(seeds, args.cache / args.split))
    print(body)
    if not args.no_write:
        write_section("object-proposals", body)


if __name__ == "__main__":
    main()
