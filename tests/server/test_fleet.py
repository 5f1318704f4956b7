"""The gateway's calls to workers (`server.fleet.Fleet`) over a real zenoh hub on loopback: a
worker that is live but does not serve the verb is reported as such at once, not as a timeout."""

from __future__ import annotations

import asyncio
import time

import pytest
import zenoh

from server.fleet import Fleet
from workers.runtime.client import WorkerUnavailableError
from workers.runtime.session import ZenohSettings, open_session

from .conftest import stub_workers


def test_a_worker_that_does_not_serve_the_verb_is_not_reported_as_a_timeout(
    hub: tuple[zenoh.Session, ZenohSettings],
) -> None:
    session = open_session(hub[1])
    fleet = Fleet(session)
    reasons: list[str] = []
    try:
        with stub_workers(hub[0], "mute"):  # live tokens, no queryable behind them
            t_end = time.time() + 10
            while "mute" not in fleet.live("planning")["planning"] and time.time() < t_end:
                time.sleep(0.05)
            t0 = time.monotonic()
            with pytest.raises(WorkerUnavailableError):
                asyncio.run(
                    fleet.call(
                        "planning",
                        "plan",
                        b"",
                        30.0,
                        worker_id="mute",
                        on_failover=lambda kind, wid, why: reasons.append(why),
                    )
                )
            spent = time.monotonic() - t0
    finally:
        fleet.close()
        session.close()
    assert spent < 10.0  # not the 30 s timeout
    assert len(reasons) == 1 and "within 30 s" not in reasons[0]
    assert "did not serve 'plan'" in reasons[0] and "mute" in reasons[0]
