"""Evaluation-only tally of the contacts the arm makes while it moves (simulator truth).

`PyBulletArm.actuate` samples the contact manifold every `SAMPLE_EVERY` physics steps of its
settle loop (and at its last step); reading the manifold PyBullet already computed is cheap.
The tally is cleared by `reset`. Nothing the robot runs reads it: it is for scoring.

Self-contact is sampled at the same instants. The arm is loaded without
`URDF_USE_SELF_COLLISION` (its links pass through each other, as the soft chain's overlapping
links must), so the manifold never holds arm-arm pairs; `SelfPairs` asks PyBullet's closest
points (distance <= 0) for each counted pair of the arm's own links instead, after an AABB
overlap test that leaves only the pairs near each other. Its docstring says which pairs count."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hyreach.scoring import ContactTally

SAMPLE_EVERY = 10  # physics steps (10 ms at the default 1 ms step)
JOINT_FIXED = 4  # pybullet.JOINT_FIXED


@dataclass(frozen=True)
class SelfPairs:
    """The pairs of the arm's own links whose contact is a self-collision, by PyBullet link
    index (`a[k]`, `b[k]`; named `names[k]`, "link_a-link_b").

    Links joined by fixed joints move as one part (wrist 3, the flange and the mount; in the
    Rigid Only arm also its straight segment link). Among the links that carry collision
    geometry, a pair counts unless:

    - both are in one part: nothing moves them relative to each other;
    - their parts are joined by one joint (parent and child): they share the joint and touch
      around it by construction;
    - both are soft links: the chain's links overlap their neighbours by construction, and the
      segment, bending in one plane by at most about 3.2 rad, cannot come back onto itself
      (the planner's "soft-soft" rule);
    - one is a soft link and the other is in the part that carries the segment (wrist 3 and
      the mount): the first links overlap the mount's end by construction, and the planner
      finds the rest of the segment always clear of that part ("home" and "apart").

    For the UR5e-class arm: the 14 pairs of the base column, upper arm, forearm, wrist 1,
    wrist 2 and the wrist 3 part that are not neighbours, and each soft link against the base
    column, upper arm, forearm, wrist 1 and wrist 2."""

    a: tuple[int, ...]
    b: tuple[int, ...]
    names: tuple[str, ...]
    links: tuple[int, ...]  # the links in some pair, for their AABBs

    @classmethod
    def of_arm(cls, pb: Any, arm_id: int, soft_links: set[int], names: dict[int, str]) -> SelfPairs:
        """The counted pairs of body `arm_id`, whose links `soft_links` are the soft segment;
        `names`: link index -> name."""
        parent: dict[int, int] = {}
        fixed: dict[int, bool] = {}
        for j in range(pb.getNumJoints(arm_id)):
            info = pb.getJointInfo(arm_id, j)
            parent[j], fixed[j] = int(info[16]), info[2] == JOINT_FIXED

        def part(link: int) -> int:  # the link heading its part (reached through fixed joints)
            while link != -1 and fixed[link]:
                link = parent[link]
            return link

        def adjacent(p: int, q: int) -> bool:
            return (p != -1 and part(parent[p]) == q) or (q != -1 and part(parent[q]) == p)

        roots = [s for s in soft_links if parent[s] not in soft_links]
        carrier = part(parent[min(roots)]) if roots else None
        solid = [k for k in [-1, *parent] if pb.getCollisionShapeData(arm_id, k)]
        pairs: list[tuple[int, int]] = []
        for i, p in enumerate(solid):
            for q in solid[i + 1 :]:
                pp, pq = part(p), part(q)
                soft_p, soft_q = p in soft_links, q in soft_links
                if pp == pq or adjacent(pp, pq) or (soft_p and soft_q):
                    continue
                if (soft_p and pq == carrier) or (soft_q and pp == carrier):
                    continue
                pairs.append((p, q))
        return cls(
            a=tuple(p for p, _ in pairs),
            b=tuple(q for _, q in pairs),
            names=tuple(f"{names.get(p, p)}-{names.get(q, q)}" for p, q in pairs),
            links=tuple(sorted({k for pair in pairs for k in pair})),
        )

    def touching(self, pb: Any, arm_id: int) -> list[int]:
        """The pairs (indices k) in contact now: PyBullet closest points at distance <= 0,
        asked only for the pairs whose AABBs overlap (each AABB holds its link's shape)."""
        if not self.a:
            return []
        # plain Python, not numpy: numpy's fancy indexing lets go of the GIL for an instant,
        # and at every sample that starved a thread calling stop() for up to 0.2 s
        box = {k: pb.getAABB(arm_id, k) for k in self.links}
        return [
            k
            for k, (p, q) in enumerate(zip(self.a, self.b, strict=True))
            if all(box[p][0][i] <= box[q][1][i] and box[q][0][i] <= box[p][1][i] for i in range(3))
            and any(
                c[8] <= 0
                for c in pb.getClosestPoints(
                    bodyA=arm_id, bodyB=arm_id, distance=0.0, linkIndexA=p, linkIndexB=q
                )
            )
        ]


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
    rigid_parts: set[str] = field(default_factory=set)
    soft_objects: set[str] = field(default_factory=set)
    self_motions: int = 0
    self_samples: int = 0
    self_pairs: set[str] = field(default_factory=set)
    _rigid_now: bool = False
    _soft_now: bool = False
    _self_now: bool = False

    def sample(
        self,
        pb: Any,
        arm_id: int,
        soft_links: set[int],
        names: dict[int, str],
        link_names: dict[int, str] | None = None,
    ) -> None:
        """Read the current contacts of body `arm_id`; links in `soft_links` are the soft
        segment (and the tip), every other link is rigid (named by `link_names`, by link
        index, in `rigid_parts`)."""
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
                part = (link_names or {}).get(link, f"#{link}")
                self.rigid_parts.add(f"{part}:{name}")
        self.rigid_samples += rigid
        self.soft_samples += soft
        self.max_soft_links = max(self.max_soft_links, len(links))
        self._rigid_now |= rigid
        self._soft_now |= soft

    def sample_self(self, pb: Any, arm_id: int, pairs: SelfPairs) -> None:
        """Read the arm's self-contacts now (call at the same instants as `sample`)."""
        hit = pairs.touching(pb, arm_id)
        self.self_samples += bool(hit)
        self.self_pairs.update(pairs.names[k] for k in hit)
        self._self_now |= bool(hit)

    def end_motion(self) -> None:
        self.motions += 1
        self.rigid_motions += self._rigid_now
        self.soft_motions += self._soft_now
        self.self_motions += self._self_now
        self._rigid_now = self._soft_now = self._self_now = False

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
            rigid_parts=tuple(sorted(self.rigid_parts)),
            soft_objects=tuple(sorted(self.soft_objects)),
            self_motions=self.self_motions,
            self_samples=self.self_samples,
            self_pairs=tuple(sorted(self.self_pairs)),
        )
