"""A stack of N planar Snelson crosses (X-joints) in series: the robot description.

The paper's robot is a stack of two crosses, bar-actuated under cable-actuated, joined by an
intermediate component. A ``Stack`` is any such series of 1 to ``MAX_STAGES`` crosses, listed
bottom-up, each with its own dimensions, springs, dampers, masses and limits:

* a ``Stage`` with ``actuation = "bars"``: two prismatic bars (rho_1 = A_bot-B_top, rho_2 =
  B_bot-A_top, the strokes ``[rho_min, rho_max]``) and four spring sides of stiffness K, free
  length l0 and maximal elongation delta (the paper's Eq. 1 holds within the stage);
* a ``Stage`` with ``actuation = "cables"``: two fixed bars of length L and two spring sides
  (bottom and top), the cables rho_1 = A_bot-A_top, rho_2 = B_bot-B_top length-controlled
  (Eq. 2 within the stage);
* between two stages an intermediate ``Component`` (mass, half thickness lp: its upper rail is
  2 lp above its lower one), and the ``Platform`` on top (the end-effector, O_m the centre of
  its rail).

Every value is SI. The actuators are ordered bottom-up, two per stage. The paper's robot is
``Stack.from_params(Params())``, and ``Stack.to_params`` gives back the ``Params`` of a stack of
the paper's form (two stages, bars under cables, one K, one damping, one bar mass, equal
intermediate and platform masses, default rails): ``as_robot`` then returns the ``Params``, so
the paper's closed form, names and run-folder columns serve it. Reading robot files is
``controllers.model.robotfile``; the stack's model is ``controllers.model.stack_kinematics``.
Numpy only.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from controllers.errors import ConfigError
from controllers.model.inertia import MassModel
from controllers.model.params import Params
from controllers.model.stack_checks import ACTUATIONS, MAX_STAGES, validated

__all__ = [
    "ACTUATIONS",
    "MAX_STAGES",
    "STAGE_KEYS",
    "Component",
    "Platform",
    "Robot",
    "Stack",
    "Stage",
    "as_robot",
    "as_stack",
    "default_rail_half_width",
    "is_stack",
]

_MM = MassModel()  # the rails' default margins and the platform's thickness


@dataclass(frozen=True)
class Stage:
    """One Snelson cross of a stack (SI units).

    Attributes:
        actuation: ``"bars"`` (prismatic bars, four springs) or ``"cables"`` (fixed bars, two
            springs, two cables).
        K: Stiffness of each equivalent spring [N/m].
        l0: Free length of the springs [m].
        delta: Maximal elongation of the springs [m] (admissible lengths [l0, l0 + delta]).
        damping: Dampers parallel to the springs and, for bars, in the prismatic joints
            [N s/m].
        rho_min: Lower stroke limit of the stage's two actuators [m].
        rho_max: Upper stroke limit [m].
        bar_mass: Mass of each bar [kg].
        rail_half_width: Half width of the rails the stage's nodes slide on [m] (the base,
            the components below and above are at least this wide).
        L: Length of the fixed bars [m] (cables only; None for bars).
    """

    actuation: str
    K: float
    l0: float
    delta: float
    damping: float
    rho_min: float
    rho_max: float
    bar_mass: float
    rail_half_width: float
    L: float | None = None

    @property
    def is_cables(self) -> bool:
        """Whether the stage is cable-actuated."""
        return self.actuation == "cables"

    def to_dict(self) -> dict[str, Any]:
        """The stage as a robot file's ``[[stage]]`` table (no L for bars)."""
        d = dataclasses.asdict(self)
        if d["L"] is None:
            del d["L"]
        return d


@dataclass(frozen=True)
class Component:
    """An intermediate component between two stages.

    Attributes:
        mass: Mass [kg].
        lp: Half thickness [m]: its upper rail centre is 2 lp above its lower one (Eq. 5).
    """

    mass: float
    lp: float


@dataclass(frozen=True)
class Platform:
    """The end-effector platform on the top stage (O_m, the centre of its rail).

    Attributes:
        mass: Mass [kg].
        half_thickness: Half thickness of its box above the rail [m].
    """

    mass: float
    half_thickness: float = _MM.platform_half_thickness


