"""Zenoh session settings. The embedded default is peers on loopback: workers and the gateway
connect to a hub endpoint on 127.0.0.1 (the gateway, or `hyreach zenoh-hub`, listens there);
with docker-compose the same settings point at a `zenohd` router."""

from __future__ import annotations

import json
from typing import Literal

import zenoh
from pydantic import BaseModel, ConfigDict, Field, field_validator

DEFAULT_HUB = "tcp/127.0.0.1:7447"


class ZenohSettings(BaseModel):
    """How to join the HyReach zenoh network."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    mode: Literal["peer", "client", "router"] = "peer"
    connect: tuple[str, ...] = (DEFAULT_HUB,)
    listen: tuple[str, ...] = ()
    multicast_scouting: bool = Field(False, description="off: loopback setups connect explicitly")

    @field_validator("connect", "listen")
    @classmethod
    def _endpoints(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        for e in v:
            if "/" not in e:
                raise ValueError(f"endpoint {e!r} must look like tcp/HOST:PORT")
        return v

    def zenoh_config(self) -> zenoh.Config:
        c = zenoh.Config()
        c.insert_json5("mode", json.dumps(self.mode))
        c.insert_json5("scouting/multicast/enabled", json.dumps(self.multicast_scouting))
        if self.connect:
            c.insert_json5("connect/endpoints", json.dumps(list(self.connect)))
        if self.listen:
            c.insert_json5("listen/endpoints", json.dumps(list(self.listen)))
        return c


def open_session(settings: ZenohSettings | None = None) -> zenoh.Session:
    """Open a zenoh session with the given settings (default: a loopback peer)."""
    return zenoh.open((settings or ZenohSettings()).zenoh_config())


def hub_settings(endpoint: str = DEFAULT_HUB) -> ZenohSettings:
    """Settings for the hub that the loopback peers connect to: a router listening there."""
    return ZenohSettings(mode="router", connect=(), listen=(endpoint,))
