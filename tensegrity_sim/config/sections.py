"""The declared sections of a scenario: rcm, path, reference, sim, physics, initial, feedback,
load, tension, drive (the last two in ``tensegrity_sim.config.tension``).

Each section is one frozen class (``tensegrity_sim.config.section.Section``) whose fields
declare the table's keys with type, default, range, unit and meaning; its ``check`` holds the
checks between keys. ``SECTIONS`` lists them in the order they are read (a section may check
itself against those before it: feedback's latency against sim's control rate), and
``read_sections`` reads them all. A new section is one class added to ``SECTIONS``; declared
``omit_default`` (or its keys ``setting(..., omit_default=True)``), it leaves the resolved files
and the hashes of older scenarios unchanged. ``[reference]`` is
``tensegrity_sim.config.reference.Excitation``, ``[physics]`` ``tensegrity_sim.config.physics``; the
controller, the robot and the comparison are read by ``tensegrity_sim.config.scenario``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from controllers.errors import ConfigError
from controllers.laws import registry
from controllers.laws.settings import REQUIRED, Setting, Settings, setting
from controllers.model import checks
from tensegrity_sim.config.path import CONVENTIONS, RcmPath, Waypoint
from tensegrity_sim.config.physics import PhysicsSettings
from tensegrity_sim.config.reference import Excitation
from tensegrity_sim.config.section import Section
from tensegrity_sim.config.tension import DriveSettings, TensionSettings

__all__ = [
    "DEFAULT_LAW",
    "FEEDBACK",
    "INITIAL_RULES",
    "SECTIONS",
    "FeedbackSettings",
    "InitialSettings",
    "LoadSettings",
    "PathSettings",
    "RcmSettings",
    "Section",
    "SimSettings",
    "Variant",
    "WaypointSettings",
    "asdict_plain",
    "build_path",
    "plain",
    "read_sections",
    "section_names",
]

DEFAULT_LAW = "gradient_projection"  # Eq. 14, the paper's
FEEDBACK = ("joint", "pose")
INITIAL_RULES = ("optimal", "given")
_MIN_TIMESTEP = 1e-5  # [s]
_WAYPOINTS = "an array of at least two [[path.waypoint]] tables"
_DURATION = '"path" or a finite duration > 0 s'


def plain(d: Mapping[str, Any]) -> dict[str, Any]:
    """A mapping with tuples as lists (TOML and JSON arrays)."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in d.items()}


def asdict_plain(obj: Any) -> dict[str, Any]:
    """A dataclass as plain data (``plain`` of ``dataclasses.asdict``)."""
    return plain(dataclasses.asdict(obj))


@dataclass(frozen=True)
class RcmSettings(Section):
    """Where the remote centre of motion is and how the tool sits on it.

    Attributes:
        point: O_RCM in the base frame [m].
        convention: ``"paper"`` or ``"normal"`` (``tensegrity_sim.config.path``).
    """

    section: ClassVar[str] = "rcm"

    point: tuple[float, float] = setting((0.0, 0.5), Setting.vector(2, unit="m", doc="O_RCM"))
    convention: str = setting("paper", Setting.choice(CONVENTIONS, doc="where the tool lies"))


@dataclass(frozen=True, kw_only=True)
class WaypointSettings(Settings):
    """One ``[[path.waypoint]]`` table (``tensegrity_sim.config.path.Waypoint``).

    Attributes:
        name: Label used in messages and plots (default ``W<index>``).
        R0: Distance from the RCM to O_m along the tool [m].
        phi: Platform orientation [rad].
    """

    section: ClassVar[str] = "path.waypoint"

    name: str = setting("", Setting.string(doc="label in messages and plots"))
    R0: float = setting(
        REQUIRED, Setting.number(lo=0.0, hi=10.0, lo_open=True, unit="m", doc="tool distance")
    )
    phi: float = setting(
        REQUIRED, Setting.number(lo=-math.pi, hi=math.pi, unit="rad", doc="orientation")
    )


def _waypoints(value: Any, key: str, where: str) -> tuple[WaypointSettings, ...]:
    """``[[path.waypoint]]``: at least two tables, each read by ``WaypointSettings``."""
    if isinstance(value, tuple) and all(isinstance(w, WaypointSettings) for w in value):
        return value  # read already
    if not isinstance(value, list) or len(value) < 2:
        raise checks.fail(key, value, _WAYPOINTS, where)
    return tuple(
        WaypointSettings.from_mapping(
            {"name": f"W{i}", **w} if isinstance(w, Mapping) else w, where, section=f"{key}[{i}]"
        )
        for i, w in enumerate(value)
    )


