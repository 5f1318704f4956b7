"""Zenoh credentials and config files in `ZenohSettings`: off by default, read from the
environment by the gateway and the worker commands alike, the password never shown (repr,
JSON, validation errors), and a JSON5 config file under the settings. The deployment's router
refusing and admitting them: tests/docker/test_zenoh_acl.py."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from pydantic import ValidationError

from clients.cli.main import build_parser
from clients.cli.worker_commands import _settings
from server.settings import GatewaySettings
from workers.runtime.session import AUTH_ENV, ZenohSettings, auth_from_env

SECRET = "s3cret-Passw0rd-xyz"


def _usrpwd(settings: ZenohSettings) -> dict[str, object]:
    return dict(json.loads(settings.zenoh_config().get_json("transport/auth/usrpwd")))


@pytest.fixture(autouse=True)
def _no_auth_env(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in AUTH_ENV.values():
        monkeypatch.delenv(name, raising=False)


def test_no_credentials_by_default() -> None:
    s = ZenohSettings()
    assert s.user is None and s.password is None and s.password_file is None
    assert s.config_file is None
    assert _usrpwd(s) == {"user": None, "password": None, "dictionary_file": None}
    assert auth_from_env() == {}


def test_the_password_is_given_to_zenoh_and_shown_nowhere(tmp_path: Path) -> None:
    s = ZenohSettings(mode="client", user="gateway", password=SECRET)
    assert _usrpwd(s)["user"] == "gateway" and _usrpwd(s)["password"] == SECRET
    assert SECRET not in repr(s) and SECRET not in str(s) and SECRET not in s.model_dump_json()
    path = tmp_path / "gateway.password"
    path.write_text(f"{SECRET}\n")  # as a secret file: one line
    from_file = ZenohSettings(mode="client", user="gateway", password_file=path)
    assert _usrpwd(from_file)["password"] == SECRET
    assert SECRET not in repr(from_file) and SECRET not in from_file.model_dump_json()


@pytest.mark.parametrize(
    "kwargs",
    [{"user": "gateway"}, {"password": SECRET}, {"password_file": "/x"}, {"user": ""}],
    ids=["user-only", "password-only", "file-only", "empty-user"],
)
def test_credentials_must_be_whole(kwargs: dict[str, str]) -> None:
    with pytest.raises(ValidationError) as err:
        ZenohSettings(**kwargs)
    assert SECRET not in str(err.value)


def test_password_and_file_together_are_refused_without_showing_it(tmp_path: Path) -> None:
    with pytest.raises(ValidationError, match="not both") as err:
        ZenohSettings(user="u", password=SECRET, password_file=tmp_path / "p")
    assert SECRET not in str(err.value)


def test_a_missing_or_empty_password_file_fails_at_open(tmp_path: Path) -> None:
    missing = ZenohSettings(user="u", password_file=tmp_path / "absent")
    with pytest.raises(ValueError, match="absent"):
        missing.zenoh_config()
    (tmp_path / "empty").write_text("\n")
    with pytest.raises(ValueError, match="is empty"):
        ZenohSettings(user="u", password_file=tmp_path / "empty").zenoh_config()


def test_a_config_file_lies_under_the_settings(tmp_path: Path) -> None:
    path = tmp_path / "zenoh.json5"
    path.write_text(
        "// TLS, timeouts, ...: whatever the settings do not say\n"
        '{ mode: "peer", connect: { endpoints: ["tcp/10.0.0.1:7447"] },\n'
        "  transport: { link: { tx: { lease: 4321 } } } }\n"
    )
    s = ZenohSettings(mode="client", connect=("tcp/zenoh:7447",), config_file=path)
    c = s.zenoh_config()
    assert json.loads(c.get_json("transport/link/tx/lease")) == 4321  # from the file
    assert json.loads(c.get_json("mode")) == "client"  # the settings win
    assert json.loads(c.get_json("connect/endpoints")) == ["tcp/zenoh:7447"]


def test_the_gateway_and_the_worker_commands_read_the_same_environment(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    path = tmp_path / "pw"
    path.write_text(SECRET)
    monkeypatch.setenv("HYREACH_API_KEY", "test-key-0123456789")
    monkeypatch.setenv("HYREACH_ZENOH__USER", "control")
    monkeypatch.setenv("HYREACH_ZENOH__PASSWORD_FILE", str(path))
    gateway = GatewaySettings().zenoh
    worker = _settings(build_parser().parse_args(["worker", "control", "--mode", "client"]))
    live = _settings(build_parser().parse_args(["live", "control", "--mode", "client"]))
    for s in (gateway, worker, live):
        assert s.user == "control" and s.password_file == path
        assert _usrpwd(s)["password"] == SECRET
    monkeypatch.delenv("HYREACH_ZENOH__PASSWORD_FILE")
    monkeypatch.setenv("HYREACH_ZENOH__PASSWORD", SECRET)
    assert auth_from_env() == {"user": "control", "password": SECRET}
    gateway = GatewaySettings().zenoh
    assert _usrpwd(gateway)["password"] == SECRET and SECRET not in repr(gateway)


def test_a_bad_credential_environment_fails_without_showing_the_password(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("HYREACH_API_KEY", "test-key-0123456789")
    monkeypatch.setenv("HYREACH_ZENOH__PASSWORD", SECRET)  # no user
    with pytest.raises(ValidationError, match="needs a user") as err:
        GatewaySettings()
    assert SECRET not in str(err.value)
    with pytest.raises(ValidationError) as err:
        _settings(build_parser().parse_args(["worker", "planning"]))
    assert SECRET not in str(err.value)
