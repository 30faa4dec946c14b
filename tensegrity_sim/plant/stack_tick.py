"""The control tick of any stack of crosses: ``StackLoop``, its log ``StackTickBuffer``, and
``closed_loop`` (the one way to build a scenario's loop).

A ``StackLoop`` is ``tensegrity_sim.plant.tick.ClosedLoop`` with 2N actuators: the joint
feedback is the stack's forward kinematics (``controllers.model.stack_kinematics``), the
commands are integrated and clipped to the 2N strokes, and the log's rows have the stack's
columns (``tensegrity_sim.plant.layout``). The plant's reading, command and advance, the
tracker, the reference and the record are the paper loop's.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from controllers.model.stack import Stack
from controllers.model.stack_kinematics import forward_list
from tensegrity_sim.plant.layout import Layout, layout_of
from tensegrity_sim.plant.tick import ClosedLoop, Observation, TickBuffer, TickRecord, _new

if TYPE_CHECKING:
    import mujoco

    from tensegrity_sim.config.scenario import Scenario

__all__ = ["StackLoop", "StackTickBuffer", "closed_loop"]


class StackTickBuffer(TickBuffer):
    """``TickBuffer`` whose rows have a stack's columns (``Layout``).

    Args:
        n: Room for n ticks.
        model: The plant's MuJoCo model.
        layout: The stack's columns.
    """

    __slots__ = ("_layout",)

    def __init__(self, n: int, model: mujoco.MjModel, layout: Layout) -> None:
        self._layout = layout
        width = layout.n_logged + model.nu  # a row: the LOGGED columns, then the servo forces
        self._bind(np.zeros((n, width)), np.zeros((n, model.nq + model.ntendon)), model.nq, 0)

    def __getstate__(self) -> tuple:
        return (*super().__getstate__(), self._layout.groups)

    def __setstate__(self, state: tuple) -> None:
        self._layout = Layout(state[-1])
        super().__setstate__(state[:-1])

    def data(self) -> np.ndarray:
        """The rows so far with the stack's columns (the DERIVED ones zero)."""
        n = self._layout.n_logged
        out = np.zeros((self.rows, len(self._layout.columns)))
        out[:, :n] = self._buf[: self.rows, :n]
        return out

    @property
    def actuator_force(self) -> np.ndarray:
        """Servo forces [N] of the rows so far (bottom-up), shape (rows, nu)."""
        return self._buf[: self.rows, self._layout.n_logged :]


class StackLoop(ClosedLoop):
    """``ClosedLoop`` for a stack of crosses (arguments as ``ClosedLoop``'s)."""

    __slots__ = ("_stack",)

    def __init__(self, scenario: Scenario, *, log: bool = False,
                 log_rows: int | None = None) -> None:  # fmt: skip
        super().__init__(scenario, log=False)
        self._stack = scenario.params
        rows = self.ticks if log_rows is None else min(self.ticks, log_rows)
        model = self.plant.model
        self.log = StackTickBuffer(rows, model, layout_of(self._stack)) if log else None

    def observe(self) -> Observation:
        """The observation at t (``ClosedLoop.observe``; joint feedback: the stack's forward
        kinematics of the measured lengths)."""
        obs = self._obs
        if obs is None:
            r = self.plant.read()
            track = self._fb_pose  # the tracker, or the stack's joint feedback
            fb = self._tracker.measure(r.pose) if track else forward_list(r.q, self._stack)
            ref = self._reference(r.t)
            tgt = ref if self._target is None else self._target(r.t)
            obs = self._obs = _new(Observation, (r, fb, ref, tgt))
        return obs

    def step(self, qdot: Sequence[float]) -> TickRecord:
        """Apply qdot [m/s] (2N floats) over one tick (``ClosedLoop.step``)."""
        obs = self._obs or self.observe()
        self._obs = None
        dt = self.dt
        v = qdot if self._vmax is None else self._limited(qdot)
        cmd = [c + w * dt for c, w in zip(self._cmd, v, strict=True)]
        sat = [0.0] * len(cmd)
        for j, (lo, hi) in enumerate(zip(self._lo, self._hi, strict=True)):
            if cmd[j] < lo:
                cmd[j], sat[j] = lo, 1.0
            elif cmd[j] > hi:
                cmd[j], sat[j] = hi, 1.0
        return self._apply(obs, qdot, cmd, sat, all(map(math.isfinite, cmd)),
                           v if self._ramp else None)  # fmt: skip


def closed_loop(scenario: Scenario, *, log: bool = False,
                log_rows: int | None = None) -> ClosedLoop:  # fmt: skip
    """The scenario's loop: ``ClosedLoop`` for the paper's robot, ``StackLoop`` for a stack."""
    cls = StackLoop if isinstance(scenario.params, Stack) else ClosedLoop
    return cls(scenario, log=log, log_rows=log_rows)
