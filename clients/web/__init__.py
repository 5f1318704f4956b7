"""The operator's page: static files (`static/`) the gateway serves at `/` (see
`server.operator_page`); its code is plain ES modules, with three.js vendored."""

from pathlib import Path

STATIC = Path(__file__).parent / "static"
