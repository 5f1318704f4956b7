"""`hyreach serve --scene FILE`: a bad file is one line naming the file and the field before
anything starts; a good one is copied for the arm node and sent by its stem, so the reach is
accepted and the arm resets into it (a real `hyreach serve` process tree with a rigid-only arm,
stub liveliness tokens standing in for the other workers). `hyreach reach --scene FILE` says
how a file reaches an arm instead of failing validation."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
import zenoh

from clients.cli.main import main
from sim_backend.scenes import builtin_scene_path
from workers.runtime.node import token_key
from workers.runtime.session import ZenohSettings

ROOT = Path(__file__).resolve().parents[2]
KEY = "test-key-0123456789"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _scene(path: Path, radius: float = 0.035) -> Path:
    """The built-in `open` scene with only its red apple (of `radius`)."""
    data = yaml.safe_load(builtin_scene_path("open").read_text())
    data["goals"] = [g for g in data["goals"] if g["name"] == "red apple"]
    data["goals"][0]["shape"]["radius"] = radius
    data["randomization"] = {}
    path.write_text(yaml.safe_dump(data))
    return path


def test_a_bad_scene_file_is_one_line_before_anything_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = _scene(tmp_path / "bad.yaml", radius=-0.01)
    logs = tmp_path / "logs"
    argv = ["serve", "--scene", str(bad), "--reach", "the red apple", "--logs", str(logs)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err, err
    assert err.startswith(f"hyreach: error: {bad}: invalid scene (1 problem): ")
    assert "goals[0].shape.radius: expected greater than 0" in err
    assert not logs.exists()  # no process was started
    assert main(["serve", "--scene", str(tmp_path / "none.yaml"), "--logs", str(logs)]) == 2
    assert "none.yaml: scene file not found" in capsys.readouterr().err


def test_reach_names_a_scene(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["reach", "the red apple", "--scene", str(tmp_path / "x.yaml")]) == 2
    err = capsys.readouterr().err
    assert "a reach names a scene" in err and "hyreach serve --scene FILE" in err
    assert main(["reach", "the red apple", "--scene", "a b"]) == 2
    assert "a scene name is [A-Za-z0-9_-]" in capsys.readouterr().err


@pytest.mark.timeout(240)
def test_serve_sends_a_scene_files_stem(tmp_path: Path) -> None:
    (tmp_path / "user").mkdir()
    mine = _scene(tmp_path / "user" / "my_scene.yaml")
    port, hub = _free_port(), _free_port()
    # perception, planning and control: liveliness tokens only (they serve nothing), on a
    # peer that connects to the hub as soon as `hyreach serve` starts it
    config = ZenohSettings(connect=(f"tcp/127.0.0.1:{hub}",)).zenoh_config()
    config.insert_json5("connect/retry", json.dumps({"period_init_ms": 100, "period_max_ms": 200}))
    stubs = zenoh.open(config)
    tokens = [
        stubs.liveliness().declare_token(token_key(k, "stub"))
        for k in ("perception", "planning", "control")
    ]
    env = {**os.environ, "HOME": str(tmp_path), "HYREACH_API_KEY": KEY}
    env.pop("HYREACH_ZENOH__LISTEN", None)
    env["HYREACH_TIMEOUTS__VIEWPOINTS"] = "5"  # (the stub perception answers nothing)
    cmd = [
        *(sys.executable, "-m", "clients.cli.main", "serve", "--scene", str(mine)),
        *("--reach", "the red apple", "--json", "--out", str(tmp_path / "out")),
        *("--port", str(port), "--hub-port", str(hub), "--db", str(tmp_path / "jobs.db")),
        *("--logs", str(tmp_path / "logs"), "--backend", "rigid-only"),
        *("--perception", "0", "--planning", "0", "--control", "0"),
    ]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        out, err = proc.communicate(timeout=200)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.communicate(timeout=30)
        for t in tokens:
            t.undeclare()
        stubs.close()
    assert proc.returncode == 1, err  # accepted, then FAILED at the stub perception
    summary = json.loads(out)
    assert summary["state"] == "FAILED" and "perception" in summary["reason"], summary
    staged = tmp_path / "logs" / "scenes" / "my_scene.yaml"
    assert staged.read_bytes() == mine.read_bytes()
    events = [json.loads(x) for x in (Path(summary["saved"]) / "events.jsonl").open()]
    resets = [e["data"] for e in events if e["type"] == "arm_reset"]
    assert resets and resets[0]["scene"] == "my_scene"
