"""The perception worker: scripted frames to its service, then over a real zenoh session."""

import time

import numpy as np
import pytest

from hyreach.occupancy import FREE, UNKNOWN
from hyreach.wire import WireError, pack
from workers.perception.messages import (
    ReconstructionSettings,
    decode_detection,
    decode_reconstruction,
    decode_viewpoints,
    encode_detect_request,
    encode_reconstruct_request,
    encode_viewpoints_request,
)
from workers.perception.worker import PerceptionService, serve
from workers.runtime import RemoteError, WorkerClient, open_session

from .conftest import HOME
from .synthetic import camera_grid, plane_distance, render_plane, texture


def test_service_reconstructs_and_refuses_bad_frames():
    tex = texture()
    views = [render_plane(T, tex) for T in camera_grid()]
    service = PerceptionService()
    cloud, grid, rep = decode_reconstruction(
        service.reconstruct(encode_reconstruct_request(views, visited=HOME[None]))
    )
    assert rep.n_points == len(cloud) > 5000 and np.median(plane_distance(cloud.points)) < 0.003
    assert rep.counts["occupied"] > 0 and rep.counts["free"] > 0
    assert grid.voxel == 0.01
    with pytest.raises(WireError, match="views"):
        service.reconstruct(pack("reconstruct_request", {}))
    with pytest.raises(WireError):
        service.reconstruct(b"not a frame")
    rgb = np.zeros((2, 10, 10), np.uint8)  # not (V, H, W, 3)
    with pytest.raises(WireError, match="rgb"):
        service.reconstruct(
            pack(
                "reconstruct_request",
                {},
                {"rgb": rgb, "T_world_cam": np.zeros((2, 4, 4)), "K": np.zeros((2, 3, 3))},
            )
        )


def test_unseen_space_is_free_only_under_the_operator_guarantee():
    """A real arm's default: space no view covered stays unknown (the rigid links keep out of
    it); the simulated arms' setting (`operator_guarantee`) makes it free."""
    tex = texture()
    views = [render_plane(T, tex) for T in camera_grid(2, 1)]
    service = PerceptionService()
    grids = {}
    for guarantee in (False, True):
        settings = ReconstructionSettings(operator_guarantee=guarantee)
        _, grids[guarantee], _ = decode_reconstruction(
            service.reconstruct(encode_reconstruct_request(views, settings, visited=HOME[None]))
        )
    unseen, seen_free = grids[False].states, grids[True].states
    assert (unseen == UNKNOWN).sum() > (seen_free == UNKNOWN).sum()
    # the guarantee only turns unknown voxels free; everything observed is the same
    changed = unseen != seen_free
    assert changed.any()
    assert np.all(unseen[changed] == UNKNOWN) and np.all(seen_free[changed] == FREE)


def test_malformed_queries_are_refused():
    service = PerceptionService()
    for bad in ("", "   ", "x" * 10_000, "red\x01apple"):
        with pytest.raises(WireError, match="query"):
            service.detect(pack("detect_request", {"query": bad}))
    with pytest.raises(WireError, match="query"):
        service.detect(pack("detect_request", {"query": 7}))


def test_perception_over_zenoh(hub, open_run):
    run, truth = open_run
    _, settings = hub
    ws, cs = open_session(settings), open_session(settings)
    try:
        node = serve(ws, "perc1")
        client = WorkerClient(cs, "perception")
        t0 = time.time()
        while not client.live() and time.time() - t0 < 5:
            time.sleep(0.05)
        vps, _ = decode_viewpoints(
            client.call("viewpoints", encode_viewpoints_request(HOME, 6), timeout=20)
        )
        assert vps.shape == (6, 9)
        np.testing.assert_allclose(vps[0], HOME)
        cloud, grid, rep = decode_reconstruction(
            client.call(
                "reconstruct",
                encode_reconstruct_request(run.views, visited=run.visited),
                timeout=60,
            )
        )
        assert len(cloud) > 10_000 and rep.timings["reconstruct_s"] > 0
        reply = decode_detection(
            client.call(
                "detect", encode_detect_request("the red apple", run.views, cloud, grid), timeout=30
            )
        )
        assert reply.found
        assert np.linalg.norm(np.asarray(reply.target.position) - truth["red apple"]) < 0.02
        more, cov = decode_viewpoints(
            client.call(
                "viewpoints", encode_viewpoints_request(HOME, 2, grid, run.visited), timeout=60
            )
        )
        assert len(more) <= 2 and cov.coverage[0] > 0  # then its stereo partners (0)
        with pytest.raises(RemoteError) as err:
            client.call("detect", pack("detect_request", {"query": ""}), timeout=10)
        assert err.value.code == "bad_request"
        node.close()
    finally:
        ws.close()
        cs.close()


def test_the_detector_weights_come_from_the_environment(monkeypatch, tmp_path):
    from hyreach.errors import ConfigError
    from workers.perception.detection.classifier import GENERATED_WEIGHTS, WEIGHTS
    from workers.perception.worker import DETECTOR_WEIGHTS_ENV, detector_weights

    monkeypatch.delenv(DETECTOR_WEIGHTS_ENV, raising=False)
    assert detector_weights() == str(WEIGHTS)
    monkeypatch.setenv(DETECTOR_WEIGHTS_ENV, str(GENERATED_WEIGHTS))
    assert detector_weights() == str(GENERATED_WEIGHTS)
    monkeypatch.setenv(DETECTOR_WEIGHTS_ENV, str(tmp_path / "none.pt"))
    with pytest.raises(ConfigError, match=f"{DETECTOR_WEIGHTS_ENV}=.*none.pt: no such file"):
        detector_weights()
