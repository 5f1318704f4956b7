"""Serving an `ArmBackend` on zenoh: one verb per backend method (see docs/ZENOH.md).

Verbs run on zenoh's callback threads, so `stop` is answered while an `actuate` is still
settling (or, asked to wait, once the motion has ended); one motion at a time per arm (a
second `actuate` or `reset` during a motion is refused with a clear error rather than queued).
The arm's state (sensed tip pose and joint state) is published on hyreach/arm/<arm_id>/state
after every reset, motion and stop, and repeated every `STATE_PERIOD` seconds as a heartbeat
(without a new sensor reading).

Owner leases (`workers.runtime.lease`): `acquire` makes an owner key the arm's holder; while
one is set only motion verbs (`reset`, `actuate`) carrying that owner are served, anyone
else's are refused naming the arm and its holder (`stop` and the readings are served to
anyone). The node follows the holder's liveliness token and, the moment it drops, stops the
motion (as `stop` does) and drops the holder; an owner that went away or released the arm is
refused motion from then on. With no holder set, motion verbs are served as they come.

Logs (`workers.runtime.logs`): `arm.acquired`, `arm.released`, `arm.stop`, `arm.owner_lost`
(with the owner's job id); the per-step verbs (`actuate`, `pose`, `joints`, `capture`,
`describe`) are logged at DEBUG only."""

from __future__ import annotations

import logging
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import zenoh

from hyreach.errors import BackendError, SceneError
from hyreach.state import JointState, TipPose
from hyreach.wire import WireError, pack
from sim_backend.protocol import ArmBackend
from sim_backend.scenes.catalog import SceneCatalog, one_line
from sim_backend.scenes.loader import parse_scene
from workers.arm.messages import (
    CAP_TRUTH_VERB,
    KIND,
    TRUTH_VERB,
    expect,
    owner_of,
    pack_info,
    pack_joints,
    pack_pose,
    pack_report,
    pack_state,
    pack_truth,
    pack_view,
    unpack_truth_request,
)
from workers.runtime import logs
from workers.runtime.lease import OwnerWatch, check_owner, job_of, owner_live
from workers.runtime.node import WorkerNode

log = logging.getLogger(__name__)
MAX_STOP_WAIT_S = 30.0  # the longest a `stop` may be asked to wait for the motion to end
LOST_OWNER_SETTLE_S = 5.0  # s: how long a lost owner's motion is stopped until the arm is idle
ENDED_OWNERS = 1024  # owners remembered as gone or released (their motion is refused)
QUIET_VERBS = ("describe", "actuate", "pose", "joints", "capture")  # per step: DEBUG logs


