"""Rendered tip-camera views of goal objects in the built-in scenes, with the simulator's
segmentation as the label: training data for the region classifier and the views the detection
tests and benchmark score on (perception itself never sees a segmentation). Cameras are placed
around each object, 20-35 cm away, wherever it is clearly visible.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from hyreach import DEFAULT_ARM
from hyreach.scene.schema import Scene
from hyreach.se3 import Array
from hyreach.state import CameraView
from sim_backend.pybullet.backend import PyBulletArm
from sim_backend.scenes import instantiate, load_scene

SCENES = ("open", "obstacle", "clutter", "holes")


@dataclass(frozen=True)
class LabelledView:
    """A view, the goal objects in it with their pixel masks (H, W) bool, and every goal's
    category by name."""

    scene: str
    view: CameraView
    objects: dict[str, np.ndarray]
    categories: dict[str, str]


def look_at(eye: Array, target: Array, roll: float = 0.0) -> Array:
    """Camera pose (4, 4), OpenCV axes, at `eye` looking at `target`, image up ~ world up
    turned by `roll` rad about the optical axis."""
    z = target - eye
    z = z / np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x = x / (np.linalg.norm(x) or 1.0)
    y = np.cross(z, x)
    c, s = np.cos(roll), np.sin(roll)
    x, y = c * x + s * y, -s * x + c * y
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], axis=1)
    T[:3, 3] = eye
    return T


def scene_views(
    scene: str | Scene, seed: int = 0, per_object: int = 2, min_pixels: int = 150
) -> Iterator[LabelledView]:
    """Up to `per_object` views per goal object in which it covers at least `min_pixels`
    pixels, with every goal object's mask in each view (`scene`: a built-in name, a file, or
    a scene, e.g. a generated one; the views are labelled with its name)."""
    loaded = load_scene(scene)
    label = scene if isinstance(scene, str) else loaded.name
    inst = instantiate(loaded, seed)
    rng = np.random.default_rng(seed)
    with PyBulletArm() as arm:
        arm.reset(inst.scene, seed)
        truth = arm.truth
        assert truth is not None
        names = truth.body_names()
        goal_names = set(inst.goal_names)
        for goal in inst.goals:
            centre = np.asarray(goal.shape.position, dtype=float)
            found = 0
            for _ in range(60):
                az = rng.uniform(np.pi - 1.2, np.pi + 1.2)  # from the robot's side
                el = rng.uniform(0.15, 1.1)
                r = rng.uniform(0.2, 0.35)
                eye = centre + r * np.array(
                    [np.cos(az) * np.cos(el), np.sin(az) * np.cos(el), np.sin(el)]
                )
                T = look_at(eye, centre, rng.uniform(-0.5, 0.5))
                frame = truth.render(T)
                seg = np.asarray(frame.segmentation)
                masks = {
                    names[int(b)]: seg == b
                    for b in np.unique(seg)
                    if int(b) in names and names[int(b)] in goal_names
                }
                categories = {g.name: g.category for g in inst.goals}
                if masks.get(goal.name, np.zeros(1)).sum() < min_pixels:
                    continue
                view = CameraView(frame.rgb, T, DEFAULT_ARM.camera.K, 0.0)
                yield LabelledView(label, view, masks, categories)
                found += 1
                if found == per_object:
                    break


def phrasings(inst_goals: list[tuple[str, str, str, tuple[str, ...]]]) -> list[tuple[str, str]]:
    """(phrase, goal name) for each goal (name, category, colour, phrases): its name, its
    phrases from the scene file and two built here ("the COLOUR one" is left out: it is
    ambiguous by design)."""
    out = []
    for name, category, colour, phrases in inst_goals:
        out.append((f"the {name}", name))
        out.extend((p, name) for p in phrases)
        out.append((f"reach the {colour} {category} please", name))
    return out
