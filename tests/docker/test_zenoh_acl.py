"""The deployment's zenoh authentication and access control (docker/zenoh/router.json5, the
file docker-compose mounts, with credentials made by docker/zenoh/make-credentials.sh) over
real zenoh sessions on loopback, with the real arm node on a planar arm: a process without
credentials (or with wrong ones) cannot connect, and as a peer reaches no arm verb; a login
no rule names, and the perception and planning identities, reach no arm verb and cannot stand
in for an arm or an owner; the control identity reaches only what an execution needs; the
gateway reaches every verb. "Reaches no verb" is checked where it matters, at the arm node:
the verb's handler never ran (and no reply came back)."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
import zenoh

from hyreach.errors import NotSupportedError
from hyreach.wire import pack, unpack
from sim_backend.factory import make_backend
from tests.docker.conftest import IDENTITIES, make_credentials, router_config
from workers.arm.messages import (
    TRUTH_VERB,
    VERBS,
    pack_acquire,
    pack_actuate,
    pack_release,
    pack_reset,
    pack_truth_request,
)
from workers.arm.node import ArmService, serve_arm
from workers.arm.proxy import ZenohArm
from workers.runtime.client import WorkerClient
from workers.runtime.lease import OwnerWatch, owner_key
from workers.runtime.session import ZenohSettings, open_session

ARM = "a1"
ALL_VERBS = (*VERBS, TRUTH_VERB)
CONTROL_VERBS = {"describe", "pose", "joints", "actuate", "stop"}  # what an execution sends
NO_REPLY_S = 1.0  # s: how long an unanswered call waits


@dataclass
class Deployment:
    endpoint: str
    credentials: Path
    u: np.ndarray  # a valid actuation of the arm
    served: list[str] = field(default_factory=list)  # arm verbs whose handler ran, in order
    lock: threading.Lock = field(default_factory=threading.Lock)

    def settings(self, user: str | None, password: str | None = None) -> ZenohSettings:
        """A client of the router logged in as `user` (its password file; or `password`)."""
        if user is None:
            return ZenohSettings(mode="client", connect=(self.endpoint,))
        if password is not None:
            return ZenohSettings(
                mode="client", connect=(self.endpoint,), user=user, password=password
            )
        path = self.credentials / f"{user}.password"
        return ZenohSettings(mode="client", connect=(self.endpoint,), user=user, password_file=path)

    def take_served(self) -> list[str]:
        with self.lock:
            out = list(self.served)
            self.served.clear()
        return out

    def requests(self, owner: str) -> dict[str, bytes]:
        """A well-formed request for every arm verb (motion under `owner`)."""
        return {
            "describe": pack("describe", {}),
            "reset": pack_reset("open", 0, owner),
            "actuate": pack_actuate(self.u, owner),
            "pose": pack("pose_request", {}),
            "joints": pack("joints_request", {}),
            "capture": pack("capture_request", {}),
            "stop": pack("stop", {}),
            "acquire": pack_acquire(owner),
            "release": pack_release(owner),
            TRUTH_VERB: pack_truth_request("apple"),
        }


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _recording(d: Deployment, verb: str, handler: Callable[..., bytes]) -> Callable[..., bytes]:
    def served(self: ArmService, data: bytes) -> bytes:
        with d.lock:
            d.served.append(verb)
        return handler(self, data)

    return served


@pytest.fixture(scope="module")
def deployment(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Deployment]:
    """The router with the deployment's config and fresh credentials (plus `visitor`, a valid
    login that no subject names), and arm node `a1` logged in as `arm`, every verb handler
    recording that it ran; `truth` (served with --expose-truth, which the planar arm has no
    truth for) by a recording stand-in on the arm's session."""
    creds = make_credentials(tmp_path_factory.mktemp("zenoh") / "credentials")
    with (creds / "users").open("a") as f:
        f.write("visitor:visitor-password-0123\n")
    (creds / "visitor.password").write_text("visitor-password-0123\n")
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    router = zenoh.open(router_config(endpoint, creds / "users"))
    backend = make_backend("planar")
    backend.reset("open", 0)
    info = backend.describe()
    d = Deployment(endpoint, creds, info.lower + 0.4 * (info.upper - info.lower))
    arm_session = open_session(d.settings("arm"))
    with pytest.MonkeyPatch.context() as mp:
        for verb in VERBS:  # the node binds its handlers now: they are the recording ones
            mp.setattr(ArmService, verb, _recording(d, verb, getattr(ArmService, verb)))
        node = serve_arm(arm_session, ARM, backend)

    def truth(query: zenoh.Query) -> None:
        with d.lock:
            d.served.append(TRUTH_VERB)
        query.reply(query.key_expr, pack("truth", {}))

    truth_q = arm_session.declare_queryable(f"hyreach/arm/{ARM}/{TRUTH_VERB}", truth)
    try:
        yield d
    finally:
        truth_q.undeclare()
        node.close()
        backend.close()
        arm_session.close()
        router.close()


