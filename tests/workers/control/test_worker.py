"""The control worker executes and stops over a real zenoh session on loopback, driving an arm
node through its ZenohArm proxy."""

import socket
import threading
import time

import numpy as np
import pytest

from hyreach.wire import pack, unpack
from sim_backend.pybullet.backend import PyBulletArm
from workers.arm.node import serve_arm
from workers.control.worker import serve
from workers.runtime import RemoteError, WorkerClient, open_session
from workers.runtime.session import ZenohSettings, hub_settings

HOME = np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def network():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    hub = open_session(hub_settings(endpoint))
    settings = ZenohSettings(connect=(endpoint,))
    arm_s, ctl_s, cli_s = (open_session(settings) for _ in range(3))
    sim = PyBulletArm()
    sim.reset("open", 0)
    # a goal the arm can reach: the sensed tip pose after a small move, then back home
    u = HOME.copy()
    u[1] += 0.12
    u[7] = 40.0
    goal = sim.actuate(u).pose.T_world_tip
    sim.actuate(HOME)
    arm_node = serve_arm(arm_s, "arm0", sim)
    ctl_node = serve(ctl_s, "c1")
    client = WorkerClient(cli_s, "control")
    t0 = time.time()
    while client.live() != ["c1"] and time.time() - t0 < 10:
        time.sleep(0.05)
    yield client, cli_s, sim, goal
    ctl_node.close()
    arm_node.close()
    sim.close()
    for s in (cli_s, ctl_s, arm_s, hub):
        s.close()


def test_executes_a_waypoint_and_publishes_progress(network):
    client, session, sim, goal = network
    got = []
    sub = session.declare_subscriber(
        "hyreach/control/c1/progress", lambda s: got.append(unpack(s.payload.to_bytes())[1])
    )
    try:
        reply = client.call(
            "execute", pack("execute", {"arm_id": "arm0"}, {"waypoints": goal[None]}), timeout=120
        )
        kind, body, _ = unpack(reply)
        assert kind == "execution_result"
        assert body["reached"] and not body["stopped"]
        assert body["waypoints"][0]["position_error_m"] < 0.01  # sensed, within tolerance
        truth = sim.truth.true_tip_pose()[:3, 3]
        assert np.linalg.norm(truth - goal[:3, 3]) < 0.015  # and the real tip is there
        time.sleep(0.3)
        assert got and got[0]["arm_id"] == "arm0" and got[0]["index"] == 0
    finally:
        sub.undeclare()
        sim.actuate(HOME)


def test_stop_halts_an_execution(network):
    client, _, sim, goal = network
    far = np.repeat(goal[None], 30, axis=0)  # many waypoints: plenty of control steps to stop
    far[::2, 2, 3] += 0.05
    out = {}

    def run():
        out["reply"] = client.call(
            "execute", pack("execute", {"arm_id": "arm0"}, {"waypoints": far}), timeout=300
        )

    th = threading.Thread(target=run)
    th.start()
    time.sleep(2.0)
    stopped = unpack(client.call("stop", pack("stop", {"arm_id": "arm0"}), timeout=10))[1]
    th.join(timeout=60)
    assert stopped["was_running"]
    body = unpack(out["reply"])[1]
    assert body["stopped"] and len(body["waypoints"]) < 30
    sim.actuate(HOME)


def test_bad_requests_are_refused(network):
    client, *_ = network
    with pytest.raises(RemoteError) as err:
        client.call(
            "execute",
            pack("execute", {"arm_id": "arm0"}, {"waypoints": np.zeros((2, 3, 3))}),
            timeout=10,
        )
    assert err.value.code == "bad_request"
    with pytest.raises(RemoteError):
        client.call(
            "execute",
            pack("execute", {"arm_id": "no/such"}, {"waypoints": np.eye(4)[None]}),
            timeout=10,
        )
    with pytest.raises(RemoteError, match="actuations") as err:
        client.call(
            "execute",
            pack(
                "execute",
                {"arm_id": "arm0"},
                {"waypoints": np.eye(4)[None].repeat(2, axis=0), "actuations": np.zeros((3, 9))},
            ),
            timeout=10,
        )
    assert err.value.code == "bad_request"
