"""Procedural scenes for training and evaluating open-vocabulary reaching on scenes the project
has not seen: objects of many categories (round, box, upright cylinder, flat disc, elongated),
in every colour family including the achromatic ones, standing on the table or on supports of
random height, with distractors of the same colour or the same category, optional occluders
(a pillar; a leafy plant with fruits hung among its leaves, as farms and gardens have), and
random backgrounds. A scene is a pure function of its seed; the seed's range is its split:

- train: 0-9,999 (what a classifier may fit),
- dev: 10,000-19,999 (what a threshold may be tuned on),
- test: 20,000-29,999 (what a figure is reported on, nothing else).

Colours come from fixed HSV definitions of the colour names (standard hue circle, not the
built-in scenes' objects), each drawn with some spread. World frame z up, metres; the arm's
base at the origin, its home camera at about (0.55, 0, 0.35) looking along +x.

    python -m sim_backend.scenes.generator --seed 20001 [--out my_scene.yaml]
"""

from __future__ import annotations

import argparse
import colorsys
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from hyreach.scene.schema import Scene, TextureKind

SPLITS: dict[str, tuple[int, int]] = {
    "train": (0, 10_000),
    "dev": (10_000, 20_000),
    "test": (20_000, 30_000),
}
HOME = (2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0)
# where objects are placed: in front of the home camera, within the arm's comfortable reach
REGION_X, REGION_Y = (0.62, 0.9), (-0.24, 0.24)  # m
CLEARANCE = 0.015  # m between two objects' footprints

Form = Literal["sphere", "box", "cylinder", "disc", "capsule"]


def split_of(seed: int) -> str:
    """The split ("train", "dev" or "test") a generator seed belongs to."""
    for name, (lo, hi) in SPLITS.items():
        if lo <= seed < hi:
            return name
    raise ValueError(f"generator seeds lie in 0..{SPLITS['test'][1] - 1}, got {seed}")


def split_seeds(split: str, n: int) -> list[int]:
    """The first `n` seeds of a split."""
    if split not in SPLITS:
        raise ValueError(f"split must be one of {', '.join(SPLITS)}, got {split!r}")
    lo, hi = SPLITS[split]
    if not 0 < n <= hi - lo:
        raise ValueError(f"n must be in 1..{hi - lo}, got {n}")
    return list(range(lo, lo + n))


@dataclass(frozen=True)
class Colour:
    """A colour name by HSV (hue degrees, saturation and value 0..1) and the spread drawn
    around it."""

    hue: float
    saturation: float
    value: float
    hue_spread: float = 8.0
    sv_spread: float = 0.08


COLOURS: dict[str, Colour] = {
    "red": Colour(0.0, 0.85, 0.75),
    "orange": Colour(30.0, 0.9, 0.9),
    "yellow": Colour(55.0, 0.85, 0.9),
    "lime": Colour(90.0, 0.75, 0.75),
    "green": Colour(125.0, 0.75, 0.55),
    "cyan": Colour(180.0, 0.75, 0.75),
    "blue": Colour(225.0, 0.8, 0.7),
    "purple": Colour(275.0, 0.65, 0.55),
    "pink": Colour(325.0, 0.5, 0.9),
    "brown": Colour(25.0, 0.65, 0.35, hue_spread=6.0, sv_spread=0.05),
    "white": Colour(0.0, 0.03, 0.93, hue_spread=180.0, sv_spread=0.03),
    "grey": Colour(0.0, 0.03, 0.5, hue_spread=180.0, sv_spread=0.06),
    "black": Colour(0.0, 0.05, 0.1, hue_spread=180.0, sv_spread=0.03),
}
ACHROMATIC = ("white", "grey", "black")
ANY = tuple(COLOURS)


def rgb(name: str, rng: np.random.Generator) -> tuple[float, float, float]:
    """An RGB colour (0..1) of the named family, drawn within its spread."""
    c = COLOURS[name]
    h = (c.hue + rng.uniform(-c.hue_spread, c.hue_spread)) % 360.0
    s = float(np.clip(c.saturation + rng.uniform(-c.sv_spread, c.sv_spread), 0.0, 1.0))
    v = float(np.clip(c.value + rng.uniform(-c.sv_spread, c.sv_spread), 0.0, 1.0))
    r, g, b = colorsys.hsv_to_rgb(h / 360.0, s, v)
    return (round(r, 4), round(g, 4), round(b, 4))


