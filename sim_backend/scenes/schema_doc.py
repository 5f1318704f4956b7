"""The scene file format as a JSON Schema document (`docs/scene.schema.json`).

Regenerate with `python -m sim_backend.scenes.schema_doc docs/scene.schema.json`; a test keeps
the committed document equal to what `Scene.model_json_schema()` gives.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from hyreach.scene.schema import Scene

SCHEMA_ID = "https://hyreach.invalid/scene.schema.json"


def json_schema_text() -> str:
    """The scene JSON Schema (draft 2020-12, as pydantic writes it), as stable text."""
    schema = {"$schema": "https://json-schema.org/draft/2020-12/schema", "$id": SCHEMA_ID}
    schema.update(Scene.model_json_schema())
    return json.dumps(schema, indent=2, sort_keys=True) + "\n"


def write_json_schema(path: Path | str) -> Path:
    """Write the scene JSON Schema to `path` (parent folders created) and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json_schema_text(), encoding="utf-8")
    return path


if __name__ == "__main__":
    print(write_json_schema(sys.argv[1] if len(sys.argv) > 1 else "docs/scene.schema.json"))
