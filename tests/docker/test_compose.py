"""docker/docker-compose.yml, checked for structure (no Docker engine runs here): the services,
their images or builds, environment, ports, health checks and start order, that every
HyReach command in it parses as a `hyreach` command, and that the router runs the deployment's
zenoh config (docker/zenoh/router.json5) and every service logs in as its own identity
(test_zenoh_acl.py checks what the config lets each do)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import yaml

from clients.cli.main import build_parser
from tests.docker.conftest import IDENTITIES, MAKE_CREDENTIALS, ROUTER_CONFIG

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


def _router_config() -> dict[str, Any]:
    import zenoh

    config = zenoh.Config.from_file(str(ROUTER_CONFIG))
    return {k: json.loads(config.get_json(k)) for k in ("mode", "listen", "transport")}


def test_router_image_and_health(compose: dict[str, Any]) -> None:
    z = compose["services"]["zenoh"]
    assert z["image"].startswith("eclipse/zenoh:")
    path = z["command"][z["command"].index("-c") + 1]  # the deployment's config, mounted
    assert f"./zenoh/{ROUTER_CONFIG.name}:{path}:ro" in z["volumes"]
    assert (COMPOSE.parent / "zenoh" / ROUTER_CONFIG.name).resolve() == ROUTER_CONFIG
    router = _router_config()
    assert router["mode"] == "router"
    assert router["listen"]["endpoints"] == ["tcp/0.0.0.0:7447"]
    assert "7447:7447" in z["ports"]
    # the REST API (its health check) on the container's loopback only: never on the network
    assert z["command"][z["command"].index("--rest-http-port") + 1] == "127.0.0.1:8000"
    assert z["healthcheck"]["test"][0] == "CMD"
    assert "127.0.0.1:8000" in " ".join(z["healthcheck"]["test"])
    # the credentials dictionary: a secret, from the directory compose requires to be named
    users = router["transport"]["auth"]["usrpwd"]["dictionary_file"]
    assert z["secrets"] == ["zenoh_users"] and users == "/run/secrets/zenoh_users"
    assert compose["secrets"]["zenoh_users"]["file"].startswith("${HYREACH_ZENOH_SECRETS:?")


def test_every_service_logs_in_as_its_own_identity(compose: dict[str, Any]) -> None:
    """Each HyReach service: its user name, its password as a secret (a file compose mounts
    from the credentials directory it requires), and the same identities in the router's
    access control and the credentials script."""
    import zenoh

    acl = json.loads(zenoh.Config.from_file(str(ROUTER_CONFIG)).get_json("access_control"))
    assert acl["enabled"] is True and acl["default_permission"] == "deny"
    subjects = {n for s in acl["subjects"] for n in s["usernames"]}
    script = MAKE_CREDENTIALS.read_text()
    assert f'IDENTITIES="{" ".join(IDENTITIES)}"' in script
    for name in ("gateway", *WORKERS):
        svc = compose["services"][name]
        env = svc["environment"]
        user = env["HYREACH_ZENOH__USER"]
        assert user == name and user in IDENTITIES and user in subjects, name
        secret = f"zenoh_{user}"
        assert svc["secrets"] == [secret], name
        assert env["HYREACH_ZENOH__PASSWORD_FILE"] == f"/run/secrets/{secret}", name
        assert "HYREACH_ZENOH__PASSWORD" not in env, name  # never in the environment
        path = compose["secrets"][secret]["file"]
        assert path.startswith("${HYREACH_ZENOH_SECRETS:?") and path.endswith(
            f"}}/{user}.password"
        ), path
    assert subjects == set(IDENTITIES)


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
    s = GatewaySettings()
    assert s.zenoh.mode == "client" and s.zenoh.connect == ("tcp/zenoh:7447",)
    assert s.zenoh.user == "gateway"
    assert str(s.zenoh.password_file) == "/run/secrets/zenoh_gateway"
    assert str(s.db_path) == "/data/hyreach.db"


@pytest.mark.parametrize("name", WORKERS)
def test_worker_commands_parse(
    monkeypatch: pytest.MonkeyPatch, compose: dict[str, Any], name: str
) -> None:
    from clients.cli.worker_commands import _settings

    svc = compose["services"][name]
    cmd = [c.replace("${HYREACH_SCENE:-clutter}", "clutter") for c in svc["command"]]
    assert cmd[0] == "hyreach"
    args = build_parser().parse_args(cmd[1:])
    assert args.kind == name and args.mode == "client" and args.connect == ["tcp/zenoh:7447"]
    health = build_parser().parse_args(svc["healthcheck"]["test"][2:])
    assert health.kind == name and health.id == args.id
    for k, v in svc["environment"].items():  # the worker and its health check log in
        monkeypatch.setenv(k, str(v))
    for parsed in (args, health):
        settings = _settings(parsed)
        assert settings.user == name
        assert str(settings.password_file) == f"/run/secrets/zenoh_{name}"


def test_the_arm_serves_a_mounted_scenes_directory(
    monkeypatch: pytest.MonkeyPatch, compose: dict[str, Any]
) -> None:
    """The arm's HYREACH_SCENES_DIR is a read-only volume, by default docker/scenes/ (in the
    repository), which the arm's own settings read as its scenes directory."""
    from clients.cli.worker_commands import scene_catalog
    from sim_backend.scenes import SCENES_DIR_ENV, scenes_dirs_from_env

    arm = compose["services"]["arm"]
    inside = arm["environment"][SCENES_DIR_ENV]
    mounts = [v.rsplit(":", 2) for v in arm["volumes"]]  # HOST:CONTAINER:MODE
    assert ["${HYREACH_SCENES_HOST_DIR:-./scenes}", inside, "ro"] in mounts, arm["volumes"]
    assert (COMPOSE.parent / "scenes").is_dir()  # the default: mounted as it is
    for name in ("gateway", "perception", "planning", "control"):
        assert SCENES_DIR_ENV not in compose["services"][name]["environment"], name
    monkeypatch.setenv(SCENES_DIR_ENV, inside)
    assert scenes_dirs_from_env() == (Path(inside),)
    monkeypatch.setenv(SCENES_DIR_ENV, str(COMPOSE.parent / "scenes"))  # as mounted there
    assert scene_catalog(None).dirs == ((COMPOSE.parent / "scenes"),)


def test_gateway_command_is_the_server_module(compose: dict[str, Any]) -> None:
    cmd = compose["services"]["gateway"]["command"]
    assert cmd[:3] == ["python", "-m", "server"] and "0.0.0.0" in cmd
    from server.__main__ import main  # noqa: F401  (importable)
