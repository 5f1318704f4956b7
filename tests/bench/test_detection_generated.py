"""The detection benchmark on generated scenes: its absent phrasings name nothing in the scene,
and a one-scene run scores every slice it reports."""

from bench.detection_generated import ABSENT_PER_SCENE, phrases_of, run
from sim_backend.scenes import instantiate
from sim_backend.scenes.generator import generate


def test_absent_phrasings_name_nothing_in_the_scene():
    for seed in (20000, 20001, 20002, 20005):  # 20005 grows a plant
        goals = instantiate(generate(seed), seed).goals  # the plant's fruits included
        phrases = phrases_of(seed)
        absent = [p for p, name in phrases if not name]
        assert len(absent) == ABSENT_PER_SCENE
        present = {f"{g.colour} {g.category}" for g in goals}
        assert all(p.removeprefix("the ") not in present for p in absent)
        assert {name for _, name in phrases if name} == {g.name for g in goals}


def test_a_one_scene_run_scores_its_slices():
    scores = run("test", 1, 1)
    assert scores["all"].tp + scores["all"].fn > 0
    assert any(k.startswith("colour:") for k in scores) and any(
        k.startswith("shape:") for k in scores
    )
    assert scores["all"].tp + scores["all"].fn == sum(
        s.tp + s.fn for k, s in scores.items() if k.startswith("noun:")
    )
