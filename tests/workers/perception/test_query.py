"""Reading goal text: colours, categories, paraphrases, spatial words, and malformed input."""

import pytest

from workers.perception.detection.query import (
    MAX_QUERY_CHARS,
    QueryError,
    UnknownWordsError,
    parse_query,
    read_known_query,
)
from workers.perception.detection.vocabulary import CATEGORIES


@pytest.mark.parametrize(
    ("text", "bands", "category"),
    [
        ("the red apple behind the leaves", ("red",), "apple"),
        ("ripe tomato on the plant", (), "tomato"),
        ("the blue mug behind the wall", ("blue",), "mug"),
        ("yellow fruit, top left", ("yellow",), "fruit"),
        ("orange", ("orange",), "orange"),
        ("the orange ball", ("orange",), "ball"),
        ("Crimson APPLES", ("red",), "apple"),
        ("a teacup", (), "cup"),
        ("the green block", ("green", "lime"), "cube"),
        ("the yellow tennis balls", ("yellow",), "tennis ball"),
        ("a white dinner plate", ("white",), "plate"),
        ("the brown box on the shelf", ("brown",), "box"),
        ("the black aubergine", ("black",), "eggplant"),
    ],
)
def test_phrases_are_read(text, bands, category):
    q = parse_query(text)
    assert q.bands == bands and q.category == category and not q.unknown


def test_words_it_does_not_know_beside_a_known_noun_are_modifiers_not_unknown():
    q = parse_query("a white dinner plate next to the giraffe")
    assert q.category == "plate" and q.unknown == () and q.modifiers == ("dinner", "giraffe")
    assert read_known_query("the soup can").category == "can"


def test_spatial_words_are_world_directions():
    q = parse_query("yellow fruit, top left")
    assert set(q.spatial) == {(2, 1), (1, 1)}  # +z, +y seen from the robot


def test_unknown_nouns_are_kept_not_guessed():
    q = parse_query("the giraffe")
    assert q.unknown == ("giraffe",) and q.category is None


def test_a_known_read_refuses_unknown_words_naming_them_and_what_it_knows():
    with pytest.raises(UnknownWordsError) as err:
        read_known_query("the red giraffe near the zebras and the giraffe")
    assert err.value.words == ("giraffe", "zebras")
    msg = str(err.value)
    assert msg.startswith("no idea what 'giraffe' or 'zebras' mean: ")
    assert all(c in msg for c in CATEGORIES if c != "object")
    with pytest.raises(UnknownWordsError, match="no idea what 'flurb' means: "):
        read_known_query("flurb")


@pytest.mark.parametrize("text", ["the red apple behind the leaves", "the red one", "blue block"])
def test_a_known_read_accepts_known_words_and_colour_descriptions(text):
    assert read_known_query(text) == parse_query(text)


@pytest.mark.parametrize(
    ("bad", "match"),
    [
        ("", "empty"),
        ("   ", "empty"),
        ("the " + "x" * 10_000, "characters"),
        (b"red apple", "text"),
        (42, "text"),
        (None, "text"),
        ("red\x00apple", "control"),
        ("the of and", "names no object"),
    ],
)
def test_malformed_queries_get_a_clear_error(bad, match):
    with pytest.raises(QueryError, match=match):
        parse_query(bad)


def test_the_limit_is_documented():
    assert MAX_QUERY_CHARS == 200
    parse_query("red apple " + "a" * (MAX_QUERY_CHARS - 11))
