"""End to end across processes: the emulated rig in one process, `hyreach worker arm
--backend hardware --config FILE` in another, driven through a ZenohArm proxy."""

import json
import signal
import socket
import subprocess
import sys
import time

import numpy as np

from workers.arm.proxy import ZenohArm
from workers.runtime.session import ZenohSettings, hub_settings, open_session


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_the_arm_worker_serves_the_emulated_rig(tmp_path):
    config = tmp_path / "rig.yaml"
    rig = subprocess.Popen(
        [sys.executable, "-m", "sim_backend.hardware.emulators", "--write-config", str(config),
         "--joint-speed", "3.0"],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    hub = open_session(hub_settings(endpoint))
    worker = None
    session = open_session(ZenohSettings(connect=(endpoint,)))
    try:
        assert json.loads(rig.stdout.readline())["config"] == str(config)
        worker = subprocess.Popen(
            [sys.prefix + "/bin/hyreach", "worker", "arm", "--id", "hw1", "--backend",
             "hardware", "--config", str(config), "--connect", endpoint],
            stdout=subprocess.PIPE, text=True,
        )  # fmt: skip
        assert json.loads(worker.stdout.readline())["token"] == "hyreach/workers/arm/hw1"
        arm = ZenohArm(session, "hw1")
        t0 = time.time()
        while arm._client.live() != ["hw1"] and time.time() - t0 < 10:
            time.sleep(0.1)
        assert arm.describe().kind == "hardware"
        q = arm.joint_state().positions
        rep = arm.actuate(np.r_[q[0] + 0.1, q[1:], 20.0, 0.0, 500.0])
        assert rep.settled and rep.clipped[8] and not rep.clipped[:8].any()
        assert abs(arm.joint_state().positions[0] - (q[0] + 0.1)) < 0.01
        arm.close()
        worker.send_signal(signal.SIGTERM)
        assert worker.wait(timeout=10) == 0
    finally:
        for proc in (worker, rig):
            if proc is not None and proc.poll() is None:
                proc.send_signal(signal.SIGTERM)
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
        session.close()
        hub.close()
