"""What every task-space law shares: the task term of Eq. 13, its settings, and a cost choice.

* ``TaskController``: a ``Controller`` built from a ``TaskLawSettings`` (gains converted to SI,
  feed-forward, damping, speed limit; with ``NullSpaceSettings`` also Eq. 14's k in SI and the
  cost h), with the per-tick pieces on Python floats: ``task_velocity`` (v = P (x - x*)
  [+ xdot*], P = -diag(gains)), ``jacobian_flat`` (J(q), Eqs. 8-12) and ``limit_speed``.
* ``TaskLawSettings``: the scenario keys of those settings (``units``, ``P``, ``feedforward``,
  ``damping``, ``speed_limit``), with the paper-units conversion of P (``controllers.laws.units``).
* ``WithCost``: a law setting that chooses a registered cost (``cost``) and reads that cost's
  own keys (e.g. ``p1``, ``p2``); ``NullSpaceSettings`` adds the null-space gain ``k`` of Eq. 14.

Units (SI): q [m], x = [x, y, phi] ([m], [m], [rad]), gains [1/s], qdot [m/s].
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from operator import attrgetter
from typing import Any, ClassVar

from controllers.errors import ConfigError, InadmissibleError
from controllers.laws import registry, units
from controllers.laws.base import Controller, Floats
from controllers.laws.settings import CostSettings, LawSettings, Setting, setting
from controllers.model import checks
from controllers.model.kinematics import _jacobian_terms
from controllers.model.params import Params
from controllers.model.stack import Stack

__all__ = [
    "MARGIN",
    "NullSpaceSettings",
    "TaskController",
    "TaskLawSettings",
    "WithCost",
]

_sqrt = math.sqrt

MARGIN = Setting.number(lo=0.0, hi=0.05, unit="m", doc="distance kept from the joint limits")
"""Scenario key ``margin`` of the limit-aware laws (SNS, the global plan) [m]."""


def _slot(name: str, doc: str) -> property:
    """A read-only property giving the attribute ``name``."""
    return property(attrgetter(name), doc=doc)


class TaskController(Controller):
    """Base of the task-space laws: their settings in SI and the per-tick pieces of Eq. 13.

    Args:
        params: Robot parameters (L enters J).
        settings: A ``TaskLawSettings`` (None: the law's defaults, the paper's gains); with a
            ``NullSpaceSettings``, k (SI) and the cost h are read too (else k = 0, no cost).

    Raises:
        ConfigError: params or settings of the wrong kind, or settings that do not fit the
            robot (``LawSettings.check_params``).
    """

    __slots__ = ("_cost", "_ff", "_gains", "_k", "_lam", "_lam2", "_vmax")

    settings_class = LawSettings  # set to the law's own by register_law
    stack_variant: ClassVar[type[TaskController] | None] = None
    """The law's class for a ``Stack`` (any number of stages), None: the paper's robot only."""

    def __new__(cls, params: Params | Stack | None = None, *args: Any, **kwargs: Any):
        """A law with a ``stack_variant`` builds it for a stack (same settings, same keys)."""
        if isinstance(params, Stack) and cls.stack_variant is not None:
            cls = cls.stack_variant
        return super().__new__(cls)

    def __init__(self, params: Params, settings: TaskLawSettings | None = None) -> None:
        super().__init__(params, settings)
        s = self._settings
        self._ff = s.feedforward
        self._gains = s.gains_si()
        self._lam = s.damping
        self._lam2 = self._lam * self._lam
        self._vmax = s.speed_limit_si()
        if isinstance(s, NullSpaceSettings):
            self._k, self._cost = s.k_si(), s.build_cost(params)
        else:
            self._k, self._cost = 0.0, None

    # the settings as the law uses them (SI), read-only
    gains = _slot("_gains", "Diagonal of -P [1/s], 3 floats.")
    feedforward = _slot("_ff", "Whether xdot* is added to the task velocity (J^+ xdot*).")
    damping = _slot("_lam", "DLS factor lambda [-].")
    speed_limit = _slot("_vmax", "Largest |qdot_i| per actuator [m/s], 4 floats, or None.")
    k = _slot("_k", "Null-space gain k [m^2 / (s [h])] in SI (0: no null-space term, Eq. 13).")
    cost = _slot("_cost", "The secondary objective h (a registered cost), or None without k.")

    # --- pieces of every law, on Python floats --------------------------------------------
    def task_velocity(
        self, x: Floats, x_ref: Floats, xdot_ref: Floats | None
    ) -> tuple[float, float, float]:
        """v = P (x - x*) [+ xdot* with feedforward], P = -diag(gains) (Eq. 13's task term).

        Args:
            x: Measured pose ([m], [m], [rad]), 3 floats.
            x_ref: Reference pose, 3 floats.
            xdot_ref: Reference velocity ([m/s], [m/s], [rad/s]); needed with feedforward.

        Returns:
            v ([m/s], [m/s], [rad/s]).
        """
        g0, g1, g2 = self._gains
        v0 = -g0 * (x[0] - x_ref[0])
        v1 = -g1 * (x[1] - x_ref[1])
        v2 = -g2 * (x[2] - x_ref[2])
        if self._ff:
            if xdot_ref is None:
                raise ValueError("feedforward=True needs xdot_ref")
            v0 += xdot_ref[0]
            v1 += xdot_ref[1]
            v2 += xdot_ref[2]
        return v0, v1, v2

    def jacobian_flat(self, q: Floats) -> tuple[float, ...]:
        """J(q) row-major as 12 floats (Eqs. 8-12), or InadmissibleError outside the domain.

        Args:
            q: Actuator lengths [m], 4 floats.
        """
        rb1, rb2, rc1, rc2 = q
        try:
            j00, j01, j02, j03, j10, j11, j12, j13, j22, j23 = _jacobian_terms(
                rb1, rb2, rc1, rc2, self._params.L, _sqrt
            )
        except (ValueError, ZeroDivisionError):
            raise InadmissibleError(
                f"velocity(q = {[rb1, rb2, rc1, rc2]} m): J is undefined, the cable cross "
                "cannot close (needs rho_c1 rho_c2 < L^2 and |rho_c1 - rho_c2| < 2 L_A3B3)"
            ) from None
        return (j00, j01, j02, j03, j10, j11, j12, j13, 0.0, 0.0, j22, j23)

    def limit_speed(self, qd: list[float]) -> list[float]:
        """Scale qdot [m/s] uniformly so no |qdot_i| exceeds the speed limit (keeps the
        direction); unchanged without a limit."""
        vmax = self._vmax
        if vmax is not None:
            m = max(abs(a) / b for a, b in zip(qd, vmax, strict=True))
            if m > 1.0:  # scale the whole vector; clip only absorbs the last rounding
                qd = [min(max(a / m, -b), b) for a, b in zip(qd, vmax, strict=True)]
        return qd


# --- scenario settings ---------------------------------------------------------------------


def _speed_limit(value: Any, key: str, where: str) -> float | tuple[float, ...]:
    """A speed >= 0 [m/s] for all actuators, or 4 (all > 0, or all 0); 0 means no limit."""
    if isinstance(value, list | tuple):
        v = checks.vector(value, key, 4, where, lo=0.0, unit="m/s")
        if any(v) and not all(v):
            raise checks.fail(key, value, "4 speeds > 0 m/s (or 0 for no limit)", where)
        return v
    return checks.real(value, key, where, lo=0.0, unit="m/s")


@dataclass(frozen=True)
class TaskLawSettings(LawSettings):
    """The settings of the task term, shared by the built-in laws (Eq. 13).

    Attributes:
        units: "paper": P acts on errors in mm and deg, k is in the paper's units (mm^2/s for
            h_a), converted by ``controllers.laws.units``; "si": as written, SI.
        P: Magnitudes of the diagonal of -P (x, y, phi), 3 values > 0 [1/s].
        feedforward: Add J^+ xdot* (off in the paper).
        damping: Damped-least-squares factor lambda >= 0 (0: plain pseudo-inverse) [-].
        speed_limit: Largest actuator speed [m/s]: one value for all, or 4 (b1, b2, c1, c2);
            0 means none.
    """

    units: str = setting("paper", Setting.choice(("paper", "si"), doc="units of P and k"))
    P: tuple[float, float, float] = setting(
        (2.0, 2.0, 0.1), Setting.vector(3, lo=0.0, lo_open=True, doc="diagonal of -P")
    )
    feedforward: bool = setting(False, Setting.boolean(doc="add J^+ xdot*"))
    # any lambda >= 0 is a damped least squares (the scenario used to stop at 1, the
    # controllers did not: one range now, the controllers', see docs/plugins.md)
    damping: float = setting(0.0, Setting.number(lo=0.0, doc="DLS factor lambda [-]"))
    speed_limit: float | tuple[float, float, float, float] = setting(
        0.0,
        Setting.custom(
            _speed_limit,
            "a speed >= 0 m/s, or 4 speeds > 0 m/s (0: no limit)",
            unit="m/s",
            doc="largest actuator speed",
        ),
    )

    def gains_si(self) -> tuple[float, float, float]:
        """Diagonal of -P in SI [1/s] (conversion in controllers.laws.units)."""
        return tuple(units.gains_from_paper(self.P)) if self.units == "paper" else self.P

    def speed_limit_si(self) -> tuple[float, float, float, float] | None:
        """The largest |qdot_i| of each actuator [m/s], None when off."""
        v = self.speed_limit
        if isinstance(v, tuple):
            return v if any(v) else None
        return (v,) * 4 if v else None


@dataclass(frozen=True)
class WithCost(LawSettings):
    """A law setting choosing a registered cost h, whose own keys (e.g. ``p1``, ``p2`` for
    h_a) are read from the same section into ``cost_settings``.

    The cost's settings read through: ``settings.p1`` is ``settings.cost_settings.p1``.

    Attributes:
        cost: Registry name of the secondary cost (``controllers.laws.registry.cost_names()``).
        cost_settings: Its settings (default: the cost's defaults).
    """

    cost: str = setting("joint_limits", Setting.choice(registry.cost_names, doc="cost h"))
    cost_settings: CostSettings | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        cls = registry.cost_entry(self.cost).settings
        if self.cost_settings is None:
            object.__setattr__(self, "cost_settings", cls())
        elif type(self.cost_settings) is not cls:
            raise ConfigError(
                f"cost_settings = {self.cost_settings!r}: expected a {cls.__name__} "
                f"(the settings of cost {self.cost!r})"
            )

    def __getattr__(self, name: str) -> Any:
        cs = self.__dict__.get("cost_settings")
        if cs is not None and name in type(cs).specs():
            return getattr(cs, name)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    @classmethod
    def _cost_class(cls, mapping: Mapping[str, Any] | None) -> type[CostSettings] | None:
        name = (mapping or {}).get("cost", cls.default("cost"))
        return registry.cost_entry(name).settings if name in registry.cost_names() else None

    @classmethod
    def keys(cls, mapping: Mapping[str, Any] | None = None) -> tuple[str, ...]:
        """Own keys, then the chosen cost's (``cost`` in the mapping, else the default)."""
        cs = cls._cost_class(mapping)
        return (*super().keys(mapping), *(cs.specs() if cs else ()))

    @classmethod
    def _nested(cls, parsed: dict[str, Any], data: dict[str, Any], where: str) -> dict[str, Any]:
        cs = registry.cost_entry(parsed.get("cost", cls.default("cost"))).settings
        mine = {k: data.pop(k) for k in list(data) if k in cs.specs()}
        return {"cost_settings": cs.from_mapping(mine, where)}

    def to_dict(self) -> dict[str, Any]:
        """Own keys and the cost's, flat (as in the scenario file)."""
        return super().to_dict() | self.cost_settings.to_dict()

    def objective(self) -> CostSettings:
        """The chosen cost's settings."""
        return self.cost_settings

    def build_cost(self, params: Params) -> Any:
        """The chosen cost object, ``registry.make_cost(cost, params, **its settings)``."""
        return registry.make_cost(self.cost, params, **self.cost_settings.values())


@dataclass(frozen=True)
class NullSpaceSettings(WithCost, TaskLawSettings):
    """Task settings plus the null-space gain k and the cost h of Eq. 14.

    Attributes:
        k: Null-space gain >= 0 (0 gives Eq. 13), in the paper's units when units = "paper"
            ([mm^2/s] for a dimensionless h, [mm/(N s)] for the spring energy), else SI
            ([m^2/s], [m/(N s)]).
    """

    k: float = setting(1e6, Setting.number(lo=0.0, doc="null-space gain (0: Eq. 13)"))

    def k_si(self) -> float:
        """k in SI (m^2/s for h_a; m/(N s) for the spring energy)."""
        return units.k_from_paper(self.k, self.cost) if self.units == "paper" else self.k

    def k_text(self) -> str:
        """k for captions in the scenario's units, e.g. "k = 1e6 mm²/s"."""
        mant, exp = f"{self.k:.3e}".split("e")
        mant = mant.rstrip("0").rstrip(".")
        k = "0" if self.k == 0 else (f"{mant}e{int(exp)}" if abs(int(exp)) >= 3 else f"{self.k:g}")
        paper, si = registry.cost_entry(self.cost).cost.k_units
        return f"k = {k} {paper if self.units == 'paper' else si}"