@dataclass(frozen=True, kw_only=True)
class PathSettings(Section):
    """The path's speed and waypoints (``tensegrity_sim.config.path.RcmPath``).

    Attributes:
        speed: Speed of O_m along the path [m/s].
        waypoint: The waypoints, at least two.
    """

    section: ClassVar[str] = "path"

    speed: float = setting(
        0.005, Setting.number(lo=0.0, hi=1.0, lo_open=True, unit="m/s", doc="path speed")
    )
    waypoint: tuple[WaypointSettings, ...] = setting(
        REQUIRED, Setting.custom(_waypoints, _WAYPOINTS, doc="the waypoints")
    )

    def waypoints(self) -> tuple[Waypoint, ...]:
        """The waypoints as the path holds them."""
        return tuple(Waypoint(w.R0, w.phi, w.name) for w in self.waypoint)


def _duration(value: Any, key: str, where: str) -> float | str:
    """``"path"`` or a duration > 0 s."""
    if value == "path":
        return value
    try:
        return checks.positive(value, key, where, unit="s")
    except ConfigError:
        raise checks.fail(key, value, _DURATION, where) from None


@dataclass(frozen=True)
class SimSettings(Section):
    """How the physics and the control loop run.

    Attributes:
        timestep: Physics time step [s].
        control_rate: Controller frequency [Hz]; must divide 1/timestep.
        settle_time: Time the reference is held at the first waypoint before moving [s].
        hold_time: Time the reference is held at the last waypoint after the path [s].
        duration: ``"path"`` (settle + path + hold) or a fixed duration [s].
        gravity: Gravity on (the paper neglects it).
    """

    section: ClassVar[str] = "sim"

    timestep: float = setting(
        5e-4, Setting.number(lo=_MIN_TIMESTEP, hi=5e-3, unit="s", doc="physics time step")
    )
    control_rate: float = setting(
        500.0, Setting.number(lo=1.0, unit="Hz", doc="controller frequency, divides 1/timestep")
    )
    settle_time: float = setting(
        0.0, Setting.number(lo=0.0, hi=600.0, unit="s", doc="hold at the first waypoint")
    )
    hold_time: float = setting(
        0.0, Setting.number(lo=0.0, hi=600.0, unit="s", doc="hold at the last waypoint")
    )
    duration: float | str = setting(
        "path", Setting.custom(_duration, _DURATION, unit="s", doc="simulated time")
    )
    gravity: bool = setting(False, Setting.boolean(doc="gravity on (the paper neglects it)"))

    @property
    def substeps(self) -> int:
        """Physics steps per control tick."""
        return round(1.0 / (self.control_rate * self.timestep))

    @classmethod
    def spec_for(cls, name: str, values: Mapping[str, Any]) -> Setting:
        """The control rate is at most 1/timestep [Hz]."""
        spec = super().spec_for(name, values)
        if name == "control_rate":
            return dataclasses.replace(spec, hi=1.0 / values["timestep"])
        return spec

    def check(self, sections: Mapping[str, Section], where: str) -> None:
        """The control rate divides 1/timestep."""
        ratio = 1.0 / (self.control_rate * self.timestep)
        if abs(ratio - round(ratio)) > 1e-9:
            allowed = f"a divisor of 1/timestep = {1 / self.timestep:g} Hz"
            raise checks.fail("sim.control_rate", self.control_rate, allowed, where)


_LENGTHS = "an array of 4 lengths [m] (a stack of N crosses: 2N, 2 to 12)"


def _lengths(value: Any, key: str, where: str) -> tuple[float, ...] | None:
    """q0 of the given rule: 4 actuator lengths [m] (a stack's 2N, checked against its N by
    ``check_scenario``)."""
    if value is None:
        return None
    n = len(value) if isinstance(value, list | tuple) and 2 <= len(value) <= 12 else 4
    return checks.vector(value, key, n, where, unit="m")


@dataclass(frozen=True)
class InitialSettings(Section):
    """Initial configuration rule.

    Attributes:
        rule: ``"optimal"``: the q at the first waypoint minimising ``cost`` subject to
            forward(q) = x*; ``"given"``: ``q`` as written.
        cost: Secondary cost minimised by the ``optimal`` rule.
        q: Initial actuator lengths [m] for the ``given`` rule (None: not set).
    """

    section: ClassVar[str] = "initial"

    rule: str = setting("optimal", Setting.choice(INITIAL_RULES, doc="how q0 is chosen"))
    cost: str = setting(
        "joint_limits", Setting.choice(registry.cost_names, doc="cost of the optimal rule")
    )
    q: tuple[float, ...] | None = setting(
        None, Setting.custom(_lengths, _LENGTHS, unit="m", doc="q0 of the given rule")
    )

    def check(self, sections: Mapping[str, Section], where: str) -> None:
        """The given rule needs q."""
        if self.rule == "given" and self.q is None:
            raise checks.missing("initial.q", 'an array of 4 lengths [m] when rule = "given"',
                                 where)  # fmt: skip


