"""The plain sections of a scenario as frozen values: sim, initial, feedback, load, variants.

``tensegrity_sim.config.scenario`` reads them from a file and validates them; these classes only
hold the values (SI units) and their defaults.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "DEFAULT_LAW",
    "FEEDBACK",
    "INITIAL_RULES",
    "FeedbackSettings",
    "InitialSettings",
    "LoadSettings",
    "SimSettings",
    "Variant",
    "asdict_plain",
    "plain",
]

DEFAULT_LAW = "gradient_projection"  # Eq. 14, the paper's
FEEDBACK = ("joint", "pose")
INITIAL_RULES = ("optimal", "given")


def plain(d: Mapping[str, Any]) -> dict[str, Any]:
    """A mapping with tuples as lists (TOML and JSON arrays)."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


def asdict_plain(obj: Any) -> dict[str, Any]:
    """A dataclass as plain data (``plain`` of ``dataclasses.asdict``)."""
    return plain(dataclasses.asdict(obj))


@dataclass(frozen=True)
class SimSettings:
    """How the physics and the control loop run.

    Attributes:
        timestep: Physics time step [s].
        control_rate: Controller frequency [Hz]; must divide 1/timestep.
        settle_time: Time the reference is held at the first waypoint before moving [s].
        hold_time: Time the reference is held at the last waypoint after the path [s].
        duration: ``"path"`` (settle + path + hold) or a fixed duration [s].
        gravity: Gravity on (the paper neglects it).
    """

    timestep: float = 5e-4
    control_rate: float = 500.0
    settle_time: float = 0.0
    hold_time: float = 0.0
    duration: float | str = "path"
    gravity: bool = False

    @property
    def substeps(self) -> int:
        """Physics steps per control tick."""
        return round(1.0 / (self.control_rate * self.timestep))


@dataclass(frozen=True)
class InitialSettings:
    """Initial configuration rule.

    Attributes:
        rule: ``"optimal"``: the q at the first waypoint minimising ``cost`` subject to
            forward(q) = x*; ``"given"``: ``q`` as written.
        cost: Secondary cost minimised by the ``optimal`` rule.
        q: Initial actuator lengths [m] for the ``given`` rule.
    """

    rule: str = "optimal"
    cost: str = "joint_limits"
    q: tuple[float, float, float, float] | None = None


@dataclass(frozen=True)
class FeedbackSettings:
    """Pose feedback.

    Attributes:
        kind: ``"joint"``: forward(measured lengths); ``"pose"``: the simulation's pose.
        noise_position: Std of Gaussian noise added to x, y of ``pose`` feedback [m].
        noise_angle: Std of Gaussian noise added to phi of ``pose`` feedback [rad].
        latency: Delay of ``pose`` feedback [s], a multiple of the control period (0: none;
            written to the resolved scenario only when set).
    """

    kind: str = "joint"
    noise_position: float = 0.0
    noise_angle: float = 0.0
    latency: float = 0.0

    def latency_ticks(self, control_rate: float) -> int:
        """The latency in control ticks at ``control_rate`` [Hz]."""
        return round(self.latency * control_rate)

    def to_dict(self) -> dict[str, Any]:
        """The section as plain data; ``latency`` only when set (older scenarios' hashes)."""
        d = asdict_plain(self)
        if not self.latency:
            d.pop("latency")
        return d


@dataclass(frozen=True)
class LoadSettings:
    """Payload and tool loads (``controllers.model.loads``); the defaults are the paper's: none.

    Attributes:
        payload: Mass of the tool or payload at O_m [kg].
        gravity_direction: Direction of gravity in the paper's plane [rad from +x], used when
            ``sim.gravity`` is on (-pi/2: the paper's -y, the robot upright).
        force: Constant force at O_m [N], world axes.
        torque: Constant torque on the platform [N m], counter-clockwise.
        tissue_stiffness: Tissue spring holding the tool's axis at the RCM point [N/m].
        tissue_damping: Its damping [N s/m].
    """

    payload: float = 0.0
    gravity_direction: float = -math.pi / 2
    force: tuple[float, float] = (0.0, 0.0)
    torque: float = 0.0
    tissue_stiffness: float = 0.0
    tissue_damping: float = 0.0


@dataclass(frozen=True)
class Variant:
    """A named set of overrides for ``compare`` (dotted keys -> values)."""

    name: str
    set: Mapping[str, Any] = field(default_factory=dict)
