"""The run log: the columns of timeseries.csv, named once, and what a run produced.

Every reader and writer of a run's time series goes through the names here (``GROUPS``,
``COLUMNS``, ``column``, ``group``), never through column positions.
"""

from __future__ import annotations

import struct
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from controllers.kinematics import SPRING_NAMES

if TYPE_CHECKING:
    import mujoco

    from tensegrity_sim.tick import TickRecord

__all__ = [
    "ACTUATORS",
    "COLUMNS",
    "DERIVED",
    "GROUPS",
    "LOGGED",
    "RunLog",
    "TickBuffer",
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
_N_LOGGED = _SLICES[LOGGED[-1]].stop  # LOGGED + DERIVED is GROUPS (tests/test_runlog.py)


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


class TickBuffer:
    """The loop's log while it runs: rows of up to n ticks, preallocated, filled per tick.

    Per tick, ``Plant.record(geometry_view, rows * geometry_stride)`` fills the next row of
    ``geometry`` (the state at t), then ``append`` logs the tick's record.

    Args:
        n: Room for n ticks.
        model: The plant's MuJoCo model (array sizes).

    Attributes:
        geometry: Per tick [qpos..., ten_length...] of the state at t, shape
            (n, nq + ntendon).
        geometry_view: ``geometry`` as a writable byte view.
        geometry_stride: Bytes per row of ``geometry``.
        rows: Ticks appended so far.
    """

    __slots__ = ("_buf", "_mem", "_nq", "_pack", "_row_bytes", "geometry", "geometry_stride",
                 "geometry_view", "rows")  # fmt: skip

    def __init__(self, n: int, model: mujoco.MjModel) -> None:
        width = _N_LOGGED + model.nu  # a row: the LOGGED columns, then the servo forces
        self._buf = np.zeros((n, width))
        # struct writes a row of Python floats into the buffer at half the cost of numpy's
        # sequence assignment (the same IEEE doubles)
        self._pack = struct.Struct(f"={width}d").pack_into
        self._mem = self._buf.data
        self._row_bytes = width * self._buf.itemsize
        self._nq = model.nq
        self.geometry = np.zeros((n, model.nq + model.ntendon))
        self.geometry_view = memoryview(self.geometry).cast("B")
        self.geometry_stride = self.geometry.shape[1] * self.geometry.itemsize
        self.rows = 0

    def append(self, rec: TickRecord) -> None:
        """Log one tick's record: its fields into the ``LOGGED`` groups, in that order, and
        its servo forces."""
        i = self.rows
        obs = rec.obs
        r, ref = obs.reading, obs.ref
        self._pack(self._mem, i * self._row_bytes, r.t, *r.pose, *ref.x, ref.R0, *obs.feedback,
                   *r.q, *rec.cmd, *rec.qdot, *rec.sat, *rec.actuator_force)  # fmt: skip
        self.rows = i + 1

    def data(self) -> np.ndarray:
        """The time series of the rows so far, shape (rows, len(COLUMNS)): the ``LOGGED``
        columns filled, the ``DERIVED`` ones zero (for the caller to compute)."""
        out = np.zeros((self.rows, len(COLUMNS)))
        out[:, :_N_LOGGED] = self._buf[: self.rows, :_N_LOGGED]
        return out

    @property
    def actuator_force(self) -> np.ndarray:
        """Servo forces [N] of the rows so far (order b1, b2, c1, c2), shape (rows, nu)."""
        return self._buf[: self.rows, _N_LOGGED:]

    @property
    def states(self) -> np.ndarray:
        """Replay states [t, qpos...] of the rows so far, shape (rows, 1 + nq)."""
        n = self.rows
        return np.column_stack([self._buf[:n, _INDEX["t"]], self.geometry[:n, : self._nq]])

    @property
    def tendon_lengths(self) -> np.ndarray:
        """Tendon lengths [m] of the rows so far, shape (rows, ntendon)."""
        return self.geometry[: self.rows, self._nq :]
