"""`Stack` children log JSON lines to `<log_dir>/<name>.jsonl` (they get `HYREACH_LOG_DIR`),
afresh with each stack; the supervisor logs starting and stopping them."""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from server.stack import Stack, StackSpec
from tests.server.conftest import KEY, free_port
from workers.runtime import logs


@pytest.fixture()
def supervisor_log(tmp_path: Path) -> Iterator[Path]:
    root = logging.getLogger()
    level = root.level
    out = tmp_path / "serve.jsonl"
    handlers = logs.configure_logging("serve", log_file=out, console=False)
    yield out
    for h in handlers:
        root.removeHandler(h)
        h.close()
    root.setLevel(level)


def _lines(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    return [json.loads(ln) for ln in path.read_text().splitlines() if ln.strip()]


def test_a_child_writes_its_json_lines_under_the_logs_folder(
    tmp_path: Path, supervisor_log: Path
) -> None:
    spec = StackSpec(api_key=KEY, hub_port=free_port(), log_dir=tmp_path / "logs")
    spec.log_dir.mkdir()
    stale = spec.log_dir / "hub.jsonl"
    stale.write_text('{"msg": "from the last stack"}\n')
    st = Stack(spec)
    p = st._spawn("hub", ["-m", "clients.cli.main", "zenoh-hub", "--listen", spec.endpoint])
    try:
        t0 = time.time()
        while not any(ln["msg"] == "hub.up" for ln in _lines(stale)) and time.time() - t0 < 20:
            assert p.popen.poll() is None, p.log.read_text()
            time.sleep(0.1)
    finally:
        st.stop()
    hub = _lines(stale)
    assert [ln["msg"] for ln in hub] == ["hub.up", "hub.down"], hub  # the stale line is gone
    assert hub[0]["role"] == "hub" and hub[0]["pid"] == p.popen.pid
    assert hub[0]["listen"] == spec.endpoint
    assert "hub.up" not in p.log.read_text()  # the JSON lines are not in its output log
    sup = _lines(supervisor_log)
    started = [ln for ln in sup if ln["msg"] == "child.started"]
    assert started and started[0]["child"] == "hub" and started[0]["child_pid"] == p.popen.pid
    assert started[0]["pid"] != p.popen.pid  # the line's own pid is the supervisor's
    assert sup[-1]["msg"] == "stack.stopped" and sup[-1]["children"] == ["hub"]
