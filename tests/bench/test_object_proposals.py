"""The object-proposal benchmark (`bench.object_proposals`) scores what it says: a cached
reconstruction's objects are found when a proposal's footprint holds their true centre, with
their colour and shape compared (the synthetic table of the proposals' own tests)."""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np

from bench.object_proposals import report, score
from tests.workers.perception.test_objects import OBJECTS, TRUTH, _plane


def test_a_cached_scene_is_scored_object_by_object(tmp_path: Path) -> None:
    g = np.random.default_rng(0)
    table = _plane((0.5, 1.1), (-0.3, 0.3), 0.0)
    parts = [(table, (150, 110, 70))] + [(make(g), rgb) for make, rgb in OBJECTS.values()]
    pts = np.concatenate([p for p, _ in parts])
    cols = np.concatenate([np.tile(np.array(rgb, np.uint8), (len(p), 1)) for p, rgb in parts])
    objects = [(name, colour, shape, np.asarray(c)) for name, (shape, colour, c) in TRUTH.items()]
    objects.append(("far plum", "purple", "sphere", np.array([0.6, 0.25, 0.03])))  # not there
    with (tmp_path / "7.pkl").open("wb") as f:
        pickle.dump({"points": pts, "colors": cols, "objects": objects}, f)
    t = score([7], tmp_path)
    assert (t.objects, t.scenes) == (5, 1)
    # the shelf is missing here: the brown cube floats, its support is its own bottom
    assert t.found == 4 and t.colour == 4, t
    assert t.by_colour["purple"] == [1, 0]
    assert "objects found | 4/5 (80 %)" in report("test", [7], t)
