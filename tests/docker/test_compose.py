"""docker/docker-compose.yml, checked for structure (no Docker engine runs here): the services,
their images or builds, environment, ports, health checks and start order, and that every
HyReach command in it parses as a `hyreach` command."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from clients.cli.main import build_parser

ROOT = Path(__file__).resolve().parents[2]
COMPOSE = ROOT / "docker" / "docker-compose.yml"
WORKERS = ("arm", "perception", "planning", "control")


@pytest.fixture(scope="module")
def compose() -> dict[str, Any]:
    data = yaml.safe_load(COMPOSE.read_text())
    assert isinstance(data, dict)
    return data


def test_services(compose: dict[str, Any]) -> None:
    assert set(compose["services"]) == {"zenoh", "gateway", *WORKERS}


def test_router_image_and_health(compose: dict[str, Any]) -> None:
    z = compose["services"]["zenoh"]
    assert z["image"].startswith("eclipse/zenoh:")
    assert "tcp/0.0.0.0:7447" in z["command"]
    assert "7447:7447" in z["ports"]
    assert z["healthcheck"]["test"][0] == "CMD"


def test_hyreach_services_build_the_image_and_wait_for_the_router(compose: dict[str, Any]) -> None:
    dockerfile = ROOT / compose["services"]["gateway"]["build"]["dockerfile"]
    for name in ("gateway", *WORKERS):
        svc = compose["services"][name]
        assert svc["build"]["context"] == ".."
        assert (COMPOSE.parent / svc["build"]["context"] / svc["build"]["dockerfile"]).exists()
        assert svc["depends_on"]["zenoh"]["condition"] == "service_healthy", name
        hc = svc["healthcheck"]
        assert hc["test"][0] == "CMD" and hc["retries"] >= 3, name
    assert dockerfile.exists()
    assert compose["services"]["control"]["depends_on"]["arm"]["condition"] == "service_healthy"


def test_gateway_settings_by_environment(compose: dict[str, Any]) -> None:
    gw = compose["services"]["gateway"]
    env = gw["environment"]
    assert env["HYREACH_API_KEY"].startswith("${HYREACH_API_KEY:?")  # required: fails fast
    assert env["HYREACH_ZENOH__CONNECT"] == '["tcp/zenoh:7447"]'
    assert env["HYREACH_ZENOH__MODE"] == "client"
    assert "8000:8000" in gw["ports"]
    assert any(v.endswith(":/data") for v in gw["volumes"])


def test_gateway_reads_compose_environment(
    monkeypatch: pytest.MonkeyPatch, compose: dict[str, Any]
) -> None:
    from server.settings import GatewaySettings

    env = dict(compose["services"]["gateway"]["environment"])
    env["HYREACH_API_KEY"] = "compose-key-123"
    for k, v in env.items():
        monkeypatch.setenv(k, str(v))
    s = GatewaySettings()  # type: ignore[call-arg]
    assert s.zenoh.mode == "client" and s.zenoh.connect == ("tcp/zenoh:7447",)
    assert str(s.db_path) == "/data/hyreach.db"


@pytest.mark.parametrize("name", WORKERS)
def test_worker_commands_parse(compose: dict[str, Any], name: str) -> None:
    svc = compose["services"][name]
    cmd = [c.replace("${HYREACH_SCENE:-clutter}", "clutter") for c in svc["command"]]
    assert cmd[0] == "hyreach"
    args = build_parser().parse_args(cmd[1:])
    assert args.kind == name and args.mode == "client" and args.connect == ["tcp/zenoh:7447"]
    health = build_parser().parse_args(svc["healthcheck"]["test"][2:])
    assert health.kind == name and health.id == args.id


def test_gateway_command_is_the_server_module(compose: dict[str, Any]) -> None:
    cmd = compose["services"]["gateway"]["command"]
    assert cmd[:3] == ["python", "-m", "server"] and "0.0.0.0" in cmd
    from server.__main__ import main  # noqa: F401  (importable)
