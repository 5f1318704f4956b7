"""WS /reach/{id}/events: the key (close 1008 without it), `after` validated before the
handshake (400 naming it), replay after=N exactly, then live events after the replay, nothing
lost and nothing twice, closing (1000) after `final` or at once when the job has ended and
nothing is left to send."""

from __future__ import annotations

import base64

import pytest
from fastapi.testclient import TestClient
from starlette.testclient import WebSocketDenialResponse
from starlette.websockets import WebSocketDisconnect

from server.schemas import JobState, ReachRequest
from tests.server.conftest import HEADERS, ws_headers

JOB = "e" * 32


@pytest.fixture()
def job(client: TestClient) -> str:
    gw = client.app.state.gateway  # type: ignore[attr-defined]
    gw.store.create(JOB, ReachRequest(goal="apple"))
    for i in range(10):
        gw.store.append_event(JOB, "view", {"index": i})
    return JOB


def test_no_key_closes_with_policy_violation(client: TestClient, job: str) -> None:
    for url, headers in [
        (f"/reach/{job}/events", {}),
        (f"/reach/{job}/events", {"X-API-Key": "no"}),
    ]:
        with (
            client.websocket_connect(url, headers=headers) as ws,
            pytest.raises(WebSocketDisconnect) as err,
        ):
            ws.receive_json()
        assert err.value.code == 1008


def test_unknown_job(client: TestClient, job: str) -> None:
    with client.websocket_connect(f"/reach/{'f' * 32}/events", headers=ws_headers()) as ws:
        with pytest.raises(WebSocketDisconnect) as err:
            ws.receive_json()
        assert err.value.code == 4404


@pytest.mark.parametrize("after", ["-3", "abc", "1.5", "99999999999999999999999", str(2**63)])
def test_bad_after_is_400_before_the_handshake(client: TestClient, job: str, after: str) -> None:
    with (
        pytest.raises(WebSocketDenialResponse) as err,
        client.websocket_connect(f"/reach/{job}/events?after={after}", headers=ws_headers()),
    ):
        pass
    assert err.value.status_code == 400
    assert "after" in err.value.json()["detail"]


@pytest.mark.timeout(30)
@pytest.mark.parametrize("after", [11, 12, 2**63 - 1])
def test_an_ended_job_closes_when_nothing_is_left(client: TestClient, job: str, after: int) -> None:
    gw = client.app.state.gateway  # type: ignore[attr-defined]
    gw.store.set_state(job, JobState.FAILED, "test")
    client.portal.call(gw.bus.publish, job, "final", {"state": "FAILED"})  # type: ignore[union-attr]
    with client.websocket_connect(f"/reach/{job}/events?after={after}", headers=ws_headers()) as ws:
        with pytest.raises(WebSocketDisconnect) as err:
            ws.receive_json()
        assert err.value.code == 1000


@pytest.mark.parametrize("after", [0, 1, 4, 9, 10])
def test_replay_after_n_then_live(client: TestClient, job: str, after: int) -> None:
    gw = client.app.state.gateway  # type: ignore[attr-defined]
    key = {"api_key": HEADERS["X-API-Key"]}
    with client.websocket_connect(
        f"/reach/{job}/events?after={after}&api_key={key['api_key']}"
    ) as ws:
        replayed = [ws.receive_json() for _ in range(10 - after)]
        assert [e["seq"] for e in replayed] == list(range(after + 1, 11))
        # live events, published on the gateway's loop, follow without gap or repeat
        for i in range(3):
            client.portal.call(gw.bus.publish, job, "waypoint", {"index": i})  # type: ignore[union-attr]
        client.portal.call(gw.bus.publish, job, "final", {"state": "DONE"})  # type: ignore[union-attr]
        live = [ws.receive_json() for _ in range(4)]
        assert [e["seq"] for e in live] == [11, 12, 13, 14]
        assert live[-1]["type"] == "final"
        with pytest.raises(WebSocketDisconnect) as err:
            ws.receive_json()
        assert err.value.code == 1000
    # reconnecting after the final event replays only what is missing, then closes
    with client.websocket_connect(f"/reach/{job}/events?after=12", headers=ws_headers()) as ws:
        assert [ws.receive_json()["seq"] for _ in range(2)] == [13, 14]
        with pytest.raises(WebSocketDisconnect):
            ws.receive_json()


def _key_protocol(key: str) -> str:
    return "hyreach.key." + base64.urlsafe_b64encode(key.encode()).decode().rstrip("=")


def test_a_browser_sends_the_key_as_a_subprotocol(client: TestClient, job: str) -> None:
    """The page's way (a browser cannot set headers): `hyreach` and `hyreach.key.<b64url>`;
    the gateway answers with `hyreach` and never echoes the key."""
    offered = ["hyreach", _key_protocol(HEADERS["X-API-Key"])]
    with client.websocket_connect(f"/reach/{job}/events?after=7", subprotocols=offered) as ws:
        assert ws.accepted_subprotocol == "hyreach"
        assert [ws.receive_json()["seq"] for _ in range(3)] == [8, 9, 10]


@pytest.mark.parametrize(
    "protocol", [_key_protocol("wrong-key-123"), "hyreach.key.%%%", "hyreach.key."]
)
def test_a_wrong_or_garbled_key_subprotocol_is_refused(
    client: TestClient, job: str, protocol: str
) -> None:
    with (
        client.websocket_connect(f"/reach/{job}/events", subprotocols=["hyreach", protocol]) as ws,
        pytest.raises(WebSocketDisconnect) as err,
    ):
        ws.receive_json()
    assert err.value.code == 1008
