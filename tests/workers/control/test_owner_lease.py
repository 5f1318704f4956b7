"""The control worker aborts an execution the moment its owner's liveliness token drops: real
zenoh sessions on loopback, a real PyBullet arm node, the learned controller."""

from __future__ import annotations

import socket
import threading
import time

import numpy as np
import zenoh

from hyreach.wire import pack, unpack
from sim_backend.pybullet.backend import PyBulletArm
from workers.arm.messages import unpack_state
from workers.arm.node import serve_arm, state_key
from workers.control.worker import serve
from workers.runtime import RemoteError, WorkerClient, open_session
from workers.runtime.lease import owner_key
from workers.runtime.session import ZenohSettings, hub_settings

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])
HALT_S = 0.5


def test_the_execution_aborts_when_its_owner_goes_away() -> None:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    hub = open_session(hub_settings(endpoint))
    settings = ZenohSettings(connect=(endpoint,))
    arm_s, ctl_s, cli_s, owner_s = (open_session(settings) for _ in range(4))
    sim = PyBulletArm()
    sim.reset("open", 0)
    u = HOME.copy()
    u[1] += 0.12
    u[7] = 40.0
    goal = sim.actuate(u).pose.T_world_tip
    sim.actuate(HOME)
    far = np.repeat(goal[None], 40, axis=0)  # a long path: many control steps
    far[::2, 2, 3] += 0.05
    arm_node = serve_arm(arm_s, "arm0", sim)
    ctl_node = serve(ctl_s, "c1")
    key = owner_key("gw1", "job1")
    token = owner_s.liveliness().declare_token(key)
    motions: list[tuple[float, str]] = []  # (time, event) of the arm's motion publications

    def on_state(sample: zenoh.Sample) -> None:
        event = unpack_state(sample.payload.to_bytes())[0]
        if event != "idle":
            motions.append((time.monotonic(), event))

    sub = cli_s.declare_subscriber(state_key("arm0"), on_state)
    client = WorkerClient(cli_s, "control")
    out: dict[str, object] = {}
    try:
        t0 = time.time()
        while client.live() != ["c1"] and time.time() - t0 < 10:
            time.sleep(0.05)

        def run() -> None:
            body = {"arm_id": "arm0", "owner": key}
            try:
                out["reply"] = client.call(
                    "execute", pack("execute", body, {"waypoints": far}), 300
                )
            except RemoteError as exc:
                out["error"] = exc
            out["at"] = time.monotonic()

        th = threading.Thread(target=run)
        th.start()
        t0 = time.time()
        while len(motions) < 3 and time.time() - t0 < 60:  # the path is under way
            time.sleep(0.01)
        assert len(motions) >= 3 and th.is_alive(), out
        t_lost = time.monotonic()
        owner_s.close()  # the gateway dies: its owner token drops
        del token
        th.join(10)
        assert not th.is_alive(), "the execution went on after its owner went away"
        aborted = float(out["at"]) - t_lost  # type: ignore[arg-type]
        if "reply" in out:
            kind, body, _ = unpack(out["reply"])  # type: ignore[arg-type]
            assert kind == "execution_result" and body["stopped"] and "went away" in body["aborted"]
            assert len(body["waypoints"]) < len(far)
        else:
            assert "went away" in str(out["error"])
        time.sleep(1.0)  # anything still sent would show up now
        last = max(t for t, _ in motions) - t_lost
        print(
            f"execution aborted {aborted * 1000:.0f} ms, last arm motion ended "
            f"{last * 1000:.0f} ms after the owner's session closed"
        )
        assert aborted < HALT_S, f"the execution ended {aborted:.3f} s after the owner went away"
        assert last < HALT_S, f"the arm moved until {last:.3f} s after the owner went away"
        # the worker is free again: an unsupervised execution (no owner) runs as before
        reply = client.call(
            "execute", pack("execute", {"arm_id": "arm0"}, {"waypoints": goal[None]}), 120
        )
        assert unpack(reply)[0] == "execution_result"
    finally:
        sub.undeclare()
        client.close()
        ctl_node.close()
        arm_node.close()
        sim.close()
        for session in (cli_s, ctl_s, arm_s, hub):
            session.close()
