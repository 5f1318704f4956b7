"""The seeded trial plan: for each (scene, trial) a scene seed and a goal phrase, shared by
every method so the methods meet the same scene instances and the same words."""

from __future__ import annotations

import hashlib

import numpy as np
from pydantic import BaseModel, ConfigDict

from hyreach.scene.schema import GoalObject
from sim_backend.scenes import SceneCatalog, instantiate

BUILTINS = SceneCatalog()  # the built-in scenes only

METHODS = ("ours", "no-shape", "rigid-only", "img2act")
DEFAULT_TAU = 6  # ReachOptions' default


class TrialSpec(BaseModel):
    """One trial to run: `key` names it uniquely (scene/method/tau/trial)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    scene: str
    method: str
    tau: int
    trial: int
    scene_seed: int
    goal_object: str
    goal_phrase: str

    @property
    def key(self) -> str:
        return f"{self.scene}/{self.method}/tau{self.tau}/{self.trial}"


def scene_seed(seed: int, scene: str, trial: int) -> int:
    """A scene instance seed in [0, 2**31) from the run seed, the scene and the trial."""
    h = hashlib.sha256(f"hyreach-eval/{seed}/{scene}/{trial}".encode()).digest()
    return int.from_bytes(h[:4], "little") & 0x7FFFFFFF


def phrasings(goal: GoalObject) -> list[str]:
    """The ways an operator may name `goal`: its name, colour + category, and the scene file's
    extra phrases (each unambiguous within its scene by the scene's own design)."""
    out = [f"the {goal.name}", goal.name]
    coloured = goal.category if goal.colour == goal.category else f"{goal.colour} {goal.category}"
    out += [f"the {coloured}", *goal.phrases]
    seen: list[str] = []
    for p in out:
        if p not in seen:
            seen.append(p)
    return seen


def draw_goal(scene: str, seed: int, scenes: SceneCatalog = BUILTINS) -> tuple[str, str]:
    """(goal object name, phrase) for instance `seed` of the scene `scenes` names, drawn
    uniformly (seeded)."""
    inst = instantiate(scenes.load(scene), seed)
    rng = np.random.default_rng(seed)
    goal = inst.goals[int(rng.integers(len(inst.goals)))]
    options = phrasings(goal)
    return goal.name, options[int(rng.integers(len(options)))]


def trial_plan(
    scenes: list[str],
    methods: list[str],
    trials: int,
    seed: int,
    taus: list[int] | None = None,
    scene_seeds: list[int] | None = None,
    scenes_from: SceneCatalog = BUILTINS,
) -> list[TrialSpec]:
    """Every trial, trial-major (trial 0 of every scene and method first, so a run cut short
    leaves balanced cells): each method at the default tau, then `ours` at each of `taus`
    (Table IV) not already covered. With `scene_seeds` (e.g. a development range), trial t
    of every scene uses scene seed `scene_seeds[t]` (and `trials` is their number) instead of
    one hashed from the run seed. `scenes_from` resolves the scene names (their goals and
    phrases)."""
    if scene_seeds:
        trials = len(scene_seeds)
    for m in methods:
        if m not in METHODS:
            raise ValueError(f"unknown method {m!r}; expected one of {', '.join(METHODS)}")
    runs = [(m, DEFAULT_TAU) for m in methods]
    runs += [("ours", t) for t in taus or [] if ("ours", t) not in runs]
    out = []
    for trial in range(trials):
        for scene in scenes:
            s = scene_seeds[trial] if scene_seeds else scene_seed(seed, scene, trial)
            name, phrase = draw_goal(scene, s, scenes_from)
            for method, tau in runs:
                spec = TrialSpec(
                    scene=scene,
                    method=method,
                    tau=tau,
                    trial=trial,
                    scene_seed=s,
                    goal_object=name,
                    goal_phrase=phrase,
                )
                out.append(spec)
    return out
