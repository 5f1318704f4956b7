"""Zenoh session settings. The embedded default is peers on loopback: workers and the gateway
connect to a hub endpoint on 127.0.0.1 (the gateway, or `hyreach zenoh-hub`, listens there)
and listen on 127.0.0.1 only (zenoh's own default is every interface); with docker-compose
the same settings point at a `zenohd` router."""

from __future__ import annotations

import json
import os
from typing import Literal

import zenoh
from pydantic import BaseModel, ConfigDict, Field, field_validator

DEFAULT_HUB = "tcp/127.0.0.1:7447"
LOOPBACK_LISTEN = "tcp/127.0.0.1:0"
LISTEN_ENV = "HYREACH_ZENOH__LISTEN"


class ZenohSettings(BaseModel):
    """How to join the HyReach zenoh network."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    mode: Literal["peer", "client", "router"] = "peer"
    connect: tuple[str, ...] = (DEFAULT_HUB,)
    listen: tuple[str, ...] | None = Field(
        None,
        description=f"None: {LOOPBACK_LISTEN} for a peer or router (loopback only, any port), "
        "nothing for a client; () listens nowhere",
    )
    multicast_scouting: bool = Field(False, description="off: loopback setups connect explicitly")

    @field_validator("connect", "listen")
    @classmethod
    def _endpoints(cls, v: tuple[str, ...] | None) -> tuple[str, ...] | None:
        for e in v or ():
            if "/" not in e:
                raise ValueError(f"endpoint {e!r} must look like tcp/HOST:PORT")
        return v

    def zenoh_config(self) -> zenoh.Config:
        c = zenoh.Config()
        c.insert_json5("mode", json.dumps(self.mode))
        c.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast_scouting))
        if self.connect:
            c.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
        c.insert_json5("listen/endpoints", json.dumps(list(self.listen_endpoints())))
        return c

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


def open_session(settings: ZenohSettings | None = None) -> zenoh.Session:
    """Open a zenoh session with the given settings (default: a loopback peer)."""
    return zenoh.open((settings or ZenohSettings()).zenoh_config())


def hub_settings(endpoint: str = DEFAULT_HUB) -> ZenohSettings:
    """Settings for the hub that the loopback peers connect to: a router listening there."""
    return ZenohSettings(mode="router", connect=(), listen=(endpoint,))