@dataclass(frozen=True)
class Kind:
    """An object category the generator makes: its `form`, its dimensions (m: `size` the
    radius range of a sphere, cylinder, disc or capsule, or the edge range of a cube; `extent`
    the height of a cylinder or disc, the length of a capsule's straight part, or a box's three
    edges as shares of `size`), the colour families it comes in and its texture."""

    form: Form
    size: tuple[float, float]
    colours: tuple[str, ...]
    texture: TextureKind = "plain"
    extent: tuple[float, ...] = ()


KINDS: dict[str, Kind] = {
    # round
    "apple": Kind("sphere", (0.028, 0.04), ("red", "green", "yellow"), "fruit"),
    "orange": Kind("sphere", (0.032, 0.045), ("orange",), "fruit"),
    "lemon": Kind("sphere", (0.024, 0.032), ("yellow",), "fruit"),
    "plum": Kind("sphere", (0.02, 0.028), ("purple", "red"), "fruit"),
    "peach": Kind("sphere", (0.028, 0.038), ("orange", "pink"), "fruit"),
    "tomato": Kind("sphere", (0.024, 0.038), ("red",), "fruit"),
    "onion": Kind("sphere", (0.028, 0.04), ("brown", "white", "purple"), "fruit"),
    "potato": Kind("sphere", (0.028, 0.042), ("brown",), "fabric"),
    "ball": Kind("sphere", (0.03, 0.06), ANY, "plain"),
    "tennis ball": Kind("sphere", (0.032, 0.034), ("lime", "yellow"), "fabric"),
    # boxes: (x, y, z) edges as shares of the size drawn
    "cube": Kind("box", (0.04, 0.06), ANY, "checker", (1.0, 1.0, 1.0)),
    "dice": Kind("box", (0.016, 0.024), ("white", "red", "black"), "plain", (1.0, 1.0, 1.0)),
    "book": Kind("box", (0.14, 0.2), ANY, "fabric", (0.7, 1.0, 0.2)),
    "brick": Kind("box", (0.1, 0.12), ("red", "brown"), "wall", (1.0, 0.5, 0.35)),
    "box": Kind("box", (0.07, 0.12), ("brown", "white"), "wood", (1.0, 0.8, 0.7)),
    "sponge": Kind(
        "box", (0.08, 0.1), ("yellow", "green", "blue", "pink"), "fabric", (1.0, 0.65, 0.35)
    ),
    # upright cylinders: extent = height
    "mug": Kind("cylinder", (0.035, 0.045), ANY, "plain", (0.09,)),
    "can": Kind(
        "cylinder", (0.032, 0.034), ("red", "grey", "blue", "green", "yellow"), "metal", (0.12,)
    ),
    "bottle": Kind("cylinder", (0.03, 0.038), ("green", "blue", "white", "brown"), "plain", (0.2,)),
    "jar": Kind(
        "cylinder", (0.035, 0.045), ("white", "brown", "yellow", "orange"), "plain", (0.1,)
    ),
    "candle": Kind("cylinder", (0.018, 0.025), ("white", "red", "yellow"), "plain", (0.1,)),
    "cup": Kind("cylinder", (0.03, 0.038), ("white", "blue", "red", "green"), "plain", (0.08,)),
    # flat discs: extent = thickness
    "puck": Kind("disc", (0.036, 0.04), ("black",), "plain", (0.025,)),
    "coaster": Kind("disc", (0.045, 0.055), ("brown", "white", "grey", "cyan"), "fabric", (0.008,)),
    "plate": Kind("disc", (0.09, 0.11), ("white", "blue", "grey"), "plain", (0.015,)),
    # elongated, lying on their side: extent = straight length
    "banana": Kind("capsule", (0.016, 0.02), ("yellow", "lime"), "fruit", (0.12,)),
    "cucumber": Kind("capsule", (0.018, 0.022), ("green",), "fruit", (0.14,)),
    "carrot": Kind("capsule", (0.012, 0.016), ("orange",), "fruit", (0.11,)),
    "eggplant": Kind("capsule", (0.03, 0.035), ("purple", "black"), "fruit", (0.09,)),
    "marker": Kind("capsule", (0.008, 0.01), ("black", "red", "blue", "green"), "plain", (0.11,)),
    "zucchini": Kind("capsule", (0.02, 0.024), ("green", "yellow"), "fruit", (0.15,)),
}

