"""The package's one exception hierarchy (import-light: no MuJoCo)."""

from __future__ import annotations

__all__ = [
    "ConfigError",
    "InadmissibleError",
    "SimulationError",
    "TensegrityError",
]


class TensegrityError(Exception):
    """Base of every error this project raises on purpose."""


class ConfigError(TensegrityError, ValueError):
    """A parameter or scenario value is unknown, mistyped or out of range.

    The message names the file (when there is one), the key, the value and the allowed range.
    """


class InadmissibleError(TensegrityError, ValueError):
    """A configuration violates a joint limit, a spring range or a taut-cable condition."""


class SimulationError(TensegrityError, RuntimeError):
    """The physics diverged, warned, or flipped to the mirror equilibrium branch."""
