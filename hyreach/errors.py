"""The HyReach exception tree: every error a person can act on derives from `HyReachError`."""

from __future__ import annotations


class HyReachError(Exception):
    """Root of all HyReach errors."""


class ConfigError(HyReachError):
    """A setting, arm description or scene file is invalid; the message names what and where."""


class SceneError(ConfigError):
    """A scene file or built-in scene name could not be loaded."""


class LimitError(HyReachError):
    """A command is malformed (wrong shape, not finite) and cannot be clipped into limits."""


class SelfCollisionError(LimitError):
    """A commanded configuration would make the arm collide with itself; the message names the
    colliding parts."""


class BackendError(HyReachError):
    """An arm backend failed or was used out of its lifecycle (e.g. before `reset`)."""


class NotSupportedError(BackendError):
    """The backend does not offer this capability (e.g. `capture` on the planar backend)."""


class CalibrationError(HyReachError):
    """A calibration could not be fitted from the samples given."""
