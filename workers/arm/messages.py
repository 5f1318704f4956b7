"""Arm node messages (hyreach.wire frames) and their conversion to and from hyreach.state."""

from __future__ import annotations

from typing import Any

import numpy as np

from hyreach.scoring import TruthSnapshot
from hyreach.state import ActuationReport, BackendInfo, CameraView, JointState, TipPose
from hyreach.wire import WireError, pack, unpack
from workers.runtime.lease import check_owner

KIND = "arm"
VERBS = (
    "describe", "reset", "actuate", "pose", "joints", "capture", "stop", "acquire", "release"
)  # fmt: skip
MOTION_VERBS = ("reset", "actuate")  # refused from anyone but the holder while one is set
TRUTH_VERB = "truth"  # evaluation only, served with --expose-truth (see docs/ZENOH.md)
CAP_TRUTH_VERB = "truth_verb"  # in `describe` capabilities when the node serves `truth`


def expect(data: bytes, kind: str) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Body and arrays of a frame that must be of type `kind`."""
    got, body, arrays = unpack(data)
    if got != kind:
        raise WireError(f"expected a {kind!r} message, got {got!r}")
    return body, arrays


def _need(arrays: dict[str, np.ndarray], name: str, shape: tuple[int, ...]) -> np.ndarray:
    a = arrays.get(name)
    if a is None or a.shape != shape:
        raise WireError(
            f"array {name!r} must have shape {shape}, got {None if a is None else a.shape}"
        )
    return a


def pack_reset(scene: object, seed: int, owner: str | None = None) -> bytes:
    """`reset` into `scene` (a built-in name, a path on the node's machine, or a scene object
    as JSON) with `seed`; `owner`: the lease the caller moves the arm under."""
    return pack("reset", _owned({"scene": scene, "seed": int(seed)}, owner))


def pack_actuate(u: np.ndarray, owner: str | None = None) -> bytes:
    """`actuate` to `u` (9,); `owner`: the lease the caller moves the arm under."""
    return pack("actuate", _owned({}, owner), {"u": np.asarray(u, dtype=float)})


def pack_acquire(owner: str) -> bytes:
    """Take the arm for `owner` (an owner key whose liveliness token is up)."""
    return pack("acquire", {"owner": owner})


def pack_release(owner: str, wait_s: float = 0.0) -> bytes:
    """Give the arm back; with `wait_s` > 0 once no motion is in progress (at most that long)."""
    return pack("release", {"owner": owner, "wait_s": float(wait_s)})


def owner_of(body: dict[str, Any]) -> str | None:
    """The `owner` of a request body (None when absent; a malformed one is a `WireError`)."""
    return check_owner(body.get("owner"))


def _owned(body: dict[str, Any], owner: str | None) -> dict[str, Any]:
    return body if owner is None else {**body, "owner": check_owner(owner)}


def pack_pose(p: TipPose) -> bytes:
    return pack("pose", {"stamp": p.stamp}, {"T_world_tip": p.T_world_tip})


def unpack_pose(data: bytes) -> TipPose:
    body, arrays = expect(data, "pose")
    return TipPose(T_world_tip=_need(arrays, "T_world_tip", (4, 4)), stamp=float(body["stamp"]))


def pack_report(r: ActuationReport) -> bytes:
    body = {
        "settled": r.settled,
        "steps": r.steps,
        "sim_time": r.sim_time,
        "stopped": r.stopped,
        "stamp": r.pose.stamp,
    }
    arrays = {
        "requested": r.requested,
        "applied": r.applied,
        "clipped": r.clipped.astype(bool),
        "T_world_tip": r.pose.T_world_tip,
    }
    return pack("actuation_report", body, arrays)


def unpack_report(data: bytes) -> ActuationReport:
    body, a = expect(data, "actuation_report")
    pose = TipPose(T_world_tip=_need(a, "T_world_tip", (4, 4)), stamp=float(body["stamp"]))
    return ActuationReport(
        requested=_need(a, "requested", (9,)),
        applied=_need(a, "applied", (9,)),
        clipped=_need(a, "clipped", (9,)),
        pose=pose,
        settled=bool(body["settled"]),
        steps=int(body["steps"]),
        sim_time=float(body["sim_time"]),
        stopped=bool(body["stopped"]),
    )


def pack_view(v: CameraView) -> bytes:
    return pack(
        "camera_view", {"stamp": v.stamp}, {"rgb": v.rgb, "T_world_cam": v.T_world_cam, "K": v.K}
    )


def unpack_view(data: bytes) -> CameraView:
    body, a = expect(data, "camera_view")
    rgb = a.get("rgb")
    if rgb is None or rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise WireError("camera_view needs an (H, W, 3) uint8 array 'rgb'")
    return CameraView(
        rgb=rgb,
        T_world_cam=_need(a, "T_world_cam", (4, 4)),
        K=_need(a, "K", (3, 3)),
        stamp=float(body["stamp"]),
    )


def pack_joints(j: JointState) -> bytes:
    return pack(
        "joint_state",
        {},
        {"positions": j.positions, "velocities": j.velocities, "pressures": j.pressures},
    )


def unpack_joints(data: bytes) -> JointState:
    _, a = expect(data, "joint_state")
    return JointState(
        positions=_need(a, "positions", (6,)),
        velocities=_need(a, "velocities", (6,)),
        pressures=_need(a, "pressures", (3,)),
    )


def pack_info(i: BackendInfo) -> bytes:
    return pack(
        "backend_info",
        {"kind": i.kind, "capabilities": sorted(i.capabilities), "note": i.note},
        {"lower": i.lower, "upper": i.upper},
    )


def unpack_info(data: bytes) -> BackendInfo:
    body, a = expect(data, "backend_info")
    return BackendInfo(
        kind=str(body["kind"]),
        capabilities=frozenset(body["capabilities"]),
        lower=_need(a, "lower", (9,)),
        upper=_need(a, "upper", (9,)),
        note=str(body.get("note", "")),
    )


def pack_state(pose: TipPose, joints: JointState, event: str) -> bytes:
    """The arm's state publication: `event` ("idle", "reset", "moved", "stopped"), the sensed
    tip pose and the joint state."""
    return pack(
        "arm_state",
        {"event": event, "stamp": pose.stamp},
        {
            "T_world_tip": pose.T_world_tip,
            "positions": joints.positions,
            "velocities": joints.velocities,
            "pressures": joints.pressures,
        },
    )


def unpack_state(data: bytes) -> tuple[str, TipPose, JointState]:
    body, a = expect(data, "arm_state")
    pose = TipPose(T_world_tip=_need(a, "T_world_tip", (4, 4)), stamp=float(body["stamp"]))
    joints = JointState(
        positions=_need(a, "positions", (6,)),
        velocities=_need(a, "velocities", (6,)),
        pressures=_need(a, "pressures", (3,)),
    )
    return str(body["event"]), pose, joints


TRUTH_OPS = ("snapshot", "frame")  # the truth verb's requests (see docs/ZENOH.md)


def pack_truth_request(goal: str, op: str = "snapshot") -> bytes:
    return pack("truth_request", {"goal": goal, "op": op})


def unpack_truth_request(data: bytes) -> tuple[str, str]:
    """(goal, op) of a truth request: "snapshot" (the scoring facts about the goal object
    `goal`) or "frame" (the tip camera's image rendered from its true pose; no goal)."""
    body, _ = expect(data, "truth_request")
    op = body.get("op", "snapshot")
    if op not in TRUTH_OPS:
        raise WireError(f"truth_request 'op' must be one of {', '.join(TRUTH_OPS)}, got {op!r}")
    goal = body.get("goal", "")
    if not isinstance(goal, str) or (op == "snapshot" and not goal):
        raise WireError("truth_request needs 'goal': the goal object's name")
    return goal, op


def pack_truth(s: TruthSnapshot) -> bytes:
    return pack("truth", s.model_dump(mode="json"))


def unpack_truth(data: bytes) -> TruthSnapshot:
    body, _ = expect(data, "truth")
    return TruthSnapshot.model_validate(body)
