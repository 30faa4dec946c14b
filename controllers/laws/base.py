"""The base class of every control law: what the closed loop calls, and nothing else.

A law is built from the robot and its frozen settings, ``cls(params, settings, **inputs)``
(``settings``: its ``LawSettings``, None for the defaults; ``inputs``: what is not a scenario
key, e.g. a plan's arrays). It implements ``velocity_list`` (Python floats, the loop's fast
path) or ``velocity`` (ndarrays), or both; the other one is derived. ``set_time`` and
``report`` default to no-ops, so the loop calls them on every controller. Numpy only.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from controllers.errors import ConfigError
from controllers.laws.settings import LawSettings
from controllers.model.params import Params
from controllers.model.stack import Stack

__all__ = ["Controller", "Floats"]

Floats = Sequence[float]
"""A short sequence of Python floats (q of 4, a pose of 3): the per-tick arguments."""


class Controller:
    """A resolved-rate law: actuator velocities from the measured state and the reference.

    Subclasses override ``velocity_list`` or ``velocity`` (at least one: checked by
    ``register_law``), and ``set_time``/``report`` when they need them; an ``__init__`` of
    their own takes ``(params, settings=None, **inputs)`` and calls this one first. A
    controller is the only stateful object of the analytic side (e.g. counters, a plan's
    cursor).

    Args:
        params: Robot parameters.
        settings: The law's settings, an instance of ``settings_class`` (None: its defaults);
            ``settings.check_params(params)`` runs here.

    Raises:
        ConfigError: params is not a ``Params``, the settings are of another class, or they do
            not fit the robot.

    Class attributes ``name`` (the registry name) and ``settings_class`` (the law's settings
    class) are set by ``register_law``.
    """

    __slots__ = ("_params", "_settings")

    name: ClassVar[str] = ""
    settings_class: ClassVar[type[LawSettings]] = LawSettings
    supports_stacks: ClassVar[bool] = False
    """Whether the law runs any stack of crosses (``controllers.model.stack.Stack``); the
    others take the paper's ``Params`` only (``registry.stack_refusal`` says which do)."""

    def __init__(self, params: Params, settings: LawSettings | None = None) -> None:
        if isinstance(params, Stack):
            if not self.supports_stacks:
                raise ConfigError(f"{type(self).__name__} is defined for the paper's "
                                  f"two-stage robot only, not a {params.label()}")  # fmt: skip
        elif not isinstance(params, Params):
            raise ConfigError(f"params = {params!r}: expected a Params or a Stack")
        cls = self.settings_class
        if settings is None:
            settings = cls()
        elif not isinstance(settings, cls):
            raise ConfigError(
                f"{type(self).__name__}: settings = {settings!r}: expected a {cls.__name__}"
            )
        settings.check_params(params)
        self._params = params
        self._settings = settings

    @property
    def params(self) -> Params:
        """Robot parameters."""
        return self._params

    @property
    def settings(self) -> LawSettings:
        """The law's settings, as given (frozen)."""
        return self._settings

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self._settings!r})"

    @classmethod
    def defines_velocity(cls) -> bool:
        """Whether the class overrides ``velocity_list`` or ``velocity`` (checked when a law
        is registered: the two defaults call each other)."""
        return cls.velocity is not Controller.velocity or (
            cls.velocity_list is not Controller.velocity_list
        )

    def velocity(
        self,
        q: np.ndarray,
        x: np.ndarray,
        x_ref: np.ndarray,
        xdot_ref: np.ndarray | None = None,
    ) -> np.ndarray:
        """Actuator velocity command qdot [m/s], shape (4,).

        Args:
            q: Measured actuator lengths [m], shape (4,).
            x: Measured (fed-back) pose [x, y, phi] ([m], [m], [rad]), shape (3,).
            x_ref: Reference pose, same units, shape (3,).
            xdot_ref: Its time derivative ([m/s], [m/s], [rad/s]), shape (3,), or None.
        """
        return np.array(
            self.velocity_list(
                np.asarray(q, dtype=float).tolist(),
                np.asarray(x, dtype=float).tolist(),
                np.asarray(x_ref, dtype=float).tolist(),
                None if xdot_ref is None else np.asarray(xdot_ref, dtype=float).tolist(),
            )
        )

    def velocity_list(
        self, q: Floats, x: Floats, x_ref: Floats, xdot_ref: Floats | None = None
    ) -> list[float]:
        """``velocity`` on Python floats: q of 4, x and x_ref of 3 -> qdot [m/s], 4 floats.

        Args:
            q: Measured actuator lengths [m], 4 floats.
            x: Measured (fed-back) pose ([m], [m], [rad]), 3 floats.
            x_ref: Reference pose ([m], [m], [rad]), 3 floats.
            xdot_ref: Reference velocity ([m/s], [m/s], [rad/s]), 3 floats, or None (a law
                with feed-forward needs it).

        Returns:
            qdot [m/s], 4 floats.
        """
        xd = None if xdot_ref is None else np.asarray(xdot_ref, dtype=float)
        return self.velocity(np.asarray(q, float), np.asarray(x, float),
                             np.asarray(x_ref, float), xd).tolist()  # fmt: skip

    def set_time(self, t: float) -> None:
        """Called by the loop before each ``velocity_list`` with the simulated time t [s]."""

    def report(self) -> dict[str, Any] | None:
        """What the controller reports about its run (plain data for summary.json), or None."""
        return None
