"""HardwareArm's safety layer against the device emulators: clipping, the watchdog, faults
stopping everything, malformed frames refused before any motion, stop reaching every device."""

import threading
import time

import numpy as np
import pytest

from hyreach import LimitError
from sim_backend.hardware import DeviceFaultError, DeviceFrameError
from sim_backend.hardware.regulator_protocol import FLAG_OVERPRESSURE


def _long_move(home):
    u = home.copy()
    u[3] += 2.5  # 2.5 s of wrist motion at 1 rad/s
    u[6] = 30.0
    return u


def _actuate_in_thread(arm, u):
    out: dict[str, object] = {}

    def run():
        try:
            out["report"] = arm.actuate(u)
        except Exception as exc:
            out["error"] = exc

    t = threading.Thread(target=run)
    t.start()
    return t, out


def test_limits_clip_and_report(make_arm, home):
    arm = make_arm(joint_upper=(6.0, 6.0, 2.5, 6.0, 6.0, 6.0), pressure_max_kpa=60.0)
    u = home.copy()
    u[2], u[6], u[7] = 3.0, 80.0, -5.0
    rep = arm.actuate(u)
    assert rep.settled
    np.testing.assert_array_equal(np.flatnonzero(rep.clipped), [2, 6, 7])
    assert rep.applied[2] == pytest.approx(2.5) and rep.applied[6] == 60.0 and rep.applied[7] == 0
    assert arm.joint_state().positions[2] == pytest.approx(2.5, abs=0.01)
    np.testing.assert_allclose(arm.joint_state().pressures, [60.0, 0.0, u[8]])


def test_per_command_step_and_dry_run_pressures(make_arm, rig, home):
    arm = make_arm(max_joint_step=0.2, pressures_enabled=False)
    assert (arm.describe().upper[6:] == 0).all()
    u = home.copy()
    u[1] += 0.5
    u[7] = 40.0
    rep = arm.actuate(u)
    assert rep.clipped[1] and rep.clipped[7] and rep.applied[7] == 0.0
    assert rep.applied[1] == pytest.approx(home[1] + 0.2, abs=0.01)
    assert rig.plant.snapshot()[3].tolist() == [0.0, 0.0, 0.0]  # regulators never asked


def test_malformed_command_sends_nothing(make_arm, rig):
    arm = make_arm()
    n_moves, n_requests = len(rig.plant.moves), len(rig.regulator.requests)
    with pytest.raises(LimitError):
        arm.actuate([0.0] * 8)
    assert len(rig.plant.moves) == n_moves
    assert not [r for r in rig.regulator.requests[n_requests:] if r.startswith("SET")]


def test_watchdog_stops_and_vents_when_the_tracker_goes_silent(make_arm, rig, home):
    arm = make_arm(joint_speed=1.0, pose_timeout_s=0.25)
    arm.actuate(np.r_[home[:6], 30.0, 0.0, 0.0])
    t, out = _actuate_in_thread(arm, _long_move(home))
    time.sleep(0.3)  # the wrist is on its way
    silenced = time.monotonic()
    rig.tracker.silent = True
    t.join(timeout=10)
    assert isinstance(out.get("error"), DeviceFaultError), out
    assert "tracker pose went stale" in str(out["error"])
    reaction = arm.watchdog.tripped_at - silenced
    assert arm.config.safety.pose_timeout_s <= reaction + 0.01 < 3.0
    print(f"watchdog reaction after the tracker went silent: {reaction * 1000:.0f} ms "
          f"(timeout {arm.config.safety.pose_timeout_s * 1000:.0f} ms)")  # fmt: skip
    q1 = rig.joints()
    time.sleep(0.1)
    np.testing.assert_allclose(rig.joints(), q1)  # the arm stands still
    assert abs(q1[3] - _long_move(home)[3]) > 0.5  # and stopped well short of the target
    np.testing.assert_array_equal(rig.plant.snapshot()[3], 0.0)  # chambers venting
    with pytest.raises(DeviceFaultError, match="reset"):
        arm.actuate(home)
    rig.tracker.silent = False  # the cause is fixed: reset resumes
    assert arm.reset("open") is not None and arm.actuate(home).settled


