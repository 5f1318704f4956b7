"""The planning worker: scripted messages to its service, then over a real zenoh session."""

import time

import numpy as np
import pytest

from hyreach import DEFAULT_ARM
from hyreach.occupancy import UNKNOWN
from hyreach.wire import WireError, pack, unpack
from workers.planning.messages import decode_reply, encode_request
from workers.planning.problem import GoalCandidate, PlannerSettings, PlanningError
from workers.planning.worker import PlanningService, serve
from workers.runtime import RemoteError, WorkerClient, open_session

from .conftest import free_candidates


def test_service_plans_from_scripted_messages(scene_grids, home):
    inst, grid = scene_grids["open"]
    service = PlanningService()
    cands = free_candidates(grid, inst.goal("blue mug"))
    plan = decode_reply(service.plan(encode_request(grid, home, cands, PlannerSettings(seed=3))))
    assert plan.waypoints.shape[1] == 9 and (plan.rigid_hits == 0).all()
    # a failure is a normal reply with its reason
    far = [GoalCandidate(position=(0.8, 0.0, -0.03))]  # inside the table
    with pytest.raises(PlanningError) as err:
        decode_reply(service.plan(encode_request(grid, home, far)))
    assert err.value.reason == "no_goal_configuration"
    assert err.value.look_at is None  # the table is seen: no view would help
    # behind unknown space, the reply says where to look
    from .test_blockers import GOAL, _grid

    fog = _grid(UNKNOWN)
    with pytest.raises(PlanningError) as err:
        decode_reply(
            service.plan(encode_request(fog, home, [GOAL], PlannerSettings(time_budget=1)))
        )
    assert err.value.look_at is not None and len(err.value.look_at) == 3
    # malformed requests are refused with the field named
    with pytest.raises(WireError):
        service.plan(pack("plan_request", {"start": [0] * 9}))
    with pytest.raises(WireError):
        service.plan(b"not a frame")


def test_plan_over_zenoh(hub, scene_grids, home):
    _, settings = hub
    inst, grid = scene_grids["obstacle"]
    ws, cs = open_session(settings), open_session(settings)
    try:
        node = serve(ws, "p1")
        client = WorkerClient(cs, "planning")
        t0 = time.time()
        while not client.live() and time.time() - t0 < 5:
            time.sleep(0.05)
        cands = free_candidates(grid, inst.goal("orange"))
        reply = client.call(
            "plan", encode_request(grid, home, cands, PlannerSettings(seed=1)), timeout=30
        )
        plan = decode_reply(reply)
        np.testing.assert_allclose(plan.waypoints[0], home)
        assert plan.tip_poses.shape == (plan.n_waypoints, 4, 4)
        with pytest.raises(RemoteError) as err:
            client.call("plan", pack("plan_request", {"start": "x"}), timeout=10)
        assert err.value.code == "bad_request"
        assert unpack(reply)[0] == "plan_reply"
        node.close()
    finally:
        ws.close()
        cs.close()
    assert DEFAULT_ARM.backbone.n_points == 50
