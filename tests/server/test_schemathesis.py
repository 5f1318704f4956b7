"""Property-based API testing: schemathesis generates requests from the OpenAPI document
(valid and invalid, with and without the key) and checks that none gets a server error and
that responses conform to the schema. Bounded: a few examples per operation. A schema-valid
goal may still be refused (422 on body.goal) when the query reader cannot read it, which JSON
Schema cannot say: such a refusal passes only when the reader does refuse that goal."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, settings
from schemathesis.specs.openapi.checks import negative_data_rejection, positive_data_acceptance

from server.app import create_app
from server.settings import GatewaySettings
from tests.server.conftest import HEADERS, KEY, free_port, stub_workers
from workers.perception.detection.query import QueryError, read_known_query
from workers.runtime.session import ZenohSettings, hub_settings, open_session


def _app():
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    hub = open_session(hub_settings(endpoint))
    db = Path(__import__("tempfile").mkdtemp()) / "jobs.db"
    app = create_app(
        GatewaySettings(api_key=KEY, db_path=db, zenoh=ZenohSettings(connect=(endpoint,)))
    )
    return app, hub


APP, HUB = _app()
schema = schemathesis.openapi.from_asgi("/openapi.json", APP, headers=dict(HEADERS))  # keyed too


@pytest.fixture(scope="module", autouse=True)
def running_app() -> Iterator[None]:
    # the lifespan (store, zenoh session, job manager), and a stand-in worker of each kind
    with stub_workers(HUB), TestClient(APP):
        yield
    HUB.close()


def _goal_refused(response: Any, case: schemathesis.Case) -> bool:
    """A 422 on body.goal alone, for a goal the query reader does refuse."""
    if response.status_code != 422 or case.path != "/reach" or not isinstance(case.body, dict):
        return False
    errors = json.loads(response.content)["detail"]
    if [e["loc"] for e in errors] != [["body", "goal"]]:
        return False
    goal = case.body.get("goal")
    if not isinstance(goal, str):
        return False
    try:
        read_known_query(goal.strip())
    except QueryError as exc:
        return bool(errors[0]["msg"] == str(exc))
    return False


def valid_data_accepted(ctx: Any, response: Any, case: schemathesis.Case) -> bool | None:
    """`positive_data_acceptance`, but for a goal the query reader refuses (see the module)."""
    if _goal_refused(response, case):
        return None
    return positive_data_acceptance(ctx, response, case)


@schema.parametrize()
@settings(max_examples=8, deadline=None, suppress_health_check=list(HealthCheck))
def test_no_server_errors(case: schemathesis.Case) -> None:
    # every check but negative_data_rejection: it counts an unknown query parameter, which
    # the routes ignore, as invalid data accepted
    case.call_and_validate(
        headers=dict(HEADERS),  # a copy: the client adds its own headers to the mapping
        additional_checks=[valid_data_accepted],
        excluded_checks=[negative_data_rejection, positive_data_acceptance],
    )
