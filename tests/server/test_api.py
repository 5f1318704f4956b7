"""REST routes: the key on every route but health (the API document and its pages too),
clear 4xx for bad input (a goal with a word the query reader does not know: 422 at once, naming
it, nothing stored), bounded bodies (chunked ones too), idempotency, paging, a full queue
429 with Retry-After; jobs on an arm that is not live end FAILED with that reason; without a
live worker of every kind a reach needs, /readyz and POST /reach are 503 naming it."""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh
from fastapi.testclient import TestClient

from server.app import create_app
from server.settings import GatewaySettings
from tests.server.conftest import HEADERS, KEY, wait_workers
from workers.runtime.session import ZenohSettings

ROUTES = [
    ("post", "/reach", {"goal": "the red apple"}),
    ("get", "/reach", None),
    ("get", "/reach/" + "0" * 32, None),
    ("delete", "/reach/" + "0" * 32, None),
    ("get", "/reach/" + "0" * 32 + "/artifacts", None),
    ("post", "/arms/arm0/stop", None),
    ("get", "/workers", None),
    ("get", "/metrics", None),
]


def wait_final(client: TestClient, job_id: str, timeout: float = 20.0) -> dict:
    t0 = time.time()
    while time.time() - t0 < timeout:
        job = client.get(f"/reach/{job_id}", headers=HEADERS).json()
        if job["state"] in ("DONE", "FAILED", "CANCELLED"):
            return job
        time.sleep(0.05)
    raise AssertionError(f"job {job_id} did not end")


@pytest.mark.parametrize(("method", "path", "body"), ROUTES)
def test_every_route_needs_the_key(client: TestClient, method: str, path: str, body) -> None:
    r = client.request(method, path, json=body)
    assert r.status_code == 401
    r = client.request(method, path, json=body, headers={"X-API-Key": "wrong-key-000"})
    assert r.status_code == 401


def test_health_needs_no_key(client: TestClient) -> None:
    assert client.get("/healthz").json()["status"] == "ok"
    r = client.get("/readyz")
    assert r.status_code == 200 and r.json()["checks"]["store"]


@pytest.mark.parametrize(
    "body",
    [
        {},
        {"goal": ""},
        {"goal": "   "},
        {"goal": "x" * 201},
        {"goal": "apple\u0000"},
        {"goal": "apple", "arm_id": "../etc"},
        {"goal": "apple", "options": {"tau": -1}},
        {"goal": "apple", "options": {"method": "teleport"}},
        {"goal": "apple", "options": {"time_budget": 0}},
        {"goal": "apple", "unknown": 1},
        [],
        "text",
    ],
)
def test_bad_reach_requests_are_422(client: TestClient, body) -> None:
    r = client.post("/reach", json=body, headers=HEADERS)
    assert r.status_code == 422, r.text
    assert "detail" in r.json()


@pytest.mark.parametrize(
    ("goal", "words"),
    [("the flurb", ["'flurb'"]), ("the red flurb next to the zorks", ["'flurb'", "'zorks'"])],
)
def test_a_goal_with_an_unknown_word_is_422_at_once_naming_it(
    client: TestClient, goal: str, words: list[str]
) -> None:
    t0 = time.monotonic()
    r = client.post("/reach", json={"goal": goal, "arm_id": "nobody"}, headers=HEADERS)
    took = time.monotonic() - t0
    assert r.status_code == 422, r.text
    assert took < 2.0
    (err,) = r.json()["detail"]
    assert err["loc"] == ["body", "goal"] and err["type"] == "unknown_words"
    assert all(w in err["msg"] for w in words), err["msg"]
    assert "apple" in err["msg"] and "mug" in err["msg"]  # what it does know
    assert client.get("/reach", headers=HEADERS).json()["total"] == 0  # nothing stored
    assert "hyreach_jobs_submitted_total 0.0" in client.get("/metrics", headers=HEADERS).text


