"""REST routes: the key on every route but health, clear 4xx for bad input, bounded bodies,
idempotency, paging; jobs on an arm that is not live end FAILED with that reason."""

from __future__ import annotations

import time

import pytest
from fastapi.testclient import TestClient

from tests.server.conftest import HEADERS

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
    ids = [
        client.post("/reach", json={"goal": f"g{i}", "arm_id": "nobody"}, headers=HEADERS).json()[
            "id"
        ]
        for i in range(5)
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
    r = client.post("/arms/arm9/stop", headers=HEADERS)
    assert r.status_code == 200
    assert r.json() == {
        "arm_id": "arm9",
        "job_id": None,
        "control_workers_stopped": 0,
        "arm_stopped": False,
    }
