"""`hyreach worker planning` as a real process on a loopback zenoh hub."""

import json
import signal
import socket
import subprocess
import sys
import time

import numpy as np

from workers.planning.messages import decode_reply, encode_request
from workers.runtime import WorkerClient, open_session
from workers.runtime.session import ZenohSettings, hub_settings


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_planning_worker_process_serves_and_stops(tmp_path):
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    hub = open_session(hub_settings(endpoint))
    exe = sys.prefix + "/bin/hyreach"
    proc = subprocess.Popen(
        [exe, "worker", "planning", "--id", "cli1", "--connect", endpoint],
        stdout=subprocess.PIPE,
        text=True,
    )
    client_session = open_session(ZenohSettings(connect=(endpoint,)))
    try:
        line = json.loads(proc.stdout.readline())
        assert line["token"] == "hyreach/workers/planning/cli1"
        client = WorkerClient(client_session, "planning")
        t0 = time.time()
        while client.live() != ["cli1"] and time.time() - t0 < 10:
            time.sleep(0.1)
        assert client.live() == ["cli1"]
        from hyreach.occupancy import FREE, OccupancyGrid
        from workers.planning.problem import HOME, GoalCandidate

        grid = OccupancyGrid.empty([-0.45, -0.65, -0.04], [1.2, 0.65, 1.0], 0.02, fill=FREE)
        grid.states[:, :, :2] = 2  # the table
        cand = [GoalCandidate(position=(0.7, 0.1, 0.25), approach=(1, 0, 0))]
        plan = decode_reply(client.call("plan", encode_request(grid, HOME, cand), timeout=60))
        assert plan.n_waypoints >= 2
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 0
        t0 = time.time()
        while client.live() and time.time() - t0 < 5:
            time.sleep(0.1)
        assert client.live() == []  # its liveliness token went with it
    finally:
        if proc.poll() is None:
            proc.kill()
        client_session.close()
        hub.close()


def test_arm_worker_process_serves_a_backend(tmp_path):
    from workers.arm.proxy import ZenohArm

    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    hub = open_session(hub_settings(endpoint))
    exe = sys.prefix + "/bin/hyreach"
    cmd = [
        exe,
        "worker",
        "arm",
        "--id",
        "a1",
        "--backend",
        "planar",
        "--scene",
        "open",
        "--connect",
        endpoint,
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)
    session = open_session(ZenohSettings(connect=(endpoint,)))
    try:
        assert json.loads(proc.stdout.readline())["token"] == "hyreach/workers/arm/a1"
        arm = ZenohArm(session, "a1")
        t0 = time.time()
        while arm._client.live() != ["a1"] and time.time() - t0 < 10:
            time.sleep(0.1)
        assert arm.describe().kind == "planar"
        u = arm.joint_state().positions
        rep = arm.actuate(np.r_[u, 0.0, 0.0, 200.0])
        assert rep.clipped[8] and rep.settled
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=10) == 0
        arm.close()
    finally:
        if proc.poll() is None:
            proc.kill()
        session.close()
        hub.close()


def test_live_sees_a_worker_from_a_fresh_client_session():
    """`hyreach live` (the compose health check: a client of the router) finds the worker's
    token although a session just opened often sees none on its first query; a worker that
    is not there is reported within --timeout, exit 1."""
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    hub = open_session(hub_settings(endpoint))
    exe = sys.prefix + "/bin/hyreach"
    proc = subprocess.Popen(
        [exe, "worker", "planning", "--id", "live1", "--connect", endpoint],
        stdout=subprocess.PIPE,
        text=True,
    )
    client = ["--mode", "client", "--connect", endpoint]
    try:
        assert json.loads(proc.stdout.readline())["id"] == "live1"
        for _ in range(3):
            r = subprocess.run(
                [exe, "live", "planning", "live1", *client],
                capture_output=True,
                text=True,
                timeout=60,
            )
            assert r.returncode == 0, r.stdout + r.stderr
            assert json.loads(r.stdout) == {"kind": "planning", "live": ["live1"], "ok": True}
        t0 = time.time()
        r = subprocess.run(
            [exe, "live", "planning", "nobody", "--timeout", "1", *client],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert r.returncode == 1 and json.loads(r.stdout)["live"] == ["live1"]
        assert time.time() - t0 < 30
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
        hub.close()
