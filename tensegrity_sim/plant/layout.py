"""The columns of a robot's run log: the paper's (``tensegrity_sim.plant.runlog``), or a
stack's with its actuators' and springs' indexed names.

A stack's log has the paper's groups in the paper's order (``runlog.GROUPS``, ``LOGGED`` then
``DERIVED``), each per-actuator group over the stack's 2N actuators (``rho_stage3_cable_2``,
``cmd_...``, ``qdot_...``, ``sat_...``), the cable and bar tensions over its cables and bars
(``tension_stage2_cable_1``, ``tension_stage1_bar_2``), the springs over its springs
(``spring_stage1_bottom``); every other group as the paper's. ``layout_of(robot)`` gives the
``Layout``; for the paper's robot its columns, ``column`` and ``group`` are runlog's own.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from types import MappingProxyType

import numpy as np

from controllers.model.kinematics import SPRING_NAMES
from controllers.model.stack import Robot, Stack
from controllers.model.stack_names import stage_names
from tensegrity_sim.plant import runlog
from tensegrity_sim.plant.runlog import ACTUATORS, GROUPS, LOGGED

__all__ = ["PAPER", "Layout", "cable_tendons", "layout_of"]


class Layout:
    """The named columns of a run log: groups in file order, and views by name.

    Args:
        groups: Group name -> its column names, in file order (``LOGGED`` groups first).

    Attributes:
        groups: As given (read-only).
        columns: Every column, in file order.
        n_logged: How many leading columns the loop logs tick by tick.
    """

    __slots__ = ("_index", "_slices", "columns", "groups", "n_logged")

    def __init__(self, groups: Mapping[str, tuple[str, ...]]) -> None:
        self.groups = MappingProxyType(dict(groups))
        self.columns = tuple(c for cols in self.groups.values() for c in cols)
        self._index = {c: i for i, c in enumerate(self.columns)}
        start, self._slices = 0, {}
        for g, cols in self.groups.items():
            self._slices[g] = slice(start, start + len(cols))
            start += len(cols)
        self.n_logged = self._slices[LOGGED[-1]].stop

    def column(self, data: np.ndarray, name: str) -> np.ndarray:
        """One column by name (a view), shape (n,), of rows shape (n, len(columns))."""
        return data[:, self._index[name]]

    def group(self, data: np.ndarray, name: str) -> np.ndarray:
        """A group of columns by name (a view), shape (n, len(groups[name]))."""
        return data[:, self._slices[name]]


class _PaperLayout(Layout):
    """The paper's layout: runlog's own columns and functions."""

    __slots__ = ()

    def column(self, data: np.ndarray, name: str) -> np.ndarray:
        return runlog.column(data, name)

    def group(self, data: np.ndarray, name: str) -> np.ndarray:
        return runlog.group(data, name)


PAPER = _PaperLayout(GROUPS)
"""The paper's robot's layout (``runlog.COLUMNS``)."""


def _renamed(cols: tuple[str, ...], stack: Stack) -> tuple[str, ...]:
    """A paper group's columns for a stack (per actuator, cable, bar or spring), or as is."""
    acts = tuple(a for nm in stage_names(stack) for a in nm.actuators)
    if cols == tuple(f"spring_{n}" for n in SPRING_NAMES):
        return tuple(f"spring_{n}" for n in stack.spring_names)
    for prefix in {c.rsplit("_", 1)[0] for c in cols}:
        if cols == tuple(f"{prefix}_{a}" for a in ACTUATORS):
            return tuple(f"{prefix}_{a}" for a in acts)
        if cols == (f"{prefix}_c1", f"{prefix}_c2"):
            return tuple(f"{prefix}_{acts[i]}" for i in stack.cable_actuators)
        if cols == (f"{prefix}_b1", f"{prefix}_b2"):
            return tuple(f"{prefix}_{acts[i]}" for i in stack.bar_actuators)
    return cols


@functools.lru_cache(maxsize=64)
def layout_of(robot: Robot) -> Layout:
    """The run-log layout of a robot: ``PAPER`` for ``Params``, a stack's for a ``Stack``."""
    if not isinstance(robot, Stack):
        return PAPER
    return Layout({g: _renamed(cols, robot) for g, cols in GROUPS.items()})


def cable_tendons(robot: Robot) -> tuple[str, ...]:
    """The MJCF tendons of the robot's cables, in the order of its ``cable_tension`` columns
    (the paper's: ``cable_c1``, ``cable_c2``)."""
    return tuple(d for st, nm in zip(_stages(robot), stage_names(robot), strict=True)
                 if st.is_cables for d in nm.drives)  # fmt: skip


def _stages(robot: Robot):
    from controllers.model.stack import as_stack

    return as_stack(robot).stages
