"""Natural-language goal text -> what to look for: colour bands, a category (shape, size) and
spatial preferences. Unknown content words make the query name something this detector does
not know, which is reported as such (and then detects nothing), never guessed at;
`read_known_query` refuses such a goal outright, naming the words (the gateway's check)."""

from __future__ import annotations

import re
from dataclasses import dataclass

from hyreach.errors import HyReachError
from workers.perception.detection.vocabulary import (
    CATEGORIES,
    CATEGORY_WORDS,
    COLOUR_WORDS,
    FILLER,
    SPATIAL_WORDS,
    Category,
)

MAX_QUERY_CHARS = 200


class QueryError(HyReachError):
    """The goal text cannot be read as a description of an object (empty, too long, not text)."""


class UnknownWordsError(QueryError):
    """The goal has words the reader does not know (`words`), so it would detect nothing."""

    def __init__(self, words: tuple[str, ...]) -> None:
        self.words = tuple(dict.fromkeys(words))
        super().__init__(unknown_words_message(self.words))


@dataclass(frozen=True)
class GoalQuery:
    """What the text asks for: `bands` (colour band names, empty = any of the category's usual
    colours), `category` (None = any object of those colours), `spatial` ((axis, sign) world
    preferences), `unknown` (content words not understood when no known noun names the object:
    such a query matches nothing), and `modifiers` (words not understood beside a known noun,
    "dinner" in "the dinner plate": the noun decides, they are reported, not used)."""

    text: str
    bands: tuple[str, ...]
    category: str | None
    spatial: tuple[tuple[int, int], ...]
    unknown: tuple[str, ...]
    modifiers: tuple[str, ...] = ()

    @property
    def spec(self) -> Category:
        return CATEGORIES[self.category or "object"]

    @property
    def search_bands(self) -> tuple[str, ...]:
        """The bands to segment: the named colours, else the category's usual ones."""
        return self.bands or self.spec.colours

    @property
    def label(self) -> str:
        colour = next((w for w, b in COLOUR_WORDS.items() if b == self.bands), "")
        return " ".join(x for x in (colour, self.category or "object") if x)


def _singular(word: str) -> str:
    for suffix, repl in (("ies", "y"), ("oes", "o"), ("ches", "ch"), ("ses", "s"), ("s", "")):
        if word.endswith(suffix) and len(word) > len(suffix) + 2:
            cand = word[: -len(suffix)] + repl
            if cand in CATEGORY_WORDS or cand in COLOUR_WORDS:
                return cand
    return word


def _compounds(words: list[str]) -> list[str]:
    """Words with two-word nouns ("tennis ball") joined into one."""
    out: list[str] = []
    for w in words:
        if out and f"{out[-1]} {w}" in CATEGORY_WORDS:
            out[-1] = f"{out[-1]} {w}"
        else:
            out.append(w)
    return out


def parse_query(text: object) -> GoalQuery:
    """Read a goal phrase ("the red apple behind the leaves", "yellow fruit, top left").
    Raises QueryError for input that is not a short piece of text naming something."""
    if not isinstance(text, str):
        raise QueryError(f"the goal must be text, got {type(text).__name__}")
    if len(text) > MAX_QUERY_CHARS:
        raise QueryError(f"the goal text is {len(text)} characters; at most {MAX_QUERY_CHARS}")
    if any(ord(c) < 32 and c not in "\t\n" for c in text):
        raise QueryError("the goal text contains control characters")
    words = _compounds([_singular(w) for w in re.findall(r"[a-z]+(?:'[a-z]+)?", text.lower())])
    if not words:
        raise QueryError("the goal text is empty: name the object to reach, e.g. 'the red apple'")
    bands: list[str] = []
    category: str | None = None
    spatial: list[tuple[int, int]] = []
    unknown: list[str] = []
    for i, w in enumerate(words):
        nxt = words[i + 1] if i + 1 < len(words) else ""
        if w == "orange" and (nxt in CATEGORY_WORDS or category is not None):
            bands.extend(COLOUR_WORDS[w])  # "orange ball": the colour
        elif w in CATEGORY_WORDS and (category is None or CATEGORIES[category].shape == "any"):
            category = CATEGORY_WORDS[w]
            if w == "orange" and not bands:
                bands.extend(COLOUR_WORDS[w])
        elif w in COLOUR_WORDS:
            bands.extend(COLOUR_WORDS[w])
        elif w in SPATIAL_WORDS:
            spatial.append(SPATIAL_WORDS[w])
        elif w in CATEGORY_WORDS or w in FILLER:
            continue
        else:
            unknown.append(w)
    if category is None and not bands and not unknown:
        raise QueryError(f"the goal text {text!r} names no object or colour")
    named = category is not None and category != "object"
    return GoalQuery(
        text=text,
        bands=tuple(dict.fromkeys(bands)),
        category=category,
        spatial=tuple(spatial),
        unknown=() if named else tuple(unknown),
        modifiers=tuple(unknown) if named else (),
    )


def unknown_words_message(words: tuple[str, ...]) -> str:
    """What to tell a user whose goal has `words` the reader does not know, and what it does."""
    quoted = [f"'{w}'" for w in words]
    named = quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " or " + quoted[-1]
    nouns = ", ".join(c for c in CATEGORIES if c != "object")
    return (
        f"no idea what {named} {'means' if len(quoted) == 1 else 'mean'}: the goal needs an "
        f"object the reader knows ({nouns}) or a colour, with a shape if you like "
        "('the red ball', 'the blue one')"
    )


def read_known_query(text: object) -> GoalQuery:
    """`parse_query`, refusing a goal with a word the reader does not know (`UnknownWordsError`,
    naming it): the detector would find nothing for it, however long the arm looked."""
    q = parse_query(text)
    if q.unknown:
        raise UnknownWordsError(q.unknown)
    return q
