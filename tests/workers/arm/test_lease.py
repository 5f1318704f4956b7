"""Owner leases on the arm node, over real zenoh sessions on loopback with a real planar arm: the
node halts the moment its holder's liveliness token drops, and refuses motion from anyone but
the holder while one is set."""

from __future__ import annotations

import contextlib
import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
import zenoh

from hyreach.errors import BackendError
from hyreach.state import ActuationReport
from sim_backend.factory import make_backend
from sim_backend.protocol import ArmBackend
from workers.arm.node import serve_arm
from workers.arm.proxy import ZenohArm
from workers.runtime import open_session
from workers.runtime.lease import owner_key
from workers.runtime.session import ZenohSettings

HALT_S = 0.5  # the owner's token drops: the arm must have stopped within this


def _far(backend: ArmBackend) -> np.ndarray:
    info = backend.describe()
    u = info.lower + 0.8 * (info.upper - info.lower)
    u[6:] = [60.0, 0.0, 0.0]
    return u


def _wait_live(arm: ZenohArm) -> None:
    t0 = time.time()
    while time.time() - t0 < 10:
        try:
            arm.describe()
            return
        except Exception:
            time.sleep(0.05)
    raise AssertionError(f"arm {arm.arm_id} never answered")


def _wait_token(session: zenoh.Session, key: str) -> None:
    t0 = time.time()
    while time.time() - t0 < 5:
        if any(r.ok is not None for r in session.liveliness().get(key, timeout=1.0)):
            return
        time.sleep(0.02)
    raise AssertionError(f"token {key} never seen")


@contextlib.contextmanager
def _planar_node(
    settings: ZenohSettings, arm_id: str
) -> Iterator[tuple[zenoh.Session, zenoh.Session, ArmBackend, Any, zenoh.Session]]:
    """Arm node `arm_id` serving a planar arm reset into `open`, on its own session, and two
    more sessions: (owners' session, client session, backend, served node, node session);
    all closed afterwards (the owners' tokens with their session)."""
    node_s, owner_s, cli_s = (open_session(settings) for _ in range(3))
    backend = make_backend("planar")
    backend.reset("open", 0)
    served = serve_arm(node_s, arm_id, backend)
    try:
        yield owner_s, cli_s, backend, served, node_s
    finally:
        served.close()
        backend.close()
        for s in (cli_s, owner_s, node_s):
            s.close()


@pytest.fixture()
def node(hub: tuple[zenoh.Session, ZenohSettings]) -> Iterator[tuple[ArmBackend, ZenohSettings]]:
    """Arm node `a1` on a planar arm whose motions never settle (they run until stopped, as a
    long path would), on its own session; (backend, settings for more sessions)."""
    _, settings = hub
    session = open_session(settings)
    backend = make_backend("planar")
    backend.reset("open", 0)  # settles as usual; from now on a motion runs until stopped
    never = {"max_steps": 10**8, "settle_steps": 10**8}
    backend.config = backend.config.model_copy(update=never)  # type: ignore[attr-defined]
    served = serve_arm(session, "a1", backend)
    try:
        yield backend, settings
    finally:
        served.close()
        backend.close()
        session.close()


def test_the_arm_halts_when_its_holder_goes_away(node) -> None:
    backend, settings = node
    owner_s, cli_s = open_session(settings), open_session(settings)
    key = owner_key("gw1", "job1")
    token = owner_s.liveliness().declare_token(key)  # (kept: a dropped token is undeclared)
    arm = ZenohArm(cli_s, "a1", owner=key)
    try:
        _wait_live(arm)
        _wait_token(cli_s, key)
        assert arm.acquire() == key
        out: dict[str, ActuationReport | float] = {}

        def move() -> None:
            out["report"] = arm.actuate(_far(backend))
            out["ended"] = time.monotonic()

        mover = threading.Thread(target=move)
        mover.start()
        mover.join(1.0)
        assert mover.is_alive(), "the motion should still be running (it never settles)"
        t_lost = time.monotonic()
        owner_s.close()  # the owner dies: its liveliness token drops
        del token
        mover.join(5.0)
        assert not mover.is_alive(), "the arm kept moving after its holder went away"
        halt = float(out["ended"]) - t_lost  # type: ignore[arg-type]
        report = out["report"]
        assert isinstance(report, ActuationReport) and report.stopped
        print(f"arm halted {halt * 1000:.0f} ms after the owner's session closed")
        assert halt < HALT_S, f"halted {halt:.3f} s after the owner went away"
        # the gone owner may not move it again; with the holder dropped anyone else may
        with pytest.raises(BackendError, match="went away"):
            arm.actuate(_far(backend))
        other = ZenohArm(cli_s, "a1")
        threading.Timer(0.3, other.stop).start()
        assert other.actuate(_far(backend)).stopped  # accepted (then stopped by the timer)
        other.close()
    finally:
        arm.close()
        cli_s.close()


