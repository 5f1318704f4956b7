"""The words the detector understands: colour names with their hue bands, object categories
with their shape and usual colours, and the words that carry no object information.

Hues are degrees on the HSV circle (0 red, 60 yellow, 120 green, 240 blue). Extending the
detector to a new object is adding a line here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Shape = Literal["round", "elongated", "box", "cylinder", "disc", "any"]


@dataclass(frozen=True)
class ColourBand:
    """A colour name: pixels with hue within `half_width` of `hue` (degrees) and at least the
    given saturation and value (0..1) belong to it; achromatic names use `max_saturation`."""

    hue: float = 0.0
    half_width: float = 0.0
    min_saturation: float = 0.35
    min_value: float = 0.15
    max_saturation: float = 1.0
    max_value: float = 1.0


BANDS: dict[str, ColourBand] = {
    # named colours are vivid: brown is dark or greyish orange, so "orange" asks for more
    "red": ColourBand(2.0, 12.0, 0.6),
    "orange": ColourBand(29.0, 9.0, 0.82, 0.25),
    "yellow": ColourBand(52.0, 12.0, 0.62),
    "lime": ColourBand(79.0, 13.0, 0.6),
    "green": ColourBand(125.0, 33.0, 0.55),
    "cyan": ColourBand(180.0, 22.0, 0.55),
    "blue": ColourBand(225.0, 23.0, 0.55),
    "purple": ColourBand(272.0, 24.0, 0.5),
    "pink": ColourBand(322.0, 26.0, 0.45),
    "brown": ColourBand(26.0, 16.0, 0.3, 0.08, max_saturation=0.8, max_value=0.5),
    "white": ColourBand(0.0, 180.0, 0.0, 0.82, max_saturation=0.15),
    "grey": ColourBand(0.0, 180.0, 0.0, 0.3, max_saturation=0.12, max_value=0.8),
    "black": ColourBand(0.0, 180.0, 0.0, 0.0, max_value=0.16),
}

CHROMATIC: tuple[str, ...] = (
    "red", "orange", "yellow", "lime", "green", "cyan", "blue", "purple", "pink",
)  # fmt: skip

# colour words -> the bands they mean
COLOUR_WORDS: dict[str, tuple[str, ...]] = {
    "red": ("red",),
    "crimson": ("red",),
    "scarlet": ("red",),
    "ruby": ("red",),
    "cherry": ("red",),
    "orange": ("orange",),
    "amber": ("orange",),
    "tangerine": ("orange",),
    "yellow": ("yellow",),
    "golden": ("yellow",),
    "gold": ("yellow",),
    "green": ("green", "lime"),
    "lime": ("lime",),
    "emerald": ("green",),
    "olive": ("lime",),
    "blue": ("blue",),
    "navy": ("blue",),
    "azure": ("blue",),
    "cobalt": ("blue",),
    "cyan": ("cyan",),
    "turquoise": ("cyan",),
    "teal": ("cyan",),
    "purple": ("purple",),
    "violet": ("purple",),
    "lilac": ("purple",),
    "magenta": ("pink",),
    "pink": ("pink",),
    "brown": ("brown",),
    "white": ("white",),
    "grey": ("grey",),
    "gray": ("grey",),
    "silver": ("grey",),
    "black": ("black",),
}


@dataclass(frozen=True)
class Category:
    """An object category: its silhouette shape, the bands it usually comes in (used when the
    query names no colour) and its plausible size (radius of the smallest enclosing sphere, m)."""

    shape: Shape
    colours: tuple[str, ...]
    size: tuple[float, float] = (0.015, 0.12)


ANY_COLOUR: tuple[str, ...] = tuple(BANDS)

# What common things look like, from general knowledge (shape, usual colours, size): the
# lexicon the query reader knows. A noun outside it gets its prior from the shape words it
# comes with or is refused by name (`detection.query`).
CATEGORIES: dict[str, Category] = {
    # round
    "apple": Category("round", ("red", "lime", "green", "yellow"), (0.02, 0.06)),
    "orange": Category("round", ("orange",), (0.02, 0.06)),
    "pear": Category("round", ("lime", "green", "yellow"), (0.02, 0.07)),
    "tomato": Category("round", ("red", "orange"), (0.015, 0.06)),
    "lemon": Category("round", ("yellow",), (0.02, 0.05)),
    "plum": Category("round", ("purple", "red"), (0.015, 0.04)),
    "peach": Category("round", ("orange", "pink", "yellow"), (0.02, 0.05)),
    "onion": Category("round", ("brown", "white", "purple"), (0.02, 0.06)),
    "potato": Category("round", ("brown", "yellow"), (0.02, 0.07)),
    "grape": Category("round", ("purple", "lime", "green"), (0.005, 0.025)),
    "ball": Category("round", ANY_COLOUR, (0.015, 0.12)),
    "tennis ball": Category("round", ("lime", "yellow"), (0.025, 0.045)),
    # elongated
    "banana": Category("elongated", ("yellow", "lime"), (0.05, 0.15)),
    "cucumber": Category("elongated", ("green",), (0.05, 0.15)),
    "carrot": Category("elongated", ("orange",), (0.04, 0.13)),
    "eggplant": Category("elongated", ("purple", "black"), (0.04, 0.13)),
    "zucchini": Category("elongated", ("green", "yellow"), (0.05, 0.15)),
    "marker": Category("elongated", ("black", "red", "blue", "green"), (0.03, 0.1)),
    # upright cylinders
    "mug": Category("cylinder", ANY_COLOUR, (0.03, 0.09)),
    "cup": Category("cylinder", ANY_COLOUR, (0.03, 0.08)),
    "can": Category("cylinder", ANY_COLOUR, (0.03, 0.09)),
    "bottle": Category("cylinder", ANY_COLOUR, (0.05, 0.2)),
    "jar": Category("cylinder", ANY_COLOUR, (0.03, 0.1)),
    "candle": Category("cylinder", ANY_COLOUR, (0.02, 0.1)),
    # boxes
    "cube": Category("box", ANY_COLOUR, (0.01, 0.08)),
    "dice": Category("box", ("white", "red", "black"), (0.006, 0.025)),
    "book": Category("box", ANY_COLOUR, (0.06, 0.16)),
    "brick": Category("box", ("red", "brown", "orange"), (0.04, 0.1)),
    "box": Category("box", ANY_COLOUR, (0.03, 0.15)),
    "sponge": Category("box", ("yellow", "green", "blue", "pink"), (0.03, 0.08)),
    # flat discs
    "puck": Category("disc", ("black",), (0.025, 0.05)),
    "coaster": Category("disc", ANY_COLOUR, (0.03, 0.07)),
    "plate": Category("disc", ANY_COLOUR, (0.06, 0.15)),
    # groups
    "fruit": Category("any", ("red", "orange", "yellow", "lime", "green", "purple"), (0.015, 0.15)),
    "object": Category("any", ANY_COLOUR, (0.01, 0.15)),
}

# what "fruit" means (the produce a farm or garden robot picks)
FRUIT: tuple[str, ...] = (
    "apple", "orange", "pear", "tomato", "lemon", "plum", "peach", "grape", "banana",
)  # fmt: skip

# nouns -> categories (plurals are folded before lookup; two-word nouns are read as one)
CATEGORY_WORDS: dict[str, str] = {
    **{name: name for name in CATEGORIES},
    "tomatoe": "tomato",
    "mandarin": "orange",
    "clementine": "orange",
    "nectarine": "peach",
    "apricot": "peach",
    "spud": "potato",
    "shallot": "onion",
    "teacup": "cup",
    "beaker": "cup",
    "tumbler": "cup",
    "glass": "cup",
    "tin": "can",
    "soda": "can",
    "block": "cube",
    "cuboid": "cube",
    "die": "dice",
    "carton": "box",
    "crate": "box",
    "notebook": "book",
    "sphere": "ball",
    "globe": "ball",
    "orb": "ball",
    "aubergine": "eggplant",
    "courgette": "zucchini",
    "pen": "marker",
    "crayon": "marker",
    "disc": "coaster",
    "disk": "coaster",
    "dish": "plate",
    "saucer": "plate",
    "produce": "fruit",
    "berry": "grape",
    "thing": "object",
    "item": "object",
    "target": "object",
}

# words that carry no object information here (articles, verbs, relations to other things)
FILLER: frozenset[str] = frozenset(
    """
    a an the this that these those of on in at to by with from near next behind under below
    above over beside between among amongst inside into onto and or please reach go grab touch
    get find pick point me my your its it is are be one ripe fresh small big large little tiny
    shiny round whole single hanging sitting lying placed plant tree leaves leaf branch
    branches wall board hole holes shelf table pot pillar there here side top
    bottom left right middle centre center front back corner far close nearest furthest upper
    lower coloured colored
    """.split()  # noqa: SIM905 (a word list reads better as text)
)

SPATIAL_WORDS: dict[str, tuple[int, int]] = {
    # (axis, sign) in the world frame seen from the robot: x ahead, y left, z up
    "left": (1, 1),
    "right": (1, -1),
    "top": (2, 1),
    "upper": (2, 1),
    "bottom": (2, -1),
    "lower": (2, -1),
    "front": (0, -1),
    "nearest": (0, -1),
    "back": (0, 1),
    "furthest": (0, 1),
}
