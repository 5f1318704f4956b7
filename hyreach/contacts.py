"""Contact summaries for scoring (from a simulator's truth)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ContactReport:
    """Contacts at one instant: `rigid` and `soft` list the scene objects touched by rigid links
    and by soft-segment links (with the number of soft links in contact in `soft_links`);
    `tip_goals` lists the goal objects the tip link touches; `self_pairs` the pairs of the
    arm's own links in self-contact ("link_3-soft_7"; where the simulator checks it)."""

    rigid: tuple[str, ...] = ()
    soft: tuple[str, ...] = ()
    soft_links: int = 0
    tip_goals: tuple[str, ...] = ()
    self_pairs: tuple[str, ...] = ()

    @property
    def rigid_in_contact(self) -> bool:
        return bool(self.rigid)
