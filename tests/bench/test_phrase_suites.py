"""The phrase suites: paraphrases use the reader's own synonyms, cases name an object in view
beside a distractor of its colour or category, and a short run scores each suite it meets."""

from bench.phrase_suites import SUITES, paraphrase, run
from workers.perception.detection.query import parse_query


def test_paraphrases_read_back_to_the_same_colour_and_category():
    for colour, category in (("red", "apple"), ("purple", "eggplant"), ("grey", "can")):
        for k in range(3):
            text = paraphrase(colour, category, k)
            assert text is not None and text != f"the {colour} {category}"
            q = parse_query(text)
            assert q.category == category and q.bands == (colour,), text
    assert paraphrase("black", "puck", 0) is None  # the reader has no other word for either


def test_a_short_run_scores_the_suites_it_meets():
    scores = run("test", 3)
    assert set(scores) <= set(SUITES) and scores
    for s in scores.values():
        assert 0 <= s.passed <= s.total and s.total > 0
