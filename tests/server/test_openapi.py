"""openapi/openapi.json is what the app generates: regenerate with `hyreach openapi`."""

from pathlib import Path

from server.openapi_doc import openapi_text

DOC = Path(__file__).resolve().parents[2] / "openapi" / "openapi.json"


def test_committed_openapi_matches_the_app() -> None:
    assert DOC.exists(), "run `hyreach openapi`"
    assert DOC.read_text() == openapi_text(), "openapi/openapi.json drifted: run `hyreach openapi`"


def test_the_document_covers_the_routes() -> None:
    import json

    paths = json.loads(DOC.read_text())["paths"]
    assert {"/reach", "/reach/{job_id}", "/arms/{arm_id}/stop", "/workers", "/healthz"} <= set(
        paths
    )
    assert "202" in paths["/reach"]["post"]["responses"]
