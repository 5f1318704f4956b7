"""The RTDE codec, the UR driver's connect checks, and the emulator against the independent
`ur_rtde` library's RTDEReceiveInterface (a third-party RTDE client)."""

import json
import socket
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from hyreach.arm_description import ArmDescription
from sim_backend.hardware import DeviceFrameError, HardwareError
from sim_backend.hardware.emulators import RigPlant, URControllerEmulator
from sim_backend.hardware.rtde_wire import Recipe
from sim_backend.hardware.settings import URRTDESettings
from sim_backend.hardware.ur_rtde import URRTDEDriver

Q0 = np.array([0.1, -1.0, 1.0, -1.5, -1.5, 0.2])


def test_recipe_round_trip_and_length_check():
    r = Recipe(3, ("timestamp", "actual_q", "robot_mode"), ("DOUBLE", "VECTOR6D", "INT32"))
    payload = r.pack_values([1.5, tuple(Q0), 7])
    assert len(payload) == 1 + 8 + 48 + 4
    v = r.unpack_values(payload)
    assert v["timestamp"] == 1.5 and v["actual_q"] == tuple(Q0) and v["robot_mode"] == 7
    with pytest.raises(DeviceFrameError, match="recipe needs"):
        r.unpack_values(payload[:-1])
    with pytest.raises(DeviceFrameError, match="recipe 9"):
        r.unpack_values(b"\x09" + payload[1:])


@pytest.fixture
def ur():
    plant = RigPlant(ArmDescription(), Q0, np.eye(4), np.eye(4))
    emu = URControllerEmulator(plant)
    yield emu
    emu.close()


def test_driver_refuses_a_robot_it_cannot_drive(ur):
    ur.program_running = False
    driver = URRTDEDriver(URRTDESettings(host=ur.host, port=ur.port))
    with pytest.raises(HardwareError, match="URScript program is not playing"):
        driver.connect()
    ur.program_running, ur.safety_mode = True, 3
    with pytest.raises(HardwareError, match="protective stop"):
        URRTDEDriver(URRTDESettings(host=ur.host, port=ur.port)).connect()


def test_driver_moves_and_stops_through_registers(ur):
    d = URRTDEDriver(URRTDESettings(host=ur.host, port=ur.port))
    d.connect()
    try:
        d.move_joints(Q0 + 0.05, speed=1.0, accel=2.0)
        assert ur.commands[-1][1] == 1
        np.testing.assert_allclose(ur.plant.q_target, Q0 + 0.05)
        d.stop()
        t0 = time.monotonic()
        while ur.commands[-1][1] != 2 and time.monotonic() - t0 < 5:
            time.sleep(0.002)
        assert ur.commands[-1][1] == 2
    finally:
        d.close()


_CLIENT = textwrap.dedent(
    """
    import json, time, rtde_receive
    rx = rtde_receive.RTDEReceiveInterface("127.0.0.1", 125.0,
        ["timestamp", "actual_q", "actual_qd", "robot_mode", "safety_mode", "runtime_state"])
    time.sleep(0.3)
    print(json.dumps({"q": list(rx.getActualQ()), "safety": rx.getSafetyMode(),
                      "mode": rx.getRobotMode(), "t": rx.getTimestamp()}))
    rx.disconnect()
    """
)


def test_ur_rtde_library_reads_the_emulated_controller():
    pytest.importorskip("rtde_receive")
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", 30004))  # ur_rtde always dials port 30004
        except OSError:
            pytest.skip("port 30004 is taken")
    plant = RigPlant(ArmDescription(), Q0, np.eye(4), np.eye(4))
    emu = URControllerEmulator(plant, port=30004)
    try:  # the client runs in its own process: its constructor holds the GIL while it waits
        out = subprocess.run([sys.executable, "-c", _CLIENT], capture_output=True, text=True,
                             timeout=30)  # fmt: skip
    finally:
        emu.close()
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout.strip().splitlines()[-1])
    np.testing.assert_allclose(got["q"], Q0)
    assert got["safety"] == 1 and got["mode"] == 7 and got["t"] > 0