def _ask_every_verb(session: zenoh.Session, d: Deployment, owner: str) -> dict[str, int]:
    """Every arm verb at once, well formed; the number of replies (answers or errors) each
    got within NO_REPLY_S."""
    requests = d.requests(owner)
    pending = {
        verb: session.get(
            f"hyreach/arm/{ARM}/{verb}",
            payload=requests[verb],
            timeout=NO_REPLY_S,
            consolidation=zenoh.ConsolidationMode.NONE,
        )
        for verb in ALL_VERBS
    }
    return {verb: len(list(replies)) for verb, replies in pending.items()}


def _wait_arm(session: zenoh.Session) -> list[str]:
    """The live arms as `hyreach live arm` sees them (up to 5 s for a1)."""
    client = WorkerClient(session, "arm")
    try:
        deadline = time.monotonic() + 5.0
        while ARM not in (live := client.live(timeout=0.5)) and time.monotonic() < deadline:
            time.sleep(0.05)
        return live
    finally:
        client.close()


def test_the_credentials_script_makes_every_identity(deployment: Deployment) -> None:
    lines = (deployment.credentials / "users").read_text().splitlines()
    users = dict(line.split(":", 1) for line in lines)
    for user in IDENTITIES:
        password = (deployment.credentials / f"{user}.password").read_text().strip()
        assert users[user] == password and len(password) >= 32
    assert len({users[u] for u in IDENTITIES}) == len(IDENTITIES)  # one password each


@pytest.mark.parametrize(
    ("user", "password"),
    [(None, None), ("gateway", "not-the-password"), ("nobody", "some-password")],
    ids=["no-credentials", "wrong-password", "unknown-user"],
)
def test_a_client_without_valid_credentials_cannot_connect(
    deployment: Deployment, user: str | None, password: str | None
) -> None:
    with pytest.raises(zenoh.ZError, match="Unable to connect"):
        open_session(deployment.settings(user, password))


@pytest.mark.parametrize("who", ["peer-without-credentials", "visitor", "perception", "planning"])
def test_reaches_no_arm_verb(deployment: Deployment, who: str) -> None:
    if who == "peer-without-credentials":  # a peer opens without a connection, but stays alone
        settings = ZenohSettings(mode="peer", connect=(deployment.endpoint,), listen=())
    else:
        settings = deployment.settings(who)
    session = open_session(settings)
    try:
        if who in ("perception", "planning"):  # connected: the health check sees the arm
            assert ARM in _wait_arm(session)
        deployment.take_served()
        replies = _ask_every_verb(session, deployment, owner_key("gw", "job"))
        assert replies == dict.fromkeys(ALL_VERBS, 0)
        assert deployment.take_served() == []  # refused at the router: the node never saw one
    finally:
        session.close()


