"""The gateway's one settings object, read from the environment (prefix `HYREACH_`).

Nested fields use `__`: `HYREACH_ZENOH__CONNECT='["tcp/router:7447"]'`. The API key has no
default: a gateway without one refuses to start (deployment fails fast)."""

from __future__ import annotations

from pathlib import Path

from pydantic import BaseModel, ConfigDict, Field, SecretStr
from pydantic_settings import BaseSettings, SettingsConfigDict

from workers.runtime.session import ZenohSettings


class StageTimeouts(BaseModel):
    """Longest wait for one worker call, seconds; no job ever waits longer on a worker
    (environment: HYREACH_TIMEOUTS__<NAME>)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    viewpoints: float = Field(120.0, gt=0, description="next-best views on a busy machine")
    reconstruct: float = Field(180.0, gt=0)
    detect: float = Field(60.0, gt=0)
    plan_margin: float = Field(20.0, gt=0, description="added to the planner's time budget")
    arm_motion: float = Field(60.0, gt=0)
    arm_query: float = Field(10.0, gt=0)
    execute: float = Field(600.0, gt=0, description="one whole closed-loop execution")
    job: float = Field(1800.0, gt=0, description="a whole reach, every stage included")


class GatewaySettings(BaseSettings):
    """Everything the gateway needs; see the module docstring for the environment names."""

    model_config = SettingsConfigDict(
        env_prefix="HYREACH_",
        env_nested_delimiter="__",
        frozen=True,
        extra="ignore",
        hide_input_in_errors=True,  # errors never show the API key or the zenoh password
    )

    api_key: SecretStr = Field(min_length=8, description="required on every route but health")
    db_path: Path = Path("out/gateway/hyreach.db")
    max_body_bytes: int = Field(16 * 1024, ge=256, le=1024 * 1024)
    header_timeout_s: float = Field(
        5.0, gt=0, le=120, description="a request's headers must be in by then, or it is dropped"
    )
    body_timeout_s: float = Field(
        10.0, gt=0, le=600, description="longest wait for the next part of a body (then 408)"
    )
    max_queued_per_arm: int = Field(8, ge=1, le=1000)
    page_limit_max: int = Field(200, ge=1)
    zenoh: ZenohSettings = Field(default_factory=ZenohSettings)
    embed_hub: str | None = Field(
        None, description="zenoh endpoint the gateway listens on as the hub (embedded default)"
    )
    timeouts: StageTimeouts = Field(default_factory=StageTimeouts)
    ws_ping_s: float = Field(20.0, gt=0)
    operator_page: bool = Field(True, description="serve the operator's page at / and /ui")
    cors_origins: tuple[str, ...] = Field(
        (), description="other origins whose pages may call this gateway (CORS); none by default"
    )
