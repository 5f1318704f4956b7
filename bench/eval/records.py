"""One JSON line per finished trial in DIR/trials.jsonl; a rerun skips the keys already there
(resume). A trial the harness could not run to its end (the stack died) is not written, so it
is run again; a reach that FAILED is a finished, scored trial."""

from __future__ import annotations

import json
import threading
from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from bench.eval.trials import TrialSpec

Status = Literal["done", "not_run"]


class TrialRecord(BaseModel):
    """A trial's outcome. Scores (sr_*, trans_err_cm, init_delta_cm, contacts) come from the
    simulator's truth; `reached` and `tip_error_cm` are what the robot itself sensed."""

    model_config = ConfigDict(extra="forbid")

    key: str
    scene: str
    method: str
    tau: int
    trial: int
    scene_seed: int
    goal_object: str
    goal_phrase: str
    status: Status = "done"
    note: str = Field("", description="why a cell was not run, or harness remarks")
    arm_id: str | None = None
    job_id: str | None = None
    state: str | None = None
    reason: str = ""
    failed_stage: str | None = Field(None, description="the last stage entered, when FAILED")
    scored: bool = False
    sr_2cm: bool | None = None
    sr_touch: bool | None = None
    trans_err_cm: float | None = None
    init_delta_cm: float | None = None
    rigid_contacts: int | None = None
    soft_contacts: int | None = None
    rigid_contacts_exec: int | None = Field(None, description="of those, during EXECUTING")
    soft_contacts_exec: int | None = None
    self_contacts: int | None = Field(None, description="truth: motions with self-contact")
    self_contacts_exec: int | None = Field(None, description="of those, during EXECUTING")
    rigid_first_waypoint: int | None = Field(
        None, description="the path waypoint after which a rigid link first touched, executing"
    )
    self_pairs: list[str] = Field(
        default_factory=list, description='own link pairs seen touching ("link_3-soft_7")'
    )
    max_soft_links: int | None = Field(None, description="most soft links in contact at once")
    rigid_objects: list[str] = Field(default_factory=list, description="touched by rigid links")
    rigid_parts: list[str] = Field(
        default_factory=list, description='which rigid link touched which object ("link_6:crate")'
    )
    soft_objects: list[str] = Field(default_factory=list)
    visible_pixels: int | None = None
    reached: bool | None = None
    tip_error_cm: float | None = None
    views: int | None = None
    waypoints: int | None = None
    timings_s: dict[str, float] = Field(default_factory=dict, description="from the result")
    stage_s: dict[str, float] = Field(
        default_factory=dict, description="time in each state, from the state events"
    )
    wall_s: float | None = None
    artifacts: list[str] = Field(default_factory=list, description="files saved for the trial")
    started: float | None = None

    @classmethod
    def for_spec(cls, spec: TrialSpec, **fields: Any) -> TrialRecord:
        return cls(key=spec.key, **spec.model_dump(), **fields)


class TrialLog:
    """DIR/trials.jsonl: append-only, one record per line, safe across threads."""

    def __init__(self, out: Path) -> None:
        self.path = Path(out) / "trials.jsonl"
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()

    def load(self) -> list[TrialRecord]:
        """Every record (the last one wins for a key seen twice); a torn last line (an
        interrupted write) is ignored."""
        if not self.path.exists():
            return []
        by_key: dict[str, TrialRecord] = {}
        for line in self.path.read_text().splitlines():
            if not line.strip():
                continue
            try:
                r = TrialRecord.model_validate(json.loads(line))
            except ValueError:
                continue
            by_key[r.key] = r
        return list(by_key.values())

    def done_keys(self) -> set[str]:
        return {r.key for r in self.load()}

    def append(self, record: TrialRecord) -> None:
        with self._lock, self.path.open("a") as f:
            f.write(record.model_dump_json() + "\n")