def test_regulator_heartbeat_loss_trips_the_watchdog(make_arm, rig, wait_for):
    arm = make_arm()
    stops = rig.plant.stops
    rig.regulator.silent = True
    wait_for(lambda: arm.watchdog.reason is not None)
    assert "regulator heartbeat went stale" in arm.watchdog.reason
    assert rig.plant.stops > stops  # the arm was told to stop
    # the regulator could not hear the vent, so its own watchdog vents the chambers
    wait_for(lambda: rig.regulator.flags != 0)


@pytest.mark.parametrize("fault", ["protective-stop", "overpressure"])
def test_a_fault_in_any_driver_stops_all(make_arm, rig, home, fault):
    arm = make_arm(joint_speed=1.0)
    arm.actuate(np.r_[home[:6], 40.0, 0.0, 0.0])
    stops = rig.plant.stops
    t, out = _actuate_in_thread(arm, _long_move(home))
    time.sleep(0.3)
    if fault == "protective-stop":
        rig.ur.protective_stop()
        expected = "protective stop"
    else:
        rig.regulator.flags |= FLAG_OVERPRESSURE
        expected = "overpressure"
    t.join(timeout=10)
    assert isinstance(out.get("error"), DeviceFaultError) and expected in str(out["error"])
    assert rig.plant.stops > stops  # the arm stopped ...
    assert "VENT" in rig.regulator.requests  # ... and the chambers were vented
    np.testing.assert_array_equal(rig.plant.snapshot()[3], 0.0)
    with pytest.raises(DeviceFaultError, match="still unhealthy"):
        arm.reset("open")


def test_stop_reaches_every_device(make_arm, rig, home, wait_for):
    arm = make_arm(joint_speed=1.0)
    stops = rig.plant.stops
    t, out = _actuate_in_thread(arm, _long_move(home))
    time.sleep(0.3)
    n = len(rig.regulator.requests)
    arm.stop()
    t.join(timeout=10)
    rep = out["report"]
    assert rep.stopped and not rep.settled
    # the devices act on the stop asynchronously (their own loops): wait, do not race them
    wait_for(lambda: rig.plant.stops > stops and "HOLD" in rig.regulator.requests[n:])
    assert [what for _, what in arm.stop_log] == ["stop"]


def _assert_nothing_moved(rig, n_moves, n_requests, q_before):
    assert len(rig.plant.moves) == n_moves
    assert not [r for r in rig.regulator.requests[n_requests:] if r.startswith("SET")]
    np.testing.assert_allclose(rig.joints(), q_before)


def test_malformed_tracker_frames_are_rejected_without_motion(make_arm, rig, home, wait_for):
    arm = make_arm(pose_timeout_s=5.0)  # keep the watchdog out of it
    n_moves, n_req, q0 = len(rig.plant.moves), len(rig.regulator.requests), rig.joints()
    rig.tracker.corrupt = 10**9
    wait_for(lambda: arm.drivers.tracker.frame_errors > 0)
    u = home.copy()
    u[1] += 0.3
    with pytest.raises(DeviceFrameError, match="CRC mismatch"):
        arm.actuate(u)
    _assert_nothing_moved(rig, n_moves, n_req, q0)
    rig.tracker.corrupt = 0
    wait_for(lambda: arm.drivers.tracker._newest_error is None)
    assert arm.actuate(u).settled


def test_malformed_regulator_reply_is_rejected_without_motion(make_arm, rig, home):
    arm = make_arm()
    n_moves, n_req, q0 = len(rig.plant.moves), len(rig.regulator.requests), rig.joints()
    rig.regulator.corrupt_only, rig.regulator.corrupt_replies = "GET", 1
    u = home.copy()
    u[1] += 0.3
    with pytest.raises(DeviceFrameError, match="checksum mismatch"):
        arm.actuate(u)
    _assert_nothing_moved(rig, n_moves, n_req, q0)
    assert arm.watchdog.reason is None  # refused, not a fault: the next command runs
    assert arm.actuate(u).settled


def test_malformed_rtde_package_is_rejected_without_motion(make_arm, rig, home, wait_for):
    arm = make_arm(state_timeout_s=5.0)
    n_moves, n_req, q0 = len(rig.plant.moves), len(rig.regulator.requests), rig.joints()
    rig.ur.corrupt_next = 10**9
    wait_for(lambda: arm.drivers.rigid._client.newest_error is not None)
    with pytest.raises(DeviceFrameError, match="recipe needs"):
        arm.actuate(home)
    _assert_nothing_moved(rig, n_moves, n_req, q0)
