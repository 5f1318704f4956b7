"""Faults on a real stack, injected and measured by the fault bench (`bench.fault_bench`, the
same code as `python -m bench.fault_bench`, once each): a `hyreach serve`-like stack (hub,
gateway, one worker of each kind, a PyBullet arm in `open`) whose dead children are restarted
as `hyreach serve` restarts them.

kill -9 of the gateway while the arm is on its path: the arm stops at once (the job's owner
lease drops with the gateway; nothing waits for a new gateway), the restarted gateway closes
the job FAILED "interrupted", the next reach on the arm gets it, and the job store lost
nothing."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from bench.fault_bench import Rig, StoreAudit, rig_up, run_fault

pytestmark = [pytest.mark.slow, pytest.mark.timeout(900)]


@pytest.fixture(scope="module")
def rig(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Rig]:
    with rig_up(tmp_path_factory.mktemp("faults")) as r:
        yield r


def test_kill_9_of_the_gateway_mid_path_halts_the_arm_and_loses_nothing(rig: Rig) -> None:
    audit = StoreAudit(rig.client)
    rec = run_fault(rig, audit, "gateway", 0)
    assert not rec.error, rec
    assert rec.state == "FAILED" and rec.reason == "interrupted", rec
    # the arm stopped by itself, well before a new gateway was up to stop it
    assert rec.halted, rec.halt_note
    assert rec.halt_s is not None and rec.ready_s is not None
    assert rec.halt_s < 1.0 < rec.ready_s, rec
    assert rec.store_ok, rec.store_note
    # the next reach got the arm (not "busy") and went all the way
    assert rec.next_state == "DONE", (rec.next_state, rec.next_reason)
