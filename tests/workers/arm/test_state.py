"""The arm node's state publication over a real zenoh session."""

import queue
import time

import numpy as np

from sim_backend.factory import make_backend
from workers.arm.messages import unpack_state
from workers.arm.node import serve_arm, state_key
from workers.arm.proxy import ZenohArm
from workers.runtime import open_session


def test_state_is_published_after_motion_and_while_idle(hub):
    _, settings = hub
    ns, cs = open_session(settings), open_session(settings)
    backend = make_backend("planar")
    backend.reset("open", 0)
    got: queue.Queue = queue.Queue()
    sub = cs.declare_subscriber(state_key("a1"), lambda s: got.put(s.payload.to_bytes()))
    node = serve_arm(ns, "a1", backend, period=0.2)
    try:
        arm = ZenohArm(cs, "a1")
        t0 = time.time()
        while time.time() - t0 < 5:
            try:
                arm.describe()
                break
            except Exception:
                time.sleep(0.1)
        u = np.asarray(backend.describe().lower + backend.describe().upper) / 2
        report = arm.actuate(u)
        events = []
        deadline = time.time() + 10
        while time.time() < deadline and not {"moved", "idle"} <= set(events):
            event, pose, joints = unpack_state(got.get(timeout=10))
            events.append(event)
            assert pose.T_world_tip.shape == (4, 4) and joints.pressures.shape == (3,)
        assert {"moved", "idle"} <= set(events)
        assert report.settled or report.steps > 0
    finally:
        node.close()
        sub.undeclare()
        backend.close()
        ns.close()
        cs.close()
