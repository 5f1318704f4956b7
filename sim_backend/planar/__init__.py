"""The planar pymunk backend: the UR5e's three parallel joints plus in-plane soft bending.

`PlanarConfig` is pure pydantic; `PlanarBackend` (and with it pymunk) is imported lazily, on
first use, so that building configs never needs the physics engine.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from sim_backend.planar.config import PlanarConfig

if TYPE_CHECKING:
    from sim_backend.planar.backend import PlanarBackend

__all__ = ["PlanarBackend", "PlanarConfig"]


def __getattr__(name: str) -> Any:
    if name == "PlanarBackend":
        from sim_backend.planar.backend import PlanarBackend

        return PlanarBackend
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