class ArmService:
    """The verb handlers around one backend (independent of zenoh)."""

    def __init__(
        self,
        backend: ArmBackend,
        publish: Callable[[bytes], None] | None = None,
        expose_truth: bool = False,
        arm_id: str = "arm",
        session: zenoh.Session | None = None,
        scenes: SceneCatalog | None = None,
    ) -> None:
        self.backend, self.arm_id, self.session = backend, arm_id, session
        self.scenes = scenes or SceneCatalog()  # the names `reset` resolves
        self.expose_truth = expose_truth
        if expose_truth and not callable(
            getattr(getattr(backend, "truth", None), "snapshot", None)
        ):
            raise BackendError(
                f"--expose-truth needs a simulated backend with scoring truth; "
                f"{type(backend).__name__} has none"
            )
        self._motion = threading.Lock()
        self._publish = publish
        self._last: tuple[TipPose, JointState] | None = None
        self._lease = threading.Lock()  # guards the holder, its watch and the ended owners
        self._holder: str | None = None
        self._watch: OwnerWatch | None = None
        self._ended: OrderedDict[str, str] = OrderedDict()  # owner -> why its lease ended

    @property
    def holder(self) -> str | None:
        """The owner key the arm is held by (None: no holder, anyone may move it)."""
        return self._holder

    def publish_state(self, event: str) -> None:
        """Publish the current state (no-op without a publisher; never raises)."""
        if self._publish is None:
            return
        try:
            pose, joints = self.backend.read_pose(), self.backend.joint_state()
            self._last = (pose, joints)
            self._publish(pack_state(pose, joints, event))
        except Exception as exc:  # a state publication must never break a verb
            log.warning("arm state publication failed: %s", exc)

    def publish_idle(self) -> None:
        """The periodic publication: the last state again, marked idle. It reads no sensor, so
        the tracker's readings (and a simulator's noise draws) stay the verbs' own."""
        if self._publish is None or self._last is None:
            return
        try:
            self._publish(pack_state(*self._last, "idle"))
        except Exception as exc:
            log.warning("arm state publication failed: %s", exc)

    def _exclusive(self, what: str, owner: str | None) -> threading.Lock:
        """The motion lock for a motion verb from `owner`: refused from anyone but the holder
        while one is set (or from an owner whose lease ended), and during another motion."""
        self._check_lease(what, owner)
        if not self._motion.acquire(blocking=False):
            raise BackendError(
                f"the arm is busy with another motion; {what} refused (send stop first)"
            )
        try:
            self._check_lease(what, owner)  # again: the lease may have ended meanwhile
        except BackendError:
            self._motion.release()
            raise
        return self._motion

    def _check_lease(self, what: str, owner: str | None) -> None:
        with self._lease:
            why = self._ended.get(owner) if owner is not None else None
            holder = self._holder
        if why is not None:
            raise BackendError(f"arm {self.arm_id}: the lease of {owner} {why}; {what} refused")
        if holder is not None and owner != holder:
            raise BackendError(
                f"arm {self.arm_id} is held by {holder}; {what} from "
                f"{owner or 'a caller without that lease'} refused (stop is always served)"
            )

    def _end(self, owner: str, why: str) -> None:
        """Remember (bounded) that `owner`'s lease ended; call with `_lease` held."""
        self._ended[owner] = why
        self._ended.move_to_end(owner)
        while len(self._ended) > ENDED_OWNERS:
            self._ended.popitem(last=False)

    def acquire(self, data: bytes) -> bytes:
        """Make the request's owner the holder (it must be live). Refused while another live
        owner holds the arm; one whose token is gone is replaced (its DELETE seen, or, should
        it have been missed, no liveliness query finding the token for a second,
        `lease.LIVE_CHECK_S`: its motion is stopped first, as when the DELETE comes)."""
        owner = check_owner(expect(data, "acquire")[0].get("owner"))
        if owner is None:
            raise WireError("acquire needs 'owner': an owner key")
        if self.session is None:
            raise BackendError(f"arm {self.arm_id}: acquire needs a node on a zenoh session")
        with self._lease:
            self._check_acquire(owner)
            if self._holder == owner:
                return pack("held", {"arm_id": self.arm_id, "holder": owner})
            held = self._holder if self._watch is not None and not self._watch.lost else None
        if held is not None and not owner_live(self.session, held):
            # its DELETE never reached this node (seen about once in ten kills of a gateway):
            # a second of liveliness queries finding no token is the same news, later
            logs.event(log, "arm.owner_stale", logging.WARNING, arm=self.arm_id, owner=held)
            self._owner_lost(held)
        with self._lease:
            self._check_acquire(owner)
            if self._holder == owner:
                return pack("held", {"arm_id": self.arm_id, "holder": owner})
            if self._holder is not None and self._watch is not None and not self._watch.lost:
                raise BackendError(
                    f"arm {self.arm_id} is held by {self._holder}; acquire by {owner} refused"
                )
            if self._watch is not None:
                self._watch.close()
                self._watch = None
            self._holder = None
            self._watch = OwnerWatch(
                self.session, owner, lambda: self._owner_lost(owner), f"arm {self.arm_id}"
            )
            self._holder = owner
        logs.event(log, "arm.acquired", arm=self.arm_id, owner=owner, job_id=job_of(owner))
        return pack("held", {"arm_id": self.arm_id, "holder": owner})

    def _check_acquire(self, owner: str) -> None:
        """Refuse `owner`'s acquire when its lease already ended; call with `_lease` held."""
        if owner in self._ended:
            raise BackendError(
                f"arm {self.arm_id}: the lease of {owner} {self._ended[owner]}; acquire refused"
            )

    def release(self, data: bytes) -> bytes:
        """Give the arm back (the holder only). With `wait_s` > 0, once no motion is in
        progress or `wait_s` has passed (the reply's `idle` says which); nothing is stopped.
        The owner may not move the arm afterwards. Releasing an arm with no holder is a no-op."""
        body, _ = expect(data, "release")
        owner = check_owner(body.get("owner"))
        if owner is None:
            raise WireError("release needs 'owner': an owner key")
        with self._lease:
            holder = self._holder
        if holder is not None and holder != owner:
            raise BackendError(f"arm {self.arm_id} is held by {holder}; release by {owner} refused")
        idle = self._wait_idle(_wait_s(body), halt=False)
        with self._lease:
            released = self._holder == owner
            if released:
                self._drop_holder()
            self._end(owner, "was released")
        if released:
            logs.event(
                log, "arm.released", arm=self.arm_id, owner=owner, job_id=job_of(owner), idle=idle
            )
        return pack("released", {"arm_id": self.arm_id, "released": released, "idle": idle})

    def _drop_holder(self) -> None:
        """No holder any more; call with `_lease` held."""
        if self._watch is not None:
            self._watch.close()
        self._holder, self._watch = None, None

    def _owner_lost(self, owner: str) -> None:
        """The holder's token dropped: stop the motion (until the arm is idle) and drop it."""
        with self._lease:
            self._end(owner, "ended: its owner went away")
            if self._holder != owner:
                return
        logs.event(
            log,
            "arm.owner_lost",
            logging.WARNING,
            arm=self.arm_id,
            owner=owner,
            job_id=job_of(owner),
            why="its owner token dropped; stopping the arm",
        )
        self.backend.stop()
        idle = self._wait_idle(LOST_OWNER_SETTLE_S, halt=True)
        with self._lease:
            if self._holder == owner:
                self._drop_holder()
        if not idle:
            logs.event(
                log,
                "arm.still_moving",
                logging.WARNING,
                arm=self.arm_id,
                job_id=job_of(owner),
                settle_s=LOST_OWNER_SETTLE_S,
            )

    def _wait_idle(self, wait: float, halt: bool) -> bool:
        """Until no motion is in progress (True) or `wait` s have passed (False); with `halt`,
        stopping any motion begun meanwhile."""
        if wait <= 0.0:
            return not self._motion.locked()
        deadline = time.monotonic() + wait
        while not self._motion.acquire(timeout=0.05):
            if time.monotonic() >= deadline:
                return False
            if halt:
                self.backend.stop()  # a motion begun after the first stop
        self._motion.release()
        return True

    def close(self) -> None:
        """Stop following the holder's token."""
        with self._lease:
            self._drop_holder()

    def describe(self, data: bytes) -> bytes:
        info = self.backend.describe()
        if self.expose_truth:
            info = replace(info, capabilities=info.capabilities | {CAP_TRUTH_VERB})
        return pack_info(info)

    def reset(self, data: bytes) -> bytes:
        """Reset into the request's scene: a name (the node's scenes directories, then the
        built-ins), a path on this machine, or a scene object. A scene that does not load is
        refused with a one-line `SceneError` naming the file and the field."""
        body, _ = expect(data, "reset")
        seed = int(body.get("seed", 0))
        ref = body.get("scene")
        if not isinstance(ref, dict | str):
            raise WireError("reset needs 'scene': a scene name, a path, or a scene object")
        lock = self._exclusive("reset", owner_of(body))
        try:
            try:
                scene = parse_scene(ref, "reset scene") if isinstance(ref, dict) else ref
                pose = self.backend.reset(self.scenes.resolve(scene), seed)
            except SceneError as exc:
                raise SceneError(one_line(exc)) from None
            out = pack_pose(pose)
            self.publish_state("reset")
            return out
        finally:
            lock.release()

    def actuate(self, data: bytes) -> bytes:
        body, arrays = expect(data, "actuate")
        u = arrays.get("u")
        if u is None:
            raise WireError("actuate needs an array 'u' of 9 actuations")
        lock = self._exclusive("actuate", owner_of(body))
        try:
            report = self.backend.actuate(np.asarray(u, dtype=float))
            self.publish_state("stopped" if report.stopped else "moved")
            return pack_report(report)
        finally:
            lock.release()

    def pose(self, data: bytes) -> bytes:
        return pack_pose(self.backend.read_pose())

    def joints(self, data: bytes) -> bytes:
        return pack_joints(self.backend.joint_state())

    def capture(self, data: bytes) -> bytes:
        return pack_view(self.backend.capture())

    def stop(self, data: bytes) -> bytes:
        """Halt the motion in progress. With `wait_s` > 0 in the request, answer only once no
        motion is in progress (halting any begun meanwhile) or `wait_s` has passed; the reply's
        `idle` says which (a caller hands the arm on only after `idle`)."""
        self.backend.stop()  # first: a stop is never refused, whoever holds the arm
        try:
            wait = _wait_s(expect(data, "stop")[0] if data else {})
        except WireError:
            wait = 0.0
        if wait == 0.0:
            logs.event(log, "arm.stop", arm=self.arm_id, holder=self._holder)
            return pack("stopped", {})
        idle = self._wait_idle(wait, halt=True)
        logs.event(log, "arm.stop", arm=self.arm_id, holder=self._holder, wait_s=wait, idle=idle)
        return pack("stopped", {"idle": idle})

    def truth(self, data: bytes) -> bytes:
        """Evaluation only: the scoring facts about a goal object, or the tip camera's frame
        rendered from its true pose (simulator truth). A truth frame reads no sensor: the
        scorer's pictures leave the noise the robot's own readings draw as it was."""
        goal, op = unpack_truth_request(data)
        truth = getattr(self.backend, "truth", None)
        if truth is None:
            raise BackendError("no simulator truth yet: reset the arm into a scene first")
        if op == "frame":
            tip_frame = getattr(truth, "tip_frame", None)
            if tip_frame is None:
                raise BackendError("this simulator's truth renders no tip frames")
            return pack_view(tip_frame())
        return pack_truth(truth.snapshot(goal))