BACKGROUNDS: tuple[tuple[TextureKind, str], ...] = (
    ("wall", "white"), ("wall", "grey"), ("wood", "brown"), ("fabric", "blue"),
    ("plain", "grey"), ("fabric", "green"), ("wall", "yellow"), ("plain", "black"),
)  # fmt: skip


SUPPORT_LOOKS: tuple[tuple[TextureKind, str], ...] = (
    ("wood", "brown"), ("fabric", "blue"), ("plain", "grey"), ("wood", "white"), ("metal", "grey"),
)  # fmt: skip


def _mm(v: float) -> float:
    """A length rounded to 0.1 mm (readable scene files)."""
    return round(float(v), 4)


@dataclass
class _Placed:
    """An object being placed: its footprint centre (x, y) and radius (m), its scene entry."""

    x: float
    y: float
    r: float
    entry: dict[str, Any]


def _material(texture: TextureKind, colour: str, rng: np.random.Generator) -> dict[str, Any]:
    return {
        "texture": texture,
        "color": list(rgb(colour, rng)),
        "texture_scale": round(float(rng.uniform(0.05, 0.3)), 3),
    }


def _shape(
    kind: Kind, name: str, colour: str, x: float, y: float, base_z: float, rng: np.random.Generator
) -> tuple[dict[str, Any], float]:
    """The primitive (scene entry) of a `kind` object resting at (x, y) on a surface at
    `base_z`, and its footprint radius (m)."""
    s = _mm(rng.uniform(*kind.size))
    yaw = round(float(rng.uniform(-np.pi, np.pi)), 4)
    mat = _material(kind.texture, colour, rng)
    common = {"name": name, "material": mat}
    if kind.form == "sphere":
        pos = [x, y, _mm(base_z + s)]
        return {"type": "sphere", "position": pos, "radius": s, **common}, s
    if kind.form == "box":
        size = [_mm(s * e) for e in kind.extent]
        pos = [x, y, _mm(base_z + size[2] / 2)]
        foot = 0.5 * float(np.hypot(size[0], size[1]))
        return {"type": "box", "position": pos, "rpy": [0.0, 0.0, yaw], "size": size,
                **common}, foot  # fmt: skip
    if kind.form in ("cylinder", "disc"):
        h = _mm(kind.extent[0] * rng.uniform(0.85, 1.15))
        pos = [x, y, _mm(base_z + h / 2)]
        return {"type": "cylinder", "position": pos, "radius": s, "length": h, **common}, s
    length = _mm(kind.extent[0] * rng.uniform(0.85, 1.15))  # capsule on its side
    pos = [x, y, _mm(base_z + s)]
    lying = [0.0, round(np.pi / 2, 6), yaw]
    entry = {"type": "capsule", "position": pos, "rpy": lying, "radius": s, "length": length,
             **common}  # fmt: skip
    return entry, 0.5 * length + s


def _supports(rng: np.random.Generator) -> list[tuple[dict[str, Any], tuple[float, ...]]]:
    """0-2 supports (a shelf block, a crate, a low platform) in the object region, each with
    its top's footprint (x0, x1, y0, y1) and height (m)."""
    out: list[tuple[dict[str, Any], tuple[float, ...]]] = []
    n = int(rng.choice([0, 1, 1, 2]))
    ys = sorted(rng.uniform(*REGION_Y, n)) if n else []
    for k, yc in enumerate(ys):
        w, d, h = (
            _mm(rng.uniform(0.12, 0.2)),
            _mm(rng.uniform(0.12, 0.2)),
            _mm(rng.uniform(0.04, 0.16)),
        )
        xc = _mm(rng.uniform(REGION_X[0] + d / 2, REGION_X[1] - d / 2 + 0.05))
        yc = _mm(np.clip(yc + (k - 0.5) * 0.1, REGION_Y[0] + w / 2, REGION_Y[1] - w / 2))
        texture, colour = SUPPORT_LOOKS[int(rng.integers(len(SUPPORT_LOOKS)))]
        entry = {"type": "box", "name": f"support_{k}", "position": [xc, yc, h / 2],
                 "size": [d, w, h], "material": _material(texture, colour, rng)}  # fmt: skip
        out.append((entry, (xc - d / 2, xc + d / 2, yc - w / 2, yc + w / 2, h)))
    return out


