"""The ArmBackend contract, run against every simulated implementation."""

import contextlib
import socket
import threading
import time

import numpy as np
import pytest

from hyreach import BackendError, LimitError, NotSupportedError
from hyreach.state import ActuationReport, BackendInfo, CameraView, JointState, TipPose
from sim_backend.factory import make_backend
from sim_backend.protocol import CAP_CAPTURE, ArmBackend

BACKENDS = ["pybullet", "rigid-only", "planar", "zenoh", "hardware"]


@contextlib.contextmanager
def _backend(kind: str):
    """A backend of `kind`; "zenoh" is a ZenohArm proxy talking, over a real loopback zenoh
    network, to an arm node serving the PyBullet arm; "hardware" is a HardwareArm driving the
    protocol-level device emulators (RTDE on loopback TCP, regulator and tracker on ptys)."""
    if kind == "hardware":
        from sim_backend.hardware.emulators import EmulatedRig

        with EmulatedRig() as rig, make_backend(rig.config()) as b:
            yield b
        return
    if kind != "zenoh":
        with make_backend(kind) as b:
            yield b
        return
    from workers.arm.node import serve_arm
    from workers.arm.proxy import ZenohArm
    from workers.runtime.session import ZenohSettings, hub_settings, open_session

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        endpoint = f"tcp/127.0.0.1:{s.getsockname()[1]}"
    hub = open_session(hub_settings(endpoint))
    node_session = open_session(ZenohSettings(connect=(endpoint,)))
    client_session = open_session(ZenohSettings(connect=(endpoint,)))
    sim = make_backend("pybullet")
    node = serve_arm(node_session, "arm0", sim)
    proxy = ZenohArm(client_session, "arm0")
    t0 = time.time()
    while proxy._client.live() != ["arm0"] and time.time() - t0 < 5:
        time.sleep(0.05)
    try:
        yield proxy
    finally:
        proxy.close()
        node.close()
        sim.close()
        for sess in (client_session, node_session, hub):
            sess.close()


@pytest.fixture(scope="module", params=BACKENDS)
def backend(request):
    with _backend(request.param) as b:
        b.reset("open", seed=1)
        yield b


def _home(b: ArmBackend) -> np.ndarray:
    return np.clip(
        np.array([2.6138, -2.1062, 2.3391, -2.7852, -1.1268, 0.0, 0.0, 0.0, 0.0]),
        b.describe().lower,
        b.describe().upper,
    )


def _is_pose(T: np.ndarray) -> bool:
    R = T[:3, :3]
    return T.shape == (4, 4) and np.allclose(R.T @ R, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0


@pytest.mark.parametrize("kind", BACKENDS)
def test_describe_needs_no_reset_and_driving_does(kind):
    with _backend(kind) as b:
        assert isinstance(b, ArmBackend)
        info = b.describe()
        assert isinstance(info, BackendInfo) and info.kind == (
            "pybullet" if kind == "zenoh" else kind
        )
        assert info.lower.shape == info.upper.shape == (9,) and (info.lower <= info.upper).all()
        with pytest.raises(BackendError, match="reset"):
            b.actuate(np.zeros(9))
        with pytest.raises(BackendError, match="reset"):
            b.read_pose()
        b.close()
        b.close()  # idempotent


def test_reset_returns_a_settled_sensed_pose(backend):
    pose = backend.reset("open", seed=1)
    assert isinstance(pose, TipPose) and _is_pose(pose.T_world_tip)
    assert np.isfinite(pose.stamp)


def test_actuate_reports_applied_and_settled_pose(backend):
    u = _home(backend)
    u[1] += 0.1
    rep = backend.actuate(u)
    assert isinstance(rep, ActuationReport)
    assert rep.settled and not rep.stopped and rep.steps > 0 and rep.sim_time > 0
    np.testing.assert_allclose(rep.applied, u)
    assert not rep.clipped.any()
    assert _is_pose(rep.pose.T_world_tip)
    js = backend.joint_state()
    assert isinstance(js, JointState)
    assert js.positions.shape == (6,) and js.velocities.shape == (6,) and js.pressures.shape == (3,)
    np.testing.assert_allclose(js.positions[1], u[1], atol=0.01)


def test_out_of_range_commands_are_clipped_and_reported(backend):
    info = backend.describe()
    u = _home(backend)
    u[2] = info.upper[2] + 1.0
    u[8] = info.upper[8] + 50.0
    rep = backend.actuate(u)
    assert rep.clipped[2] and rep.clipped[8] and rep.any_clipped
    assert rep.applied[2] == pytest.approx(info.upper[2]) and rep.applied[8] == pytest.approx(
        info.upper[8]
    )
    np.testing.assert_array_equal(rep.requested, u)
    backend.actuate(_home(backend))


@pytest.mark.parametrize("bad", [np.zeros(6), np.full(9, np.nan), "nine"])
def test_malformed_commands_move_nothing(backend, bad):
    before = backend.joint_state().positions
    with pytest.raises(LimitError):
        backend.actuate(bad)
    np.testing.assert_allclose(backend.joint_state().positions, before, atol=1e-9)


def test_stop_from_another_thread_halts_the_move(backend):
    u = _home(backend)
    u[3] += 4.0  # a long wrist move (every backend moves wrist_1): over a second at 180 deg/s
    done = threading.Event()

    def press_stop() -> None:
        while not done.is_set():
            backend.stop()
            time.sleep(0.001)

    presser = threading.Thread(target=press_stop)
    presser.start()
    t0 = time.perf_counter()
    try:
        rep = backend.actuate(u)
    finally:
        done.set()
        presser.join()
    assert rep.stopped and not rep.settled
    assert time.perf_counter() - t0 < 5.0
    assert abs(backend.joint_state().positions[3] - u[3]) > 1.0
    back = backend.actuate(_home(backend))  # the next command runs normally
    assert back.settled and not back.stopped


def test_capture_or_a_clear_refusal(backend):
    if CAP_CAPTURE in backend.describe().capabilities:
        view = backend.capture()
        assert isinstance(view, CameraView)
        cam = backend.arm.camera
        assert view.rgb.shape == (cam.height, cam.width, 3) and view.rgb.dtype == np.uint8
        assert _is_pose(view.T_world_cam) and view.K.shape == (3, 3)
        assert view.rgb.std() > 5  # a real image, not a blank frame
    else:
        with pytest.raises(NotSupportedError, match="camera"):
            backend.capture()


def test_reset_with_an_unknown_scene_keeps_the_arm_usable(backend):
    from hyreach import SceneError

    with pytest.raises(SceneError, match="no-such-scene"):
        backend.reset("no-such-scene", seed=0)
    assert backend.actuate(_home(backend)).settled
