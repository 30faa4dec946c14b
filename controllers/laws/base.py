"""The base class of every control law: what the closed loop calls, and nothing else.

A law implements ``velocity_list`` (Python floats, the loop's fast path) or ``velocity``
(ndarrays), or both; the other one is derived. ``set_time`` and ``report`` default to no-ops,
so the loop calls them on every controller. Numpy only.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["Controller"]


class Controller:
    """A resolved-rate law: actuator velocities from the measured state and the reference.

    Subclasses override ``velocity_list`` or ``velocity`` (at least one: checked by
    ``register_law``), and ``set_time``/``report`` when they need them. A controller is the
    only stateful object of the analytic side (e.g. counters, a plan's cursor).

    Class attribute ``name`` is the registry name (set by ``register_law``).
    """

    __slots__ = ()

    name: str = ""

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
        self,
        q: Sequence[float],
        x: Sequence[float],
        x_ref: Sequence[float],
        xdot_ref: Sequence[float] | None = None,
    ) -> list[float]:
        """``velocity`` on Python floats: q of 4, x and x_ref of 3 -> qdot [m/s], 4 floats."""
        xd = None if xdot_ref is None else np.asarray(xdot_ref, dtype=float)
        return self.velocity(np.asarray(q, float), np.asarray(x, float),
                             np.asarray(x_ref, float), xd).tolist()  # fmt: skip

    def set_time(self, t: float) -> None:
        """Called by the loop before each ``velocity_list`` with the simulated time t [s]."""

    def report(self) -> dict[str, Any] | None:
        """What the controller reports about its run (plain data for summary.json), or None."""
        return None
