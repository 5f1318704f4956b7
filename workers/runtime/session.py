"""Zenoh session settings. The embedded default is peers on loopback: workers and the gateway
connect to a hub endpoint on 127.0.0.1 (the gateway, or `hyreach zenoh-hub`, listens there)
and listen on 127.0.0.1 only (zenoh's own default is every interface); with docker-compose
the same settings point at a `zenohd` router, and each process logs in to it with its own
user name and password (`user`, `password_file`; docs/ZENOH.md, "Deployment: authentication
and access control"). Defaults: no credentials, no config file."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Literal

import zenoh
from pydantic import BaseModel, ConfigDict, Field, SecretStr, field_validator, model_validator

DEFAULT_HUB = "tcp/127.0.0.1:7447"
LOOPBACK_LISTEN = "tcp/127.0.0.1:0"
LISTEN_ENV = "HYREACH_ZENOH__LISTEN"
# the credential settings' environment names: the gateway's (GatewaySettings, nested `__`),
# read by the worker commands too (`auth_from_env`), so one environment serves every process
AUTH_ENV = {
    "user": "HYREACH_ZENOH__USER",
    "password": "HYREACH_ZENOH__PASSWORD",
    "password_file": "HYREACH_ZENOH__PASSWORD_FILE",
    "config_file": "HYREACH_ZENOH__CONFIG_FILE",
}


class ZenohSettings(BaseModel):
    """How to join the HyReach zenoh network."""

    # no input in validation errors: it may hold the password
    model_config = ConfigDict(frozen=True, extra="forbid", hide_input_in_errors=True)

    mode: Literal["peer", "client", "router"] = "peer"
    connect: tuple[str, ...] = (DEFAULT_HUB,)
    listen: tuple[str, ...] | None = Field(
        None,
        description=f"None: {LOOPBACK_LISTEN} for a peer or router (loopback only, any port), "
        "nothing for a client; () listens nowhere",
    )
    multicast_scouting: bool = Field(False, description="off: loopback setups connect explicitly")
    user: str | None = Field(
        None, min_length=1, description="zenoh user name (user/password authentication)"
    )
    password: SecretStr | None = Field(None, description="the user's password (never logged)")
    password_file: Path | None = Field(
        None, description="a file holding the user's password (a container secret)"
    )
    config_file: Path | None = Field(
        None,
        description="a zenoh JSON5 config file the settings above are applied over (TLS, ...)",
    )

    @field_validator("connect", "listen")
    @classmethod
    def _endpoints(cls, v: tuple[str, ...] | None) -> tuple[str, ...] | None:
        for e in v or ():
            if "/" not in e:
                raise ValueError(f"endpoint {e!r} must look like tcp/HOST:PORT")
        return v

    @model_validator(mode="after")
    def _credentials(self) -> ZenohSettings:
        if self.password is not None and self.password_file is not None:
            raise ValueError("give the zenoh password or a password file, not both")
        has_password = self.password is not None or self.password_file is not None
        if self.user is not None and not has_password:
            raise ValueError("a zenoh user needs a password (password or password_file)")
        if self.user is None and has_password:
            raise ValueError("a zenoh password needs a user")
        return self

    def zenoh_config(self) -> zenoh.Config:
        """The zenoh config: `config_file` (if any) with these settings applied over it. It
        holds the password in clear: never print or log it."""
        c = zenoh.Config.from_file(str(self.config_file)) if self.config_file else zenoh.Config()
        c.insert_json5("mode", json.dumps(self.mode))
        c.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast_scouting))
        if self.connect:
            c.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
        c.insert_json5("listen/endpoints", json.dumps(list(self.listen_endpoints())))
        if self.user is not None:
            c.insert_json5("transport/auth/usrpwd/user", json.dumps(self.user))
            c.insert_json5("transport/auth/usrpwd/password", json.dumps(self._password()))
        return c

    def _password(self) -> str:
        if self.password is not None:
            return self.password.get_secret_value()
        assert self.password_file is not None  # the validator: a user has one of the two
        try:
            value = self.password_file.read_text().strip()
        except OSError as e:
            raise ValueError(f"zenoh password file {self.password_file}: {e.strerror}") from e
        if not value:
            raise ValueError(f"zenoh password file {self.password_file} is empty")
        return value

    def listen_endpoints(self) -> tuple[str, ...]:
        """Where this session listens: `listen`, or loopback only when unset."""
        if self.listen is not None:
            return self.listen
        return () if self.mode == "client" else (LOOPBACK_LISTEN,)


def listen_from_env() -> tuple[str, ...] | None:
    """`HYREACH_ZENOH__LISTEN` (a JSON list of endpoints, the gateway's setting), or None."""
    raw = os.environ.get(LISTEN_ENV)
    if raw is None or not raw.strip():
        return None
    try:
        value = json.loads(raw)
    except json.JSONDecodeError as e:
        raise ValueError(f"{LISTEN_ENV} must be a JSON list of endpoints, got {raw!r}") from e
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ValueError(f"{LISTEN_ENV} must be a JSON list of endpoints, got {raw!r}")
    return tuple(value)


def auth_from_env() -> dict[str, Any]:
    """The credential settings (`user`, `password`, `password_file`, `config_file`) set in the
    environment (`AUTH_ENV`: the names the gateway reads), as `ZenohSettings` keywords; the
    unset or empty ones are left out."""
    return {k: v for k, name in AUTH_ENV.items() if (v := os.environ.get(name, "").strip())}


def open_session(settings: ZenohSettings | None = None) -> zenoh.Session:
    """Open a zenoh session with the given settings (default: a loopback peer)."""
    return zenoh.open((settings or ZenohSettings()).zenoh_config())


def hub_settings(endpoint: str = DEFAULT_HUB) -> ZenohSettings:
    """Settings for the hub that the loopback peers connect to: a router listening there."""
    return ZenohSettings(mode="router", connect=(), listen=(endpoint,))
