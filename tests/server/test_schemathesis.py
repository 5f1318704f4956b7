"""Property-based API testing: schemathesis generates requests from the OpenAPI document
(valid and invalid, with and without the key) and checks that none gets a server error and
that responses conform to the schema. Bounded: a few examples per operation."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, settings
from schemathesis.specs.openapi.checks import negative_data_rejection

from server.app import create_app
from server.settings import GatewaySettings
from tests.server.conftest import HEADERS, KEY, free_port, stub_workers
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
schema = schemathesis.openapi.from_asgi("/openapi.json", APP, headers=HEADERS)  # keyed too


@pytest.fixture(scope="module", autouse=True)
def running_app() -> Iterator[None]:
    # the lifespan (store, zenoh session, job manager), and a stand-in worker of each kind
    with stub_workers(HUB), TestClient(APP):
        yield
    HUB.close()


@schema.parametrize()
@settings(max_examples=8, deadline=None, suppress_health_check=list(HealthCheck))
def test_no_server_errors(case: schemathesis.Case) -> None:
    # every check but negative_data_rejection: it counts an unknown query parameter, which
    # the routes ignore, as invalid data accepted
    case.call_and_validate(headers=HEADERS, excluded_checks=[negative_data_rejection])
