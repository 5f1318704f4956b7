"""The evaluation-only `truth` verb of the arm node over a real zenoh session: served only
with `expose_truth`, answering the scoring facts of a goal object."""

import time

import numpy as np
import pytest

from hyreach.errors import SceneError
from sim_backend.pybullet.backend import PyBulletArm
from workers.arm.messages import CAP_TRUTH_VERB
from workers.arm.node import serve_arm
from workers.arm.proxy import ZenohArm
from workers.runtime import open_session
from workers.runtime.client import WorkerUnavailableError


def _wait_live(arm: ZenohArm) -> None:
    t0 = time.time()
    while time.time() - t0 < 10:
        try:
            arm.describe()
            return
        except Exception:
            time.sleep(0.1)
    raise AssertionError("arm node never answered")


@pytest.fixture(scope="module")
def backend():
    b = PyBulletArm()
    b.reset("open", 0)
    yield b
    b.close()


@pytest.mark.parametrize("expose", [True, False])
def test_truth_is_served_only_with_the_flag(hub, backend, expose):
    _, settings = hub
    ns, cs = open_session(settings), open_session(settings)
    node = serve_arm(ns, "t1", backend, expose_truth=expose)
    try:
        arm = ZenohArm(cs, "t1")
        _wait_live(arm)
        assert (CAP_TRUTH_VERB in arm.describe().capabilities) is expose
        if not expose:
            with pytest.raises(WorkerUnavailableError):
                arm._client.call("truth", b"", timeout=1.0, worker_id="t1")
            return
        snap = arm.truth_snapshot("red apple")
        local = backend.truth.snapshot("red apple")
        assert snap.goal == "red apple"
        assert np.allclose(snap.tip_position_m, local.tip_position_m)
        centre = backend.truth.goal_positions()["red apple"]
        # the apple is a sphere of radius 3.5 cm: surface distance = centre distance - r
        d = np.linalg.norm(np.asarray(snap.tip_position_m) - centre)
        assert snap.surface_distance_m == pytest.approx(d - 0.035, abs=1e-3)
        assert snap.tally.motions >= 1 and snap.tally.rigid_motions == 0
        with pytest.raises(SceneError, match="no goal object 'unicorn'"):
            arm.truth_snapshot("unicorn")
    finally:
        node.close()
        ns.close()
        cs.close()


def test_expose_truth_refuses_a_backend_without_it():
    from hyreach.errors import BackendError
    from sim_backend.factory import make_backend
    from workers.arm.node import ArmService

    planar = make_backend("planar")
    with pytest.raises(BackendError, match="expose-truth"):
        ArmService(planar, expose_truth=True)
    planar.close()


def test_a_truth_frame_is_the_tip_image_and_leaves_the_sensor_noise_alone(hub):
    """The scorer's pictures come from the truth verb: the image `capture` renders, from the
    camera's true pose, and no sensor read. Two arms reset alike read the same noisy poses
    whether or not a truth frame was taken in between (a capture would have drawn noise)."""
    _, settings = hub
    a, b = PyBulletArm(), PyBulletArm()
    a.reset("open", 3)
    b.reset("open", 3)
    ns, cs = open_session(settings), open_session(settings)
    node = serve_arm(ns, "tf", a, expose_truth=True)
    try:
        arm = ZenohArm(cs, "tf")
        _wait_live(arm)
        frame = arm.truth_frame()
        np.testing.assert_array_equal(frame.rgb, b.capture().rgb)  # b draws capture's noise
        np.testing.assert_allclose(frame.T_world_cam, a.truth.true_camera_pose(), atol=1e-12)
        b.reset("open", 3)  # the same noise stream again
        np.testing.assert_array_equal(arm.read_pose().T_world_tip, b.read_pose().T_world_tip)
    finally:
        node.close()
        ns.close()
        cs.close()
        a.close()
        b.close()


def test_a_truth_request_names_what_it_wants():
    from hyreach.wire import WireError, pack
    from workers.arm.messages import pack_truth_request, unpack_truth_request

    assert unpack_truth_request(pack_truth_request("red apple")) == ("red apple", "snapshot")
    assert unpack_truth_request(pack_truth_request("", "frame")) == ("", "frame")
    assert unpack_truth_request(pack("truth_request", {"goal": "pear"})) == ("pear", "snapshot")
    with pytest.raises(WireError, match="'op' must be one of snapshot, frame"):
        unpack_truth_request(pack_truth_request("pear", "depth"))
    with pytest.raises(WireError, match="needs 'goal'"):
        unpack_truth_request(pack_truth_request("", "snapshot"))
