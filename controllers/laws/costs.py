"""Secondary objectives h(q) for the gradient projection method (Eq. 14).

Each cost is a small frozen dataclass with

* ``value(q)`` -> h [unit], q [m] of shape (4,) (a float) or (n, 4) (an array of shape (n,));
* ``gradient(q)`` -> dh/dq [unit/m], shape (4,) or (n, 4);
* ``gradient_list(q)`` -> the same gradient for one configuration as a list of 4 Python floats,
  from a list of 4 floats: the control loop's fast path (no numpy per tick);
* class attributes ``name`` (the registry key), ``unit`` (unit of h), ``gradient_unit``,
  ``h_paper_to_si`` (factor taking h from the paper's units to SI, ``controllers.laws.units``) and
  ``k_units`` (the unit of the null-space gain k in the paper's units and in SI).

Each cost has a settings dataclass (its scenario keys, e.g. ``p1``, ``p2`` for h_a) and is
registered by name (``controllers.laws.registry``): ``COSTS`` maps names to classes and
``make_cost(name, params, **settings)`` builds one, raising ConfigError on unknown names or
settings. q = ``[rho_b1, rho_b2, rho_c1, rho_c2]`` [m] for the paper's robot; for a stack
(``controllers.model.stack.Stack``) its 2N lengths bottom-up, each cost generalised stage by
stage (h_a's p1 weighs the bar actuators, p2 the cable ones, normalised by the number of
actuators; the spring energy sums every cross's).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np

from controllers.laws.registry import COSTS, make_cost, register_cost
from controllers.laws.settings import CostSettings, Setting, setting
from controllers.model import kinematics, stack_kinematics, stack_statics, statics
from controllers.model.kinematics import _as_q
from controllers.model.stack import Robot, Stack

__all__ = [
    "COSTS",
    "Cost",
    "DistanceToLimitsCost",
    "DistanceToLimitsSettings",
    "JointLimitCost",
    "JointLimitSettings",
    "SpringEnergyCost",
    "SpringEnergySettings",
    "make_cost",
]

_DIMENSIONLESS_K = ("mm²/s", "m²/s")  # k of a dimensionless h: [length^2/s]


def _q_of(q: np.ndarray, params: Robot) -> np.ndarray:
    """q as an array of the robot's shape: (4,) or (n, 4) for the paper's, (2N,) or (n, 2N)."""
    return stack_kinematics.as_q(q, params) if isinstance(params, Stack) else _as_q(q)


@runtime_checkable
class Cost(Protocol):
    """What the controllers and ``ik`` need from a secondary objective h(q)."""

    name: ClassVar[str]
    unit: ClassVar[str]

    def value(self, q: np.ndarray) -> float | np.ndarray:
        """h(q) [unit]."""
        ...

    def gradient(self, q: np.ndarray) -> np.ndarray:
        """dh/dq [unit/m], shape of q."""
        ...

    def gradient_list(self, q: list[float]) -> list[float]:
        """dh/dq [unit/m] as 4 Python floats, from 4 Python floats [m]."""
        ...


_WEIGHT = Setting.number(lo=0.0, doc="weight in h_a (Eq. 15) [-]")
_EPS = Setting.number(
    lo=0.0, hi=0.5, lo_open=True, hi_open=True, doc="barrier's switch point, fraction of a stroke"
)


@dataclass(frozen=True)
class JointLimitSettings(CostSettings):
    """Scenario keys of h_a (Eq. 15).

    Attributes:
        p1: Weight of the bar actuators [-].
        p2: Weight of the cable actuators [-].
    """

    p1: float = setting(1.0, _WEIGHT)
    p2: float = setting(1.0, _WEIGHT)
    symbol: ClassVar[str] = "h_a"


@dataclass(frozen=True)
class SpringEnergySettings(CostSettings):
    """The spring energy has no settings of its own."""

    symbol: ClassVar[str] = "U"


@dataclass(frozen=True)
class DistanceToLimitsSettings(CostSettings):
    """Scenario keys of the barrier h_d.

    Attributes:
        eps: Where the barrier switches to its quadratic continuation, fraction of a stroke [-].
    """

    eps: float = setting(1e-3, _EPS)
    symbol: ClassVar[str] = "barrier"


@dataclass(frozen=True)
class JointLimitCost:
    """Distance to the middle of the actuator strokes, Eq. 15 (Liegeois 1977) [dimensionless].

    h_a = 1/4 sum_{i=1,2} [ p1 ((rho_bi - alpha_b) / (rho_bmax - alpha_b))^2
                          + p2 ((rho_ci - alpha_c) / (rho_cmax - alpha_c))^2 ],
    alpha_b = (rho_bmax + rho_bmin)/2, alpha_c = (rho_cmax + rho_cmin)/2.

    h_a = 0 at the centre of the joint box and p1/4 (resp. p2/4) per actuator at its limit.
    For a stack: h_a = 1/(2N) sum over its 2N actuators of p ((rho - alpha)/(rho_max - alpha))^2,
    p = p1 for a bar actuator, p2 for a cable one.

    Attributes:
        params: The robot (the strokes are read from it).
        p1: Weight of the bar actuators [dimensionless].
        p2: Weight of the cable actuators [dimensionless].
        centre: alpha of each actuator (b1, b2, c1, c2) [m], derived.
        coef: Weight / (4 (rho_max - alpha)^2) of each actuator [1/m^2], derived:
            h_a = sum coef_i (rho_i - centre_i)^2.
    """

    params: Robot
    p1: float = 1.0
    p2: float = 1.0
    name: ClassVar[str] = "joint_limits"
    unit: ClassVar[str] = "1"
    gradient_unit: ClassVar[str] = "1/m"
    h_paper_to_si: ClassVar[float] = 1.0  # h_a is dimensionless
    k_units: ClassVar[tuple[str, str]] = _DIMENSIONLESS_K
    centre: tuple[float, ...] = field(init=False, repr=False, compare=False)
    coef: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        p1 = _WEIGHT.check(self.p1, "p1")
        p2 = _WEIGHT.check(self.p2, "p2")
        object.__setattr__(self, "p1", p1)
        object.__setattr__(self, "p2", p2)
        lo, hi = self.params.q_min, self.params.q_max
        centre = tuple(0.5 * (a + b) for a, b in zip(lo, hi, strict=True))
        if isinstance(self.params, Stack):
            w = tuple(p2 if s.is_cables else p1 for s in self.params.stages for _ in (1, 2))
        else:
            w = (p1, p1, p2, p2)
        n = float(len(w))  # the paper's 1/4: one over the number of actuators
        # h_a = sum_i c_i (q_i - alpha_i)^2 with c_i = w_i / (n (max_i - alpha_i)^2)
        coef = tuple(wi / (n * (b - c) ** 2) for wi, b, c in zip(w, hi, centre, strict=True))
        object.__setattr__(self, "centre", centre)
        object.__setattr__(self, "coef", coef)

    def value(self, q: np.ndarray) -> float | np.ndarray:
        """h_a(q), Eq. 15 [dimensionless].

        Args:
            q: Actuator lengths [m], shape (4,) or (n, 4) (a stack: (2N,) or (n, 2N)).

        Returns:
            A float, or an array of shape (n,).
        """
        q = _q_of(q, self.params)
        h = np.sum(np.asarray(self.coef) * (q - np.asarray(self.centre)) ** 2, axis=-1)
        return float(h) if q.ndim == 1 else h

    def gradient(self, q: np.ndarray) -> np.ndarray:
        """dh_a/dq_i = 2 c_i (q_i - alpha_i), c_i = p_i / (4 (max_i - alpha_i)^2) [1/m].

        Args:
            q: Actuator lengths [m], shape (4,) or (n, 4) (a stack: (2N,) or (n, 2N)).

        Returns:
            Shape of q.
        """
        q = _q_of(q, self.params)
        return 2.0 * np.asarray(self.coef) * (q - np.asarray(self.centre))

    def gradient_list(self, q: list[float]) -> list[float]:
        """Fast path of ``gradient`` for one configuration: 4 floats [m] -> 4 floats [1/m]
        (a stack: 2N floats)."""
        if len(q) != 4:
            return [2.0 * c * (x - a) for c, a, x in zip(self.coef, self.centre, q, strict=True)]
        c0, c1, c2, c3 = self.coef
        a0, a1, a2, a3 = self.centre
        q0, q1, q2, q3 = q
        return [
            2.0 * c0 * (q0 - a0),
            2.0 * c1 * (q1 - a1),
            2.0 * c2 * (q2 - a2),
            2.0 * c3 * (q3 - a3),
        ]


@dataclass(frozen=True)
class SpringEnergyCost:
    """Elastic energy U1 + U2 stored at the analytic equilibrium (Eqs. 1, 2, 4) [J].

    U = 2 K (s - l0b)^2 + K (a - l0c)^2 with s = |q_b|/2 (Eq. 1), a = sqrt(L^2 - rho_c1 rho_c2)
    (Eq. 2); see ``statics.potential_energy``. Minimising it lowers the spring tensions. For a
    stack: the sum over its crosses (``stack_statics.potential_energy``).

    Attributes:
        params: The robot.
    """

    params: Robot
    name: ClassVar[str] = "spring_energy"
    unit: ClassVar[str] = "J"
    gradient_unit: ClassVar[str] = "N"
    h_paper_to_si: ClassVar[float] = 1e-3  # [N mm] -> [J]
    k_units: ClassVar[tuple[str, str]] = ("mm/(N s)", "m/(N s)")

    def value(self, q: np.ndarray) -> float | np.ndarray:
        """U1 + U2 [J] for q [m] of shape (4,) (a float) or (n, 4) (shape (n,))."""
        if isinstance(self.params, Stack):
            u = stack_statics.potential_energy(q, self.params)
        else:
            u = statics.potential_energy(q, self.params)
        return float(u) if np.ndim(u) == 0 else u

    def gradient(self, q: np.ndarray) -> np.ndarray:
        """d(U1 + U2)/dq [N], shape of q; see ``statics.potential_energy_gradient``."""
        if isinstance(self.params, Stack):
            return stack_statics.potential_energy_gradient(q, self.params)
        return statics.potential_energy_gradient(q, self.params)

    def gradient_list(self, q: list[float]) -> list[float]:
        """Fast path of ``gradient``: 4 floats [m] -> 4 floats [N].

        dU/drho_bi = K (s - l0b) rho_bi / s;  dU/drho_c1 = -K (a - l0c) rho_c2 / a (1 <-> 2).
        A stack: its 2N floats, through ``gradient``.
        """
        p = self.params
        if isinstance(p, Stack):
            return self.gradient(np.asarray(q, dtype=float)).tolist()
        rb1, rb2, rc1, rc2 = q
        s = kinematics.bar_cross_side(rb1, rb2)
        a = kinematics.cable_cross_spring(rc1, rc2, p.L)
        tb = p.K * (s - p.l0b) / s
        tc = -p.K * (a - p.l0c) / a
        return [tb * rb1, tb * rb2, tc * rc2, tc * rc1]


@dataclass(frozen=True)
class DistanceToLimitsCost:
    """Barrier on the actuator strokes, normalised to 1 at the centre of the box [dimensionless].

    h_d = 1/n sum_i (d_i / 4) (f(q_i - q_min,i) + f(q_max,i - q_i)),  d_i = q_max,i - q_min,i,
    over the n actuators (the paper's robot: n = 4),

    with f(r) = 1/r. Each term is 1 at the centre of its stroke and grows like 1/r towards the
    limits, so, unlike h_a (Eq. 15), it barely acts in the middle of the box and strongly near
    a limit. Closer than m_i = eps d_i to a limit (and past it), f is continued by its
    second-order Taylor polynomial at m_i, f(r) = 1/m - (r - m)/m^2 + (r - m)^2/m^3: h_d and
    its gradient stay finite when a saturated servo reports a length on (or past) a limit,
    f stays C2 and keeps pushing inwards.

    Attributes:
        params: The robot.
        eps: Where the barrier switches to its quadratic continuation, as a fraction of each
            stroke [dimensionless].
    """

    params: Robot
    eps: float = 1e-3
    name: ClassVar[str] = "distance_to_limits"
    unit: ClassVar[str] = "1"
    gradient_unit: ClassVar[str] = "1/m"
    h_paper_to_si: ClassVar[float] = 1.0  # dimensionless
    k_units: ClassVar[tuple[str, str]] = _DIMENSIONLESS_K

    def __post_init__(self) -> None:
        object.__setattr__(self, "eps", _EPS.check(self.eps, "eps"))

    def _terms(self, q: np.ndarray, deriv: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """f (or f') at the distances to the lower and upper limits, and the strokes d."""
        lo, hi = np.asarray(self.params.q_min), np.asarray(self.params.q_max)
        d = hi - lo
        m = self.eps * d
        out = []
        for r in (q - lo, hi - q):
            far = r >= m
            rs = np.where(far, r, m)  # no division by ~0 in the branch not taken
            u = r - m
            if deriv:
                out.append(np.where(far, -1.0 / rs**2, -1.0 / m**2 + 2.0 * u / m**3))
            else:
                out.append(np.where(far, 1.0 / rs, 1.0 / m - u / m**2 + u * u / m**3))
        return out[0], out[1], d

    def value(self, q: np.ndarray) -> float | np.ndarray:
        """h_d(q) [dimensionless] for q [m] of shape (4,) (a float) or (n, 4) (shape (n,))."""
        q = _q_of(q, self.params)
        fl, fu, d = self._terms(q, deriv=False)
        h = np.sum(d * (fl + fu), axis=-1) / (4.0 * len(d))  # the paper's robot: 1/16
        return float(h) if q.ndim == 1 else h

    def gradient(self, q: np.ndarray) -> np.ndarray:
        """dh_d/dq_i = d_i / 16 (f'(q_i - q_min,i) - f'(q_max,i - q_i)) [1/m], shape of q.

        f'(r) = -1/r^2 (r >= m), -1/m^2 + 2 (r - m)/m^3 (r < m).
        """
        q = _q_of(q, self.params)
        gl, gu, d = self._terms(q, deriv=True)
        return d * (gl - gu) / (4.0 * len(d))

    def gradient_list(self, q: list[float]) -> list[float]:
        """Fast path of ``gradient``: 4 floats [m] -> 4 floats [1/m]."""
        out = []
        norm = 4.0 * len(q)  # the paper's robot: 16
        for qi, lo, hi in zip(q, self.params.q_min, self.params.q_max, strict=True):
            d = hi - lo
            m = self.eps * d
            g = 0.0
            for r, sign in ((qi - lo, 1.0), (hi - qi, -1.0)):
                fp = -1.0 / (r * r) if r >= m else -1.0 / (m * m) + 2.0 * (r - m) / (m * m * m)
                g += sign * fp
            out.append(d * g / norm)
        return out


register_cost("joint_limits", JointLimitCost, JointLimitSettings)
register_cost("spring_energy", SpringEnergyCost, SpringEnergySettings)
register_cost("distance_to_limits", DistanceToLimitsCost, DistanceToLimitsSettings)
