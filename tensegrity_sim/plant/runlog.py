"""The run log: the columns of timeseries.csv, named once, and what a run produced.

Every reader and writer of a run's time series goes through the names here (``GROUPS``,
``COLUMNS``, ``column``, ``group``), never through column positions.
"""

from __future__ import annotations

from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np

from controllers.model.kinematics import SPRING_NAMES

__all__ = [
    "ACTUATORS",
    "COLUMNS",
    "DERIVED",
    "GROUPS",
    "LOGGED",
    "N_LOGGED",
    "RunLog",
    "column",
    "group",
]

ACTUATORS = ("b1", "b2", "c1", "c2")


def _per(prefix: str, names: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(f"{prefix}_{n}" for n in names)


# The columns of timeseries.csv in file order, SI units (README), by group.
GROUPS = MappingProxyType(
    {
        "t": ("t",),  # [s]
        "pose": ("x", "y", "phi"),  # the true pose [m, m, rad]
        "ref": ("x_ref", "y_ref", "phi_ref"),  # the reference x*
        "R0_ref": ("R0_ref",),  # the reference tool distance [m]
        "feedback": ("x_fb", "y_fb", "phi_fb"),  # the pose fed back
        "q": _per("rho", ACTUATORS),  # measured actuator lengths [m]
        "cmd": _per("cmd", ACTUATORS),  # set-points applied from t on [m]
        "qdot": _per("qdot", ACTUATORS),  # the controller's qdot [m/s]
        "sat": _per("sat", ACTUATORS),  # 1 where the set-point was clipped
        "cable_tension": ("tension_c1", "tension_c2"),  # cable pulls [N]
        "bar_tension": ("tension_b1", "tension_b2"),  # bar forces, tension positive [N]
        "spring": _per("spring", SPRING_NAMES),  # equivalent spring lengths [m]
        "h": ("h",),  # the scenario's secondary cost
        "rcm_error": ("radius_error", "angle_error", "axis_error"),  # [m, rad, rad]
    }
)
# Groups written by the loop tick by tick (the leading columns), and computed after the run.
LOGGED = ("t", "pose", "ref", "R0_ref", "feedback", "q", "cmd", "qdot", "sat")
DERIVED = ("cable_tension", "bar_tension", "spring", "h", "rcm_error")
COLUMNS = tuple(c for cols in GROUPS.values() for c in cols)
_INDEX = {c: i for i, c in enumerate(COLUMNS)}
_SLICES = {g: slice(_INDEX[c[0]], _INDEX[c[-1]] + 1) for g, c in GROUPS.items()}
N_LOGGED = _SLICES[LOGGED[-1]].stop  # LOGGED + DERIVED is GROUPS (tests/test_runlog.py)


def column(data: np.ndarray, name: str) -> np.ndarray:
    """One column of a time series by name (a view), shape (n,).

    Args:
        data: Rows of timeseries.csv, shape (n, len(COLUMNS)).
        name: A name of ``COLUMNS``.
    """
    return data[:, _INDEX[name]]


def group(data: np.ndarray, name: str) -> np.ndarray:
    """A group of columns by name (a view), shape (n, len(GROUPS[name])).

    Args:
        data: Rows of timeseries.csv, shape (n, len(COLUMNS)).
        name: A key of ``GROUPS``.
    """
    return data[:, _SLICES[name]]


class RunLog(NamedTuple):
    """What a run produced.

    Attributes:
        data: Time series at the control rate, shape (n, len(COLUMNS)), SI units.
        states: Replay states [t, qpos...] at the control rate, shape (n, 1 + nq).
        status: ``"ok"``, ``"failed"`` (diverged: warning, NaN, flip) or ``"interrupted"``.
        error: The failure message, or None.
        wall_time: Wall time of the loop [s].
        q0: Initial configuration [m], shape (4,).
        controller_report: What the controller reports about itself (e.g. ``sns``: ticks
            where the task was infeasible and scaled, and when), or None.
        plan: The summary of the law's preparation (``global_plan``: its plan's cost integral,
            minimum margin), or None.
    """

    data: np.ndarray
    states: np.ndarray
    status: str
    error: str | None
    wall_time: float
    q0: np.ndarray
    controller_report: dict[str, Any] | None = None
    plan: dict[str, Any] | None = None

    def column(self, name: str) -> np.ndarray:
        """``column(self.data, name)``, shape (n,)."""
        return self.data[:, _INDEX[name]]

    def group(self, name: str) -> np.ndarray:
        """``group(self.data, name)``, shape (n, k)."""
        return self.data[:, _SLICES[name]]
