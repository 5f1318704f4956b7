"""Every event the gateway emits is a type the event schema accepts: an event type missing
from `server.schemas.EventType` fails its job with a validation error the moment it is
emitted, so each `emit("<type>", ...)` in the server's code is checked here."""

from __future__ import annotations

import ast
from pathlib import Path
from typing import get_args

from server.schemas import EventType

SERVER = Path(__file__).resolve().parents[2] / "server"


def _emitted() -> dict[str, list[str]]:
    """Event type -> where it is emitted (file:line), for every `*.emit("type", ...)`."""
    out: dict[str, list[str]] = {}
    for path in sorted(SERVER.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if (
                isinstance(node, ast.Call)
                and isinstance(node.func, ast.Attribute)
                and node.func.attr == "emit"
                and node.args
                and isinstance(node.args[0], ast.Constant)
                and isinstance(node.args[0].value, str)
            ):
                out.setdefault(node.args[0].value, []).append(f"{path.name}:{node.lineno}")
    return out


def test_every_emitted_event_type_is_in_the_schema():
    emitted = _emitted()
    assert {"state", "plan", "final_check", "correcting"} <= set(emitted)  # the scan finds them
    unknown = {t: where for t, where in emitted.items() if t not in get_args(EventType)}
    assert not unknown, f"emitted but not in server.schemas.EventType: {unknown}"
