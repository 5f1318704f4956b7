"""A goal the gateway refuses at submission (words the query reader does not know, HTTP 422 on
`goal`) is a trial that reached nothing: recorded FAILED and scored as a miss, not dropped as
a harness error (which a rerun would retry and the tables would leave out)."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench.eval.service import refused_goal, run_trial
from bench.eval.trials import trial_plan
from clients.python.client import GatewayError

GOAL_422 = [{"loc": ["body", "goal"], "type": "unknown_words", "msg": "no idea what 'flurb' means"}]


class RefusingGateway:
    """The one call `run_trial` makes first, answered as the gateway answers an unknown word."""

    def reach(self, *args: object, **kwargs: object) -> None:
        raise GatewayError(422, GOAL_422)


class FailingGateway:
    def reach(self, *args: object, **kwargs: object) -> None:
        raise GatewayError(503, "no live planning worker")


def test_only_a_422_on_the_goal_is_a_refused_goal() -> None:
    assert refused_goal(GatewayError(422, GOAL_422))
    assert not refused_goal(GatewayError(422, [{"loc": ["body", "options", "tau"], "msg": "x"}]))
    assert not refused_goal(GatewayError(503, "no live planning worker"))


def test_a_refused_goal_is_a_scored_miss(tmp_path: Path) -> None:
    spec = trial_plan(["open"], ["ours"], 1, 0)[0]
    rec = run_trial(RefusingGateway(), spec, "arm0", {}, tmp_path)
    assert rec.state == "FAILED" and rec.scored and rec.sr_2cm is False and rec.sr_touch is False
    assert "flurb" in rec.reason and rec.status == "done"
    with pytest.raises(GatewayError):  # any other refusal stays a harness error
        run_trial(FailingGateway(), spec, "arm0", {}, tmp_path)