def test_motion_from_a_non_holder_is_refused_until_release(
    hub: tuple[zenoh.Session, ZenohSettings],
) -> None:
    with _planar_node(hub[1], "a2") as (owner_s, cli_s, backend, _, _):
        key, rival = owner_key("gw1", "job2"), owner_key("gw2", "job3")
        tokens = [owner_s.liveliness().declare_token(k) for k in (key, rival)]
        holder = ZenohArm(cli_s, "a2", owner=key)
        anyone = ZenohArm(cli_s, "a2")  # a command-line tool: no lease
        other = ZenohArm(cli_s, "a2", owner=rival)
        u = _far(backend)
        try:
            _wait_live(anyone)
            _wait_token(cli_s, key)
            _wait_token(cli_s, rival)
            anyone.actuate(u)  # no holder: accepted as ever
            holder.acquire()
            for proxy in (anyone, other):
                with pytest.raises(BackendError, match="arm a2 is held by") as err:
                    proxy.actuate(u)
                assert key in str(err.value)
                with pytest.raises(BackendError, match="arm a2 is held by"):
                    proxy.reset("open", 0)
            with pytest.raises(BackendError, match="held by"):
                other.acquire()  # a live holder is not displaced
            anyone.stop()  # stop is served to anyone
            assert anyone.read_pose().T_world_tip.shape == (4, 4)  # so are the readings
            assert holder.actuate(u).steps > 0  # the holder moves it
            assert holder.release(wait_s=2.0)
            anyone.actuate(u)  # released: accepted again
            other.actuate(u)
            with pytest.raises(BackendError, match="released"):
                holder.actuate(u)  # a released lease moves nothing
        finally:
            for p in (holder, anyone, other):
                p.close()
            del tokens


def test_a_holder_whose_token_drop_was_missed_is_replaced_at_the_next_acquire(
    hub: tuple[zenoh.Session, ZenohSettings],
) -> None:
    """The node's watch misses the holder's DELETE (its subscriber gone, as the DELETE is lost
    in about one gateway kill in ten): the next owner's acquire finds by liveliness query that
    the old token is down and takes the arm; a live holder is still not displaced."""
    with _planar_node(hub[1], "a3") as (owner_s, cli_s, backend, served, node_s):
        service = served._service
        old, new, rival = owner_key("gw1", "job4"), owner_key("gw2", "job5"), owner_key("gw3", "j6")
        old_token = owner_s.liveliness().declare_token(old)
        tokens = [owner_s.liveliness().declare_token(k) for k in (new, rival)]
        first = ZenohArm(cli_s, "a3", owner=old)
        second = ZenohArm(cli_s, "a3", owner=new)
        third = ZenohArm(cli_s, "a3", owner=rival)
        try:
            _wait_live(first)
            for k in (old, new, rival):
                _wait_token(cli_s, k)
            first.acquire()
            # the DELETE will not reach the watch: its subscriber now hears another key only
            service._watch._sub.undeclare()
            deaf = node_s.liveliness().declare_subscriber(owner_key("none", "none"), lambda _: None)
            service._watch._sub = deaf
            old_token.undeclare()
            time.sleep(0.3)
            assert service.holder == old and not service._watch.lost  # the miss, as in the bug
            assert second.acquire() == new  # the stale holder found down and replaced
            assert service.holder == new
            with pytest.raises(BackendError, match="went away"):
                first.actuate(_far(backend))  # the replaced owner moves nothing
            with pytest.raises(BackendError, match="held by"):
                third.acquire()  # a live holder is still not displaced
        finally:
            for p in (first, second, third):
                p.close()
            del tokens