@dataclass(frozen=True)
class FeedbackSettings(Section):
    """Pose feedback.

    Attributes:
        kind: ``"joint"``: forward(measured lengths); ``"pose"``: the simulation's pose.
        noise_position: Std of Gaussian noise added to x, y of ``pose`` feedback [m].
        noise_angle: Std of Gaussian noise added to phi of ``pose`` feedback [rad].
        latency: Delay of ``pose`` feedback [s], a multiple of the control period (0: none;
            written to the resolved scenario only when set).
    """

    section: ClassVar[str] = "feedback"

    kind: str = setting("joint", Setting.choice(FEEDBACK, doc="what is fed back"))
    noise_position: float = setting(
        0.0, Setting.number(lo=0.0, hi=0.01, unit="m", doc="std of the noise on x, y")
    )
    noise_angle: float = setting(
        0.0, Setting.number(lo=0.0, hi=0.1, unit="rad", doc="std of the noise on phi")
    )
    latency: float = setting(
        0.0, Setting.number(lo=0.0, hi=1.0, unit="s", doc="delay"), omit_default=True
    )

    def latency_ticks(self, control_rate: float) -> int:
        """The latency in control ticks at ``control_rate`` [Hz]."""
        return round(self.latency * control_rate)

    def check(self, sections: Mapping[str, Section], where: str) -> None:
        """Joint feedback is exact (no noise, no latency); the latency is a whole number of
        control periods (``sim.control_rate``)."""
        if self.kind == "joint":
            for what, set_ in (("noise", self.noise_position or self.noise_angle),
                               ("latency", self.latency)):  # fmt: skip
                if set_:
                    allowed = f'"pose" when {what} is set (joint feedback is exact)'
                    raise checks.fail("feedback.kind", "joint", allowed, where)
        rate = sections["sim"].control_rate
        ticks = self.latency * rate
        if abs(ticks - round(ticks)) > 1e-6:
            period = f"a multiple of the control period 1/control_rate = {1 / rate:g} s"
            raise checks.fail("feedback.latency", self.latency, period, where)


@dataclass(frozen=True)
class LoadSettings(Section):
    """Payload and tool loads (``controllers.model.loads``); the defaults are the paper's: none
    (the section is written to the resolved scenario only when it differs from them).

    Attributes:
        payload: Mass of the tool or payload at O_m [kg].
        gravity_direction: Direction of gravity in the paper's plane [rad from +x], used when
            ``sim.gravity`` is on (-pi/2: the paper's -y, the robot upright).
        force: Constant force at O_m [N], world axes.
        torque: Constant torque on the platform [N m], counter-clockwise.
        tissue_stiffness: Tissue spring holding the tool's axis at the RCM point [N/m].
        tissue_damping: Its damping [N s/m].
    """

    section: ClassVar[str] = "load"
    omit_default: ClassVar[bool] = True

    payload: float = setting(0.0, Setting.number(lo=0.0, hi=10.0, unit="kg", doc="at O_m"))
    gravity_direction: float = setting(
        -math.pi / 2,
        Setting.number(lo=-math.pi, hi=math.pi, unit="rad", doc="direction of gravity"),
    )
    force: tuple[float, float] = setting(
        (0.0, 0.0), Setting.vector(2, lo=-1000.0, hi=1000.0, unit="N", doc="force at O_m")
    )
    torque: float = setting(
        0.0, Setting.number(lo=-100.0, hi=100.0, unit="N m", doc="torque on the platform")
    )
    tissue_stiffness: float = setting(
        0.0, Setting.number(lo=0.0, hi=1e5, unit="N/m", doc="tissue spring at the RCM")
    )
    tissue_damping: float = setting(
        0.0, Setting.number(lo=0.0, hi=1e4, unit="N s/m", doc="its damping")
    )


SECTIONS: tuple[type[Section], ...] = (
    RcmSettings,
    PathSettings,
    Excitation,
    SimSettings,
    PhysicsSettings,
    InitialSettings,
    FeedbackSettings,
    LoadSettings,
    TensionSettings,
    DriveSettings,
)
"""The sections a scenario reads, in order (a section's ``check`` sees those before it)."""


def section_names() -> tuple[str, ...]:
    """The tables of ``SECTIONS``, in order."""
    return tuple(cls.section for cls in SECTIONS)


def read_sections(data: Mapping[str, Any], where: str) -> dict[str, Section]:
    """Every section of ``SECTIONS`` read from a scenario's data, checked, by name.

    Raises:
        ConfigError: naming the file, the key, the value and what is allowed.
    """
    out: dict[str, Section] = {}
    for cls in SECTIONS:
        s = cls.from_mapping(data.get(cls.section, {}), where)
        s.check(out, where)
        out[cls.section] = s
    return out


def build_path(sections: Mapping[str, Section], where: str) -> RcmPath:
    """The reference path from the rcm, path, reference and sim (settle time) sections."""
    rcm, path = sections["rcm"], sections["path"]
    try:
        return RcmPath(path.waypoints(), path.speed, rcm.point, rcm.convention,
                       start_time=sections["sim"].settle_time,
                       excitation=sections["reference"])  # fmt: skip
    except ConfigError as e:  # the path's own checks name no file
        raise ConfigError(f"{where}: {e}") from None


@dataclass(frozen=True)
class Variant:
    """A named set of overrides for ``compare`` (dotted keys -> values)."""

    name: str
    set: Mapping[str, Any] = field(default_factory=dict)
