"""The OpenAPI document of the gateway as committed in openapi/openapi.json (stable text:
sorted keys, two-space indent, trailing newline)."""

from __future__ import annotations

import json

from server.app import create_app
from server.settings import GatewaySettings


def openapi_text() -> str:
    app = create_app(GatewaySettings(api_key="openapi-placeholder", db_path=":memory:"))
    return json.dumps(app.openapi(), indent=2, sort_keys=True) + "\n"
