"""Backend configurations chosen by their `type` key, and a factory that imports each backend
only when it is asked for (a planar-only install never loads PyBullet, a sim-only install never
needs a vendor SDK)."""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Field, TypeAdapter, ValidationError

from hyreach.errors import ConfigError
from sim_backend.config import PyBulletConfig, RigidOnlyConfig
from sim_backend.hardware.settings import HardwareConfig
from sim_backend.planar.config import PlanarConfig
from sim_backend.protocol import ArmBackend

AnyBackendConfig = PyBulletConfig | RigidOnlyConfig | PlanarConfig | HardwareConfig
BackendConfig = Annotated[AnyBackendConfig, Field(discriminator="type")]
BACKEND_TYPES = ("pybullet", "rigid-only", "planar", "hardware")

_adapter: TypeAdapter[Any] = TypeAdapter(BackendConfig)


def parse_backend_config(data: dict[str, Any]) -> AnyBackendConfig:
    """Validate a backend configuration mapping; errors name the field and what was expected.
    The hardware backend has required settings (its devices): load them with
    `sim_backend.hardware.load_hardware_config`."""
    try:
        config: AnyBackendConfig = _adapter.validate_python(data)
        return config
    except ValidationError as exc:
        lines = [
            f"{'.'.join(str(p) for p in e['loc']) or '<root>'}: {e['msg']}" for e in exc.errors()
        ]
        raise ConfigError(
            f"invalid backend config (type must be one of {', '.join(BACKEND_TYPES)}): "
            + "; ".join(lines)
        ) from None


def make_backend(config: AnyBackendConfig | dict[str, Any] | str) -> ArmBackend:
    """Build a backend from its config, a config mapping, or just a type name."""
    if isinstance(config, str):
        config = parse_backend_config({"type": config})
    elif isinstance(config, dict):
        config = parse_backend_config(config)
    if isinstance(config, HardwareConfig):
        from sim_backend.hardware.arm import HardwareArm

        return HardwareArm(config)
    if isinstance(config, PlanarConfig):
        from sim_backend.planar.backend import PlanarBackend

        return PlanarBackend(config)
    from sim_backend.pybullet.backend import PyBulletArm

    return PyBulletArm(config)