STAGE_KEYS = {
    "bars": ("actuation", "K", "l0", "delta", "damping", "rho_min", "rho_max", "bar_mass",
             "rail_half_width"),
    "cables": ("actuation", "K", "l0", "delta", "damping", "rho_min", "rho_max", "bar_mass",
               "rail_half_width", "L"),
}  # fmt: skip
"""The keys of a ``[[stage]]`` table by actuation (``rail_half_width`` may be left out)."""


def default_rail_half_width(actuation: str, rho_max: float, L: float | None) -> float:
    """The half width of a stage's rails when not given [m]: the paper's rails.

    Bars: half the rhombus's largest side at the stroke's upper corner plus the paper's
    margin (``MassModel.rail_half_width``); cables: L / 2 plus the platform's margin
    (``MassModel.platform_half_width``).
    """
    if actuation == "bars":
        return 0.5 * rho_max / math.sqrt(2.0) + _MM.rail_margin
    return 0.5 * L + _MM.platform_margin


@dataclass(frozen=True)
class Stack:
    """N Snelson crosses in series, bottom-up, validated on construction.

    Attributes:
        stages: The crosses, bottom-up (1 to ``MAX_STAGES``).
        intermediates: The N - 1 components between them, bottom-up.
        platform: The end-effector platform.

    Raises:
        ConfigError: naming the stage (``stage.2.K``), the value and the allowed range.
    """

    stages: tuple[Stage, ...]
    intermediates: tuple[Component, ...]
    platform: Platform

    def __post_init__(self) -> None:
        stages, mids, plat = validated(self.stages, self.intermediates, self.platform)
        object.__setattr__(self, "stages", stages)
        object.__setattr__(self, "intermediates", mids)
        object.__setattr__(self, "platform", plat)

    # --- sizes and limits ----------------------------------------------------------------
    @property
    def n_stages(self) -> int:
        """Number of crosses N."""
        return len(self.stages)

    @property
    def n_actuators(self) -> int:
        """Number of actuators, 2 N."""
        return 2 * len(self.stages)

    @property
    def q_min(self) -> tuple[float, ...]:
        """Lower actuator limits [m], 2N values bottom-up."""
        return tuple(v for s in self.stages for v in (s.rho_min, s.rho_min))

    @property
    def q_max(self) -> tuple[float, ...]:
        """Upper actuator limits [m], 2N values bottom-up."""
        return tuple(v for s in self.stages for v in (s.rho_max, s.rho_max))

    @property
    def cable_actuators(self) -> tuple[int, ...]:
        """Indices of the cable actuators (those of cable stages) in q."""
        return tuple(
            i for k, s in enumerate(self.stages) if s.is_cables for i in (2 * k, 2 * k + 1)
        )

    @property
    def bar_actuators(self) -> tuple[int, ...]:
        """Indices of the bar actuators (those of bar stages) in q."""
        return tuple(
            i for k, s in enumerate(self.stages) if not s.is_cables for i in (2 * k, 2 * k + 1)
        )

    @property
    def actuator_names(self) -> tuple[str, ...]:
        """Indexed actuator names, bottom-up: ``stage<k>_bar_<i>`` or ``stage<k>_cable_<i>``
        (k = 1..N, i = 1, 2): the MJCF's ``act_<name>`` and a run folder's ``rho_<name>``."""
        return tuple(
            f"stage{k}_{'cable' if s.is_cables else 'bar'}_{i}"
            for k, s in enumerate(self.stages, start=1)
            for i in (1, 2)
        )

    @property
    def spring_names(self) -> tuple[str, ...]:
        """Equivalent springs, bottom-up: ``stage<k>_bottom``, ``_top`` and, for bars,
        ``_left`` (A_bot-A_top), ``_right`` (B_bot-B_top)."""
        sides = {"bars": ("bottom", "top", "left", "right"), "cables": ("bottom", "top")}
        return tuple(
            f"stage{k}_{side}"
            for k, s in enumerate(self.stages, start=1)
            for side in sides[s.actuation]
        )

    def lp(self, k: int) -> float:
        """Half thickness of the component above stage k (0-based) [m]; 0 for the platform."""
        return self.intermediates[k].lp if k < len(self.intermediates) else 0.0

    def component_half_width(self, k: int) -> float:
        """Half width of the component above stage k (0-based) [m]: its rails hold the nodes
        of the stages below and above it (the platform: of the top stage)."""
        w = self.stages[k].rail_half_width
        return max(w, self.stages[k + 1].rail_half_width) if k + 1 < self.n_stages else w

    def replace_stage(self, k: int, **changes: Any) -> Stack:
        """A copy with stage k (0-based) changed (validated again)."""
        st = list(self.stages)
        st[k] = dataclasses.replace(st[k], **changes)
        return dataclasses.replace(self, stages=tuple(st))

    def label(self) -> str:
        """A short description, e.g. ``"3 stages: bars, cables, cables"``."""
        kinds = ", ".join(s.actuation for s in self.stages)
        return f"{self.n_stages} stage{'s' if self.n_stages > 1 else ''}: {kinds}"

    # --- the paper's robot ---------------------------------------------------------------
    @classmethod
    def from_params(cls, p: Params) -> Stack:
        """The paper's two-stage robot of ``Params`` as a stack (the same values, bit for bit;
        the rails as ``MassModel``'s)."""
        bars = Stage("bars", p.K, p.l0b, p.delta_eb, p.damping, p.rho_b_min, p.rho_b_max, p.mb,
                     _MM.rail_half_width(p))  # fmt: skip
        cables = Stage("cables", p.K, p.l0c, p.delta_ec, p.damping, p.rho_c_min, p.rho_c_max,
                       p.mb, _MM.platform_half_width(p), p.L)  # fmt: skip
        return cls((bars, cables), (Component(p.mp, p.lp),), Platform(p.mp))

    def to_params(self) -> Params | None:
        """The ``Params`` of a stack of the paper's form, else None.

        The paper's form: two stages, bars under cables, one K, one damping and one bar mass
        for both, the intermediate's mass equal to the platform's, the default platform
        thickness and rails (``Stack.from_params`` of the result gives back this stack).
        """
        if self.n_stages != 2 or [s.actuation for s in self.stages] != ["bars", "cables"]:
            return None
        b, c = self.stages
        mid, plat = self.intermediates[0], self.platform
        if b.K != c.K or b.damping != c.damping or b.bar_mass != c.bar_mass:
            return None
        if mid.mass != plat.mass or plat.half_thickness != _MM.platform_half_thickness:
            return None
        try:
            p = Params(L=c.L, K=b.K, l0b=b.l0, delta_eb=b.delta, l0c=c.l0, delta_ec=c.delta,
                       lp=mid.lp, mb=b.bar_mass, mp=mid.mass, rho_b_min=b.rho_min,
                       rho_b_max=b.rho_max, rho_c_min=c.rho_min, rho_c_max=c.rho_max,
                       damping=b.damping)  # fmt: skip
        except ConfigError:  # a check of Params the stack's own checks do not make
            return None
        return p if Stack.from_params(p) == self else None

    def to_dict(self) -> dict[str, Any]:
        """The stack as plain data: a robot file's tables (``[[stage]]``, ``[[intermediate]]``,
        ``[platform]``), also a resolved scenario's ``[robot]``."""
        return {
            "stage": [s.to_dict() for s in self.stages],
            "intermediate": [dataclasses.asdict(c) for c in self.intermediates],
            "platform": dataclasses.asdict(self.platform),
        }


Robot = Params | Stack
"""A robot: the paper's (``Params``, its closed form) or any stack (``Stack``)."""


def is_stack(robot: Robot) -> bool:
    """Whether the robot is a general stack (not the paper's ``Params``)."""
    return isinstance(robot, Stack)


def as_stack(robot: Robot) -> Stack:
    """The robot as a ``Stack`` (the paper's robot through ``Stack.from_params``)."""
    return robot if isinstance(robot, Stack) else Stack.from_params(robot)


def as_robot(stack: Stack) -> Robot:
    """The ``Params`` of a stack of the paper's form (its closed form, names and columns),
    else the stack itself."""
    p = stack.to_params()
    return stack if p is None else p
