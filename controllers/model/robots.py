"""The model of either robot, by one name: the paper's closed form for ``Params``, the
composition of crosses for a ``Stack``.

Code that serves any robot (metrics, health checks, maps) calls these; each is the paper's
function (``kinematics``, ``statics``) for ``Params``, bit for bit, and the stack's
(``stack_kinematics``, ``stack_statics``) for a ``Stack``. q is the robot's actuator lengths
[m]: 4 for the paper's robot, 2N for a stack, shape (n_q,) or (n, n_q). Numpy only.
"""

from __future__ import annotations

import numpy as np

from controllers.model import kinematics, stack_kinematics, stack_statics, statics
from controllers.model.stack import Robot, Stack
from controllers.model.stack_names import stage_names

__all__ = [
    "actuator_names",
    "admissibility",
    "cable_actuators",
    "forward",
    "is_admissible",
    "jacobian",
    "n_actuators",
    "potential_energy",
    "sample_admissible",
    "spring_lengths",
    "spring_names",
    "spring_ranges",
]


def n_actuators(robot: Robot) -> int:
    """Number of actuators: 4, or 2N."""
    return robot.n_actuators if isinstance(robot, Stack) else 4


def actuator_names(robot: Robot) -> tuple[str, ...]:
    """The actuators' names (``b1, b2, c1, c2``; a stack's ``stage<k>_bar_<i>`` ...)."""
    return tuple(a for nm in stage_names(robot) for a in nm.actuators)


def cable_actuators(robot: Robot) -> tuple[int, ...]:
    """Positions in q of the cable actuators (the paper's: 2, 3)."""
    return robot.cable_actuators if isinstance(robot, Stack) else (2, 3)


def spring_names(robot: Robot) -> tuple[str, ...]:
    """The equivalent springs' names (``kinematics.SPRING_NAMES``; ``Stack.spring_names``)."""
    return robot.spring_names if isinstance(robot, Stack) else kinematics.SPRING_NAMES


def forward(q: np.ndarray, robot: Robot) -> np.ndarray:
    """The pose [x, y, phi] ([m], [m], [rad]) of q, shape (3,) or (n, 3)."""
    if isinstance(robot, Stack):
        return stack_kinematics.forward(q, robot)
    return kinematics.forward(q, robot)


def jacobian(q: np.ndarray, robot: Robot) -> np.ndarray:
    """J = dx/dq, shape (3, n_q) or (n, 3, n_q)."""
    if isinstance(robot, Stack):
        return stack_kinematics.jacobian(q, robot)
    return kinematics.jacobian(q, robot)


def spring_lengths(q: np.ndarray, robot: Robot) -> np.ndarray:
    """The equivalent springs' lengths at the equilibrium of q [m], order of ``spring_names``."""
    if isinstance(robot, Stack):
        return stack_statics.spring_lengths(q, robot)
    return kinematics.spring_lengths(q, robot)


def spring_ranges(robot: Robot) -> np.ndarray:
    """Each spring's admissible [min, max] length [m], shape (S, 2)."""
    if isinstance(robot, Stack):
        return stack_statics.spring_ranges(robot)
    return kinematics.spring_ranges(robot)


def potential_energy(q: np.ndarray, robot: Robot) -> float | np.ndarray:
    """The springs' energy at the equilibrium of q [J] (U1 + U2; a stack: every cross's)."""
    if isinstance(robot, Stack):
        return stack_statics.potential_energy(q, robot)
    return statics.potential_energy(q, robot)


def admissibility(q: np.ndarray, robot: Robot, tol: float = 0.0) -> list[str]:
    """Every violated condition of one configuration (empty when admissible)."""
    if isinstance(robot, Stack):
        return stack_statics.admissibility(q, robot, tol)
    return kinematics.admissibility(q, robot, tol)


def is_admissible(q: np.ndarray, robot: Robot, tol: float = 0.0) -> bool | np.ndarray:
    """Whether q respects the strokes, the spring ranges and closed cable crosses."""
    if isinstance(robot, Stack):
        return stack_statics.is_admissible(q, robot, tol)
    return kinematics.is_admissible(q, robot, tol)


def sample_admissible(robot: Robot, n: int, rng: np.random.Generator,
                      margin: float = 0.0) -> np.ndarray:  # fmt: skip
    """n seeded admissible configurations [m], shape (n, n_q)."""
    if isinstance(robot, Stack):
        return stack_statics.sample_admissible(robot, n, rng, margin)
    return kinematics.sample_admissible(robot, n, rng, margin)