def test_a_worker_cannot_stand_in_for_the_arm_or_an_owner(deployment: Deployment) -> None:
    gateway, perception = (open_session(deployment.settings(u)) for u in ("gateway", "perception"))
    impostor: list[str] = []
    try:
        q = perception.declare_queryable(
            f"hyreach/arm/{ARM}/pose", lambda query: impostor.append(str(query.key_expr))
        )
        token = perception.liveliness().declare_token("hyreach/owners/forged/job")
        assert ARM in _wait_arm(gateway)
        time.sleep(0.3)  # the declarations are at the router by now
        replies = list(
            gateway.get(
                f"hyreach/arm/{ARM}/pose",
                payload=pack("pose_request", {}),
                timeout=3.0,
                consolidation=zenoh.ConsolidationMode.NONE,
            )
        )
        assert len(replies) == 1 and replies[0].ok is not None  # the arm's, and only it
        assert unpack(replies[0].ok.payload.to_bytes())[0] == "pose"
        assert impostor == []
        owners = gateway.liveliness().get("hyreach/owners/**", timeout=NO_REPLY_S)
        assert [r for r in owners if r.ok is not None] == []  # the forged owner is not seen
        token.undeclare()
        q.undeclare()
    finally:
        perception.close()
        gateway.close()


def test_control_reaches_only_what_an_execution_needs(deployment: Deployment) -> None:
    """Control drives the arm under the gateway's lease (describe, pose, joints, actuate,
    stop), follows that lease, and reaches no other verb; the lease dropping is seen."""
    gateway, control = (open_session(deployment.settings(u)) for u in ("gateway", "control"))
    key = owner_key("gw1", "job1")
    token = gateway.liveliness().declare_token(key)
    held = ZenohArm(gateway, ARM, owner=key)
    arm = ZenohArm(control, ARM, owner=key)
    lost = threading.Event()
    try:
        assert ARM in _wait_arm(control)
        assert held.acquire() == key
        watch = OwnerWatch(control, key, lost.set, "the test's execution")  # sees the lease
        deployment.take_served()
        arm.describe()
        arm.read_pose()
        arm.joint_state()
        assert arm.actuate(deployment.u).applied.shape == (9,)
        arm.stop()
        assert set(deployment.take_served()) == CONTROL_VERBS
        replies = _ask_every_verb(control, deployment, key)
        assert {v for v, n in replies.items() if n} == CONTROL_VERBS
        assert set(deployment.take_served()) == CONTROL_VERBS  # no other verb ran
        assert held.release(wait_s=1.0)
        token.undeclare()  # the gateway's lease ends: the control worker sees it drop
        assert lost.wait(3.0)
        watch.close()
    finally:
        arm.close()
        held.close()
        control.close()
        gateway.close()


def test_the_gateway_reaches_every_arm_verb(deployment: Deployment) -> None:
    gateway = open_session(deployment.settings("gateway"))
    key = owner_key("gw2", "job2")
    token = gateway.liveliness().declare_token(key)
    states: list[bytes] = []
    sub = gateway.declare_subscriber(
        f"hyreach/arm/{ARM}/state", lambda s: states.append(s.payload.to_bytes())
    )
    arm = ZenohArm(gateway, ARM, owner=key)
    try:
        assert ARM in _wait_arm(gateway)
        deployment.take_served()
        assert arm.acquire() == key
        arm.reset("open", 0)
        arm.actuate(deployment.u)
        arm.describe()
        arm.read_pose()
        arm.joint_state()
        with pytest.raises(NotSupportedError):  # served: the planar arm has no camera
            arm.capture()
        arm.stop()
        truth = list(
            gateway.get(
                f"hyreach/arm/{ARM}/{TRUTH_VERB}",
                payload=pack_truth_request("apple"),
                timeout=3.0,
            )
        )
        assert [unpack(r.ok.payload.to_bytes())[0] for r in truth if r.ok] == ["truth"]
        assert arm.release(wait_s=1.0)
        assert set(deployment.take_served()) == set(ALL_VERBS)
        deadline = time.monotonic() + 3.0  # the arm's state publications reach the gateway
        while not states and time.monotonic() < deadline:
            time.sleep(0.05)
        assert states and unpack(states[-1])[0] == "arm_state"
    finally:
        sub.undeclare()
        token.undeclare()
        arm.close()
        gateway.close()