def _wait_s(body: dict) -> float:
    """A request's `wait_s`, bounded to 0..`MAX_STOP_WAIT_S` (0 when malformed)."""
    try:
        return min(max(float(body.get("wait_s", 0.0)), 0.0), MAX_STOP_WAIT_S)
    except (TypeError, ValueError):
        return 0.0


STATE_PERIOD = 1.0  # s between idle state publications


def state_key(arm_id: str) -> str:
    return f"hyreach/{KIND}/{arm_id}/state"


class ArmNode(WorkerNode):
    """A worker node that also publishes the arm's state periodically until closed."""

    def __init__(
        self,
        session: zenoh.Session,
        arm_id: str,
        service: ArmService,
        handlers: dict,
        period: float,
    ) -> None:
        super().__init__(session, KIND, arm_id, handlers, quiet=QUIET_VERBS)
        self._service = service
        self._halt = threading.Event()
        self._ticker = threading.Thread(target=self._tick, args=(period,), daemon=True)
        self._ticker.start()

    def _tick(self, period: float) -> None:
        while not self._halt.wait(period):
            self._service.publish_idle()

    def close(self) -> None:
        self._halt.set()
        super().close()
        self._service.close()


def serve_arm(
    session: zenoh.Session,
    arm_id: str,
    backend: ArmBackend,
    period: float = STATE_PERIOD,
    expose_truth: bool = False,
    scenes: SceneCatalog | None = None,
) -> WorkerNode:
    """Serve `backend` as arm `arm_id`: verbs on hyreach/arm/<arm_id>/<verb>, liveliness token
    hyreach/workers/arm/<arm_id>, state publications on hyreach/arm/<arm_id>/state. With
    `expose_truth` (evaluation only, simulated backends) the extra verb `truth` is served too;
    it never is by default. `reset` resolves scene names in `scenes` (default: built-ins)."""
    publisher = session.declare_publisher(state_key(arm_id))
    s = ArmService(backend, lambda data: publisher.put(data), expose_truth, arm_id, session, scenes)
    handlers = {
        "describe": s.describe,
        "reset": s.reset,
        "actuate": s.actuate,
        "pose": s.pose,
        "joints": s.joints,
        "capture": s.capture,
        "stop": s.stop,
        "acquire": s.acquire,
        "release": s.release,
    }
    if expose_truth:
        handlers[TRUTH_VERB] = s.truth
    return ArmNode(session, arm_id, s, handlers, period)
