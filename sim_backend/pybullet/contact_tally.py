"""Evaluation-only tally of the contacts the arm makes while it moves (simulator truth).

`PyBulletArm.actuate` samples the contact manifold every `SAMPLE_EVERY` physics steps of its
settle loop (and at its last step); reading the manifold PyBullet already computed is cheap.
The tally is cleared by `reset`. Nothing the robot runs reads it: it is for scoring."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hyreach.scoring import ContactTally

SAMPLE_EVERY = 10  # physics steps (10 ms at the default 1 ms step)


@dataclass
class ContactAccumulator:
    """Running counters; `sample` during a motion, `end_motion` after it."""

    motions: int = 0
    samples: int = 0
    rigid_motions: int = 0
    soft_motions: int = 0
    rigid_samples: int = 0
    soft_samples: int = 0
    max_soft_links: int = 0
    rigid_objects: set[str] = field(default_factory=set)
    soft_objects: set[str] = field(default_factory=set)
    _rigid_now: bool = False
    _soft_now: bool = False

    def sample(self, pb: Any, arm_id: int, soft_links: set[int], names: dict[int, str]) -> None:
        """Read the current contacts of body `arm_id`; links in `soft_links` are the soft
        segment (and the tip), every other link is rigid."""
        self.samples += 1
        rigid = soft = False
        links: set[int] = set()
        for c in pb.getContactPoints(bodyA=arm_id):
            other, link, dist = c[2], c[3], c[8]
            if other == arm_id or dist > 0:
                continue
            name = names.get(other, f"body_{other}")
            if link in soft_links:
                soft = True
                links.add(link)
                self.soft_objects.add(name)
            else:
                rigid = True
                self.rigid_objects.add(name)
        self.rigid_samples += rigid
        self.soft_samples += soft
        self.max_soft_links = max(self.max_soft_links, len(links))
        self._rigid_now |= rigid
        self._soft_now |= soft

    def end_motion(self) -> None:
        self.motions += 1
        self.rigid_motions += self._rigid_now
        self.soft_motions += self._soft_now
        self._rigid_now = self._soft_now = False

    def report(self) -> ContactTally:
        return ContactTally(
            motions=self.motions,
            samples=self.samples,
            rigid_motions=self.rigid_motions,
            soft_motions=self.soft_motions,
            rigid_samples=self.rigid_samples,
            soft_samples=self.soft_samples,
            max_soft_links=self.max_soft_links,
            rigid_objects=tuple(sorted(self.rigid_objects)),
            soft_objects=tuple(sorted(self.soft_objects)),
        )