def _pick_kinds(rng: np.random.Generator, n: int) -> list[tuple[str, str]]:
    """(category, colour) of the goal and `n - 1` others: a distractor of the goal's colour
    and another category, one of its category and another colour, the rest at random."""
    names = sorted(KINDS)
    goal = names[int(rng.integers(len(names)))]
    colour = KINDS[goal].colours[int(rng.integers(len(KINDS[goal].colours)))]
    picked = [(goal, colour)]
    same_colour = [c for c in names if c != goal and colour in KINDS[c].colours]
    if same_colour and rng.random() < 0.6:
        picked.append((same_colour[int(rng.integers(len(same_colour)))], colour))
    others = [c for c in KINDS[goal].colours if c != colour]
    if others and rng.random() < 0.5:
        picked.append((goal, others[int(rng.integers(len(others)))]))
    while len(picked) < n:
        cat = names[int(rng.integers(len(names)))]
        picked.append((cat, KINDS[cat].colours[int(rng.integers(len(KINDS[cat].colours)))]))
    return picked[:n]


MIN_OBJECTS = 3  # a scene has the goal and at least two other objects
PLANT_SHARE = 0.4  # of scenes with a leafy plant in the object region
PLANT_FOOTPRINT = 0.14  # m, the radius about its base kept clear of other objects
FRUIT_KINDS = ("apple", "orange", "lemon", "plum", "peach", "tomato")  # what a plant may bear


def _plant(
    rng: np.random.Generator, supports: list[tuple[dict[str, Any], tuple[float, ...]]]
) -> tuple[dict[str, Any], tuple[float, float]] | None:
    """A leafy plant (scene `plant` entry) standing on the table in the object region clear of
    the supports, bearing one or two fruits, and its base (x, y) m; None when there is no room."""
    for _ in range(20):
        x = _mm(rng.uniform(REGION_X[0] + 0.05, REGION_X[1]))
        y = _mm(rng.uniform(REGION_Y[0] + 0.06, REGION_Y[1] - 0.06))
        if all(
            np.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1)) > 0.7 * PLANT_FOOTPRINT
            for _, (x0, x1, y0, y1, _t) in supports
        ):
            break
    else:
        return None
    fruits = []
    for k in range(int(rng.integers(1, 3))):
        category = FRUIT_KINDS[int(rng.integers(len(FRUIT_KINDS)))]
        kind = KINDS[category]
        colour = kind.colours[int(rng.integers(len(kind.colours)))]
        fruits.append(
            {"name": f"{colour} {category} on the plant{'' if k == 0 else f' {k + 1}'}",
             "category": category, "colour": colour, "color": list(rgb(colour, rng)),
             "radius": _mm(rng.uniform(*kind.size))}
        )  # fmt: skip
    spec = {
        "name": "plant",
        "base": [x, y, 0.0],
        "height": _mm(rng.uniform(0.25, 0.36)),
        "n_branches": int(rng.integers(5, 9)),
        "leaves_per_branch": int(rng.integers(3, 6)),
        "fruits": fruits,
        "seed": int(rng.integers(1 << 30)),
    }
    return spec, (x, y)


def generate(seed: int) -> Scene:
    """The procedural scene of `seed` (see the module docstring for the splits): the first
    draw from it that places at least `MIN_OBJECTS` objects."""
    split = split_of(seed)
    for attempt in range(50):
        scene = _draw(seed, split, np.random.default_rng([seed, 0x5CE4E, attempt]))
        if scene is not None:
            return scene
    raise RuntimeError(f"no draw of generator seed {seed} placed {MIN_OBJECTS} objects")