def test_a_goal_naming_no_object_or_colour_is_422(client: TestClient) -> None:
    r = client.post("/reach", json={"goal": "the left one"}, headers=HEADERS)
    assert r.status_code == 422, r.text
    (err,) = r.json()["detail"]
    assert err["type"] == "unreadable_goal" and "names no object or colour" in err["msg"]
    assert client.get("/reach", headers=HEADERS).json()["total"] == 0


@pytest.mark.parametrize(
    "goal", ["the red apple behind the leaves", "the red one", "a blue block, top left"]
)
def test_known_phrases_and_colour_shape_descriptions_are_accepted(
    client: TestClient, goal: str
) -> None:
    r = client.post("/reach", json={"goal": goal, "arm_id": "nobody"}, headers=HEADERS)
    assert r.status_code == 202, r.text
    listed = client.get("/reach", headers=HEADERS).json()["items"]
    assert [j["request"]["goal"] for j in listed] == [goal]


def test_malformed_json_and_bad_paths_are_4xx(client: TestClient) -> None:
    r = client.post(
        "/reach", content=b"{not json", headers={**HEADERS, "content-type": "application/json"}
    )
    assert r.status_code == 422
    assert client.get("/reach/nothex", headers=HEADERS).status_code == 422
    assert client.get("/reach/" + "a" * 32, headers=HEADERS).status_code == 404
    assert client.get("/reach?limit=0", headers=HEADERS).status_code == 422
    assert client.get("/reach?offset=-1", headers=HEADERS).status_code == 422
    assert client.get("/reach?state=BOGUS", headers=HEADERS).status_code == 422
    assert client.post("/arms/a%2Fb/stop", headers=HEADERS).status_code in (404, 422)


def test_bodies_are_bounded(client: TestClient) -> None:
    big = {"goal": "apple", "pad": "x" * 40_000}
    r = client.post("/reach", json=big, headers=HEADERS)
    assert r.status_code == 413


def test_chunked_bodies_are_bounded(client: TestClient) -> None:
    def chunks() -> Iterator[bytes]:  # no Content-Length: Transfer-Encoding chunked
        yield b'{"goal": "apple", "pad": "'
        for _ in range(40):
            yield b"x" * 1000
        yield b'"}'

    headers = {**HEADERS, "content-type": "application/json"}
    r = client.post("/reach", content=chunks(), headers=headers)
    assert r.status_code == 413, r.text
    assert "bytes" in r.json()["detail"]


def test_reach_on_an_absent_arm_fails_clearly(client: TestClient) -> None:
    r = client.post("/reach", json={"goal": "the red apple", "arm_id": "nobody"}, headers=HEADERS)
    assert r.status_code == 202
    job = r.json()
    assert r.headers["location"] == job["url"] == f"/reach/{job['id']}"
    final = wait_final(client, job["id"])
    assert final["state"] == "FAILED"
    assert "not live" in final["reason"]


def test_idempotency_key_returns_the_same_job(client: TestClient) -> None:
    body = {"goal": "apple", "arm_id": "nobody", "options": {"idempotency_key": "k-1"}}
    a = client.post("/reach", json=body, headers=HEADERS)
    b = client.post("/reach", json=body, headers=HEADERS)
    assert a.status_code == 202 and b.status_code == 200
    assert a.json()["id"] == b.json()["id"]
    other = {**body, "goal": "banana"}
    assert client.post("/reach", json=other, headers=HEADERS).status_code == 409


