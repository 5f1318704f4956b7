"""The README's demo reach, end to end: `make demo` runs `hyreach serve --scene clutter --reach
"the red apple"` (scene seed 0); the same reach through a real stack (uvicorn gateway, zenoh on
loopback, each worker its own process, the PyBullet arm) must end DONE with the true tip within
2 cm of the apple and the apple in view (SR@2cm, scored from the simulator's truth, which no
stage reads)."""

from __future__ import annotations

import time
from collections.abc import Iterator

import httpx
import pytest

from server.stack import Stack
from tests.server.conftest import HEADERS, running_stack

pytestmark = [pytest.mark.timeout(420), pytest.mark.slow]


@pytest.fixture(scope="module")
def stack(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Stack]:
    # as `hyreach serve` starts it: one worker of each kind
    with running_stack(
        tmp_path_factory.mktemp("demo"), 1, 1, 1, scene="clutter", expose_truth=True
    ) as st:
        yield st


def test_the_demo_reach_ends_done_and_the_truth_agrees(stack: Stack) -> None:
    body = {
        "goal": "the red apple",
        "scene": "clutter",
        "seed": 0,
        "options": {"score_object": "red apple"},
    }
    with httpx.Client(base_url=stack.spec.url, headers=HEADERS, timeout=20) as http:
        r = http.post("/reach", json=body)
        assert r.status_code == 202, r.text
        job_id = r.json()["id"]
        deadline = time.time() + 360
        job = http.get(f"/reach/{job_id}").json()
        while job["state"] not in ("DONE", "FAILED", "CANCELLED") and time.time() < deadline:
            time.sleep(2.0)
            job = http.get(f"/reach/{job_id}").json()
    result = job.get("result") or {}
    assert job["state"] == "DONE", (job["state"], result.get("reason"))
    assert result["reached"]
    assert result["sr_2cm"], result  # truth: within 2 cm of the apple's surface, in view
    assert result["trans_err_cm"] is not None and result["trans_err_cm"] <= 2.0
    assert result["rigid_contacts"] == 0, result