def _draw(seed: int, split: str, rng: np.random.Generator) -> Scene | None:
    """One draw of a scene: supports, a plant, then objects placed where there is room; None
    when fewer than `MIN_OBJECTS` fit."""
    wall_texture, wall_colour = BACKGROUNDS[int(rng.integers(len(BACKGROUNDS)))]
    objects: list[dict[str, Any]] = [
        {"type": "box", "name": "table", "position": [0.45, 0.0, -0.02], "size": [1.5, 1.2, 0.04],
         "material": _material("wood", "brown", rng)},
        {"type": "box", "name": "back_wall", "position": [1.16, 0.0, 0.4], "size": [0.02, 1.2, 0.8],
         "material": _material(wall_texture, wall_colour, rng)},
    ]  # fmt: skip
    supports = _supports(rng)
    objects += [entry for entry, _ in supports]
    placed: list[_Placed] = []
    plant = _plant(rng, supports) if rng.random() < PLANT_SHARE else None
    if plant is not None:
        placed.append(_Placed(*plant[1], PLANT_FOOTPRINT, {}))
    goals: list[dict[str, Any]] = []
    counts: dict[str, int] = {}
    for category, colour in _pick_kinds(rng, int(rng.integers(3, 7))):
        kind = KINDS[category]
        base = f"{colour} {category}"
        counts[base] = counts.get(base, 0) + 1
        name = base if counts[base] == 1 else f"{base} {counts[base]}"
        for _ in range(60):  # a free spot, on a support or on the table
            if supports and rng.random() < 0.5:
                _, (x0, x1, y0, y1, top) = supports[int(rng.integers(len(supports)))]
                x, y, z = _mm(rng.uniform(x0, x1)), _mm(rng.uniform(y0, y1)), top
            else:
                x, y, z = _mm(rng.uniform(*REGION_X)), _mm(rng.uniform(*REGION_Y)), 0.0
            shape, r = _shape(kind, name, colour, x, y, z, rng)
            inside = z == 0.0 or any(
                x0 + r <= x <= x1 - r and y0 + r <= y <= y1 - r
                for _, (x0, x1, y0, y1, top) in supports
                if top == z
            )
            on_table_clear = z > 0.0 or all(
                not (x0 - r - CLEARANCE < x < x1 + r + CLEARANCE
                     and y0 - r - CLEARANCE < y < y1 + r + CLEARANCE)
                for _, (x0, x1, y0, y1, _t) in supports
            )  # fmt: skip
            apart = all(np.hypot(x - p.x, y - p.y) >= r + p.r + CLEARANCE for p in placed)
            if inside and on_table_clear and apart:
                placed.append(_Placed(x, y, r, shape))
                goals.append(
                    {"name": name, "category": category, "colour": colour,
                     "phrases": [f"the {category}"] if counts[base] == 1 else [],
                     "shape": shape}
                )  # fmt: skip
                break
    if rng.random() < 0.35:  # a pillar between the arm and the objects, off the home axis
        y = _mm(rng.choice([-1.0, 1.0]) * rng.uniform(0.08, 0.2))
        objects.append(
            {"type": "cylinder", "name": "pillar", "position": [0.56, y, 0.1], "radius": 0.025,
             "length": 0.2, "material": _material("metal", "grey", rng)}
        )  # fmt: skip
    if len(goals) < MIN_OBJECTS:
        return None
    light = rng.uniform([-0.3, -0.6, 0.8], [0.9, 0.6, 1.2])
    first = goals[0]
    return Scene.model_validate(
        {
            "name": f"gen_{seed}",
            "description": (
                f"Procedural scene {seed} ({split} split): {len(goals)} objects, the "
                f"{first['name']} first; {len(supports)} support(s)"
                f"{'; a plant' if plant is not None else ''}."
            ),
            "home": list(HOME),
            "objects": objects,
            "goals": goals,
            "plant": None if plant is None else plant[0],
            "randomization": {"reseed_plant": False},
            "lighting": {"direction": [round(float(v), 3) for v in light]},
        }
    )


def to_yaml(scene: Scene) -> str:
    """The scene as a scene file (YAML) that `load_scene` reads back to the same scene."""
    return yaml.safe_dump(scene.model_dump(mode="json"), sort_keys=False, default_flow_style=None)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Write a procedural scene file.")
    ap.add_argument("--seed", type=int, required=True, help="0-9999 train, 10000- dev, 20000- test")
    ap.add_argument("--out", type=Path, help="scene file to write (default: stdout)")
    args = ap.parse_args(argv)
    try:
        text = to_yaml(generate(args.seed))
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.out is None:
        sys.stdout.write(text)
    else:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