def test_paging_and_cancel(client: TestClient) -> None:
    goals = ["apple", "the pear", "a blue mug", "the red one", "green block, top left"]
    ids = [
        client.post("/reach", json={"goal": g, "arm_id": "nobody"}, headers=HEADERS).json()["id"]
        for g in goals
    ]
    for i in ids:
        wait_final(client, i)
    page = client.get("/reach?limit=2&offset=1", headers=HEADERS).json()
    assert page["total"] >= 5 and len(page["items"]) == 2 and page["limit"] == 2
    assert page["items"][0]["id"] == ids[-2]  # newest first
    failed = client.get("/reach?state=FAILED", headers=HEADERS).json()
    assert {j["id"] for j in failed["items"]} >= set(ids)
    # cancelling an ended job returns it unchanged
    r = client.delete(f"/reach/{ids[0]}", headers=HEADERS)
    assert r.status_code == 200 and r.json()["state"] == "FAILED"


def test_workers_and_metrics(client: TestClient) -> None:
    w = client.get("/workers", headers=HEADERS).json()["workers"]
    assert set(w) >= {"perception", "planning", "control", "arm"}
    client.post("/reach", json={"goal": "apple", "arm_id": "nobody"}, headers=HEADERS)
    text = client.get("/metrics", headers=HEADERS).text
    assert "hyreach_jobs_submitted_total" in text and "hyreach_http_requests_total" in text


def test_stop_on_an_idle_arm(client: TestClient) -> None:
    r = client.post("/arms/stub/stop", headers=HEADERS)  # live (its token), serving nothing
    assert r.status_code == 200
    assert r.json() == {
        "arm_id": "stub",
        "job_id": None,
        "control_workers_stopped": 0,
        "arm_stopped": False,
    }


def test_stop_on_an_unknown_arm_is_404(client: TestClient) -> None:
    r = client.post("/arms/ghost/stop", headers=HEADERS)
    assert r.status_code == 404
    assert "ghost" in r.json()["detail"]


def test_a_full_queue_is_429_with_retry_after(
    tmp_path: Path, hub: tuple[zenoh.Session, ZenohSettings], stubs: dict
) -> None:
    settings = GatewaySettings(
        api_key=KEY, db_path=tmp_path / "q.db", zenoh=hub[1], max_queued_per_arm=1
    )
    with TestClient(create_app(settings)) as c:
        wait_workers(c)
        lock = c.app.state.gateway.manager._arm_locks["nobody"]  # type: ignore[attr-defined]
        c.portal.call(lock.acquire)  # type: ignore[union-attr]  # the arm is busy
        try:
            body = {"goal": "apple", "arm_id": "nobody"}
            assert c.post("/reach", json=body, headers=HEADERS).status_code == 202  # waits
            r = c.post("/reach", json=body, headers=HEADERS)
            assert r.status_code == 429
            assert int(r.headers["retry-after"]) > 0
            assert "nobody" in r.json()["detail"]
        finally:
            c.portal.call(lock.release)  # type: ignore[union-attr]


def test_readyz_and_reach_name_a_missing_worker_kind(client: TestClient, stubs: dict) -> None:
    assert client.get("/readyz").status_code == 200
    stubs.pop("planning").undeclare()
    t0 = time.time()
    while client.get("/readyz").status_code == 200 and time.time() - t0 < 10:
        time.sleep(0.05)
    r = client.get("/readyz")
    assert r.status_code == 503
    assert r.json()["missing"] == ["planning"] and not r.json()["checks"]["workers.planning"]
    r = client.post("/reach", json={"goal": "apple"}, headers=HEADERS)
    assert r.status_code == 503 and "planning" in r.json()["detail"]
    assert int(r.headers["retry-after"]) > 0
    assert client.get("/reach", headers=HEADERS).json()["total"] == 0  # no job, no motion


@pytest.mark.parametrize("path", ["/docs", "/redoc", "/openapi.json", "/docs/oauth2-redirect"])
def test_the_api_document_is_not_open(client: TestClient, path: str) -> None:
    assert client.get(path).status_code in (401, 404)


def test_the_api_document_with_the_key(client: TestClient) -> None:
    r = client.get("/openapi.json", headers=HEADERS)
    assert r.status_code == 200
    assert r.json() == client.app.openapi()  # type: ignore[attr-defined]
