"""The detector on rendered images of every built-in scene."""

import numpy as np
import pytest

from workers.perception.detection.detector import ColourShapeDetector
from workers.perception.detection.renders import SCENES, scene_views


@pytest.fixture(scope="module")
def detector():
    return ColourShapeDetector()


@pytest.mark.parametrize("scene", SCENES)
def test_each_goal_object_is_found_where_it_is_in_view(scene, detector):
    found = total = 0
    for lv in scene_views(scene, seed=3, per_object=1, min_pixels=300):
        for name, mask in lv.objects.items():
            if mask.sum() < 300:
                continue
            total += 1
            dets = detector.detect(lv.view.rgb, f"the {name}")
            if dets and (dets[0].mask & mask).sum() >= 0.5 * dets[0].mask.sum():
                found += 1
    assert total >= 2
    assert found >= total - 1, f"{scene}: found {found} of {total}"


def test_nothing_is_reported_for_things_not_there(detector):
    views = list(scene_views("open", seed=3, per_object=1))
    for lv in views:
        for query in ("the purple grape", "the giraffe", "a black ball", "the orange carrot"):
            assert detector.detect(lv.view.rgb, query) == [], query


def test_detections_are_well_formed(detector):
    lv = next(iter(scene_views("open", seed=3, per_object=1)))
    dets = detector.detect(lv.view.rgb, "the red apple")
    for d in dets:
        x0, y0, x1, y1 = d.box
        assert 0 <= x0 < x1 <= 320 and 0 <= y0 < y1 <= 240
        assert d.mask.shape == (240, 320) and 0.5 <= d.score <= 1.0
        ys, xs = np.nonzero(d.mask)
        assert xs.min() >= x0 and xs.max() < x1 and ys.min() >= y0 and ys.max() < y1
    assert [d.score for d in dets] == sorted((d.score for d in dets), reverse=True)


def test_the_generated_split_classifier_beats_the_default_on_test_split_scenes():
    """Scenes of the generator's test split, never fitted to: the classifier trained on its train
    split finds more of their objects, more precisely, than the one fitted to the built-ins."""
    from dataclasses import replace

    from bench.detection_generated import run
    from workers.perception.detection.classifier import GENERATED_WEIGHTS

    generated = run("test", 5, 1, replace(ColourShapeDetector(), weights=str(GENERATED_WEIGHTS)))
    default = run("test", 5, 1)
    g, d = generated["all"], default["all"]
    assert g.recall > d.recall + 0.1 and g.precision > max(d.precision, 0.7), (g, d)


def test_only_a_classifier_trained_on_cut_regions_gets_them():
    """Cutting too-large regions adds pieces (of leaves, of the table) that a classifier not
    trained on them misnames: the shipped ones were not, so neither cuts."""
    from workers.perception.detection.classifier import GENERATED_WEIGHTS, WEIGHTS, load_classifier

    assert not load_classifier(str(WEIGHTS)).cut_large
    assert not load_classifier(str(GENERATED_WEIGHTS)).cut_large
