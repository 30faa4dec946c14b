"""Cost ``pull_balance`` (h_T, tension centring) for Eq. 14: the paper's robot's two cables kept
taut by the self-motion (``controllers.laws.costs`` for the protocol every cost follows).

Its own module so that ``costs`` stays one concept (the joint and spring costs that any stack
takes); it registers itself when imported (``controllers/__init__.py`` imports it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from controllers.errors import ConfigError
from controllers.laws.costs import _DIMENSIONLESS_K, JointLimitCost
from controllers.laws.registry import register_cost
from controllers.laws.settings import CostSettings, Setting, setting
from controllers.model import tension
from controllers.model.kinematics import _as_q
from controllers.model.stack import Robot, Stack

__all__ = ["PullBalanceCost", "PullBalanceSettings"]


@dataclass(frozen=True)
class PullBalanceSettings(CostSettings):
    """Scenario keys of the tension-centring cost h_T.

    Attributes:
        pull_ref: The pull scale T_ref [N].
        joint_weight: Weight of h_a (Eq. 15, p1 = p2 = 1) added to it [-].
    """

    pull_ref: float = setting(
        5.0, Setting.number(lo=0.0, lo_open=True, unit="N", doc="pull scale of h_T")
    )
    joint_weight: float = setting(0.0, Setting.number(lo=0.0, doc="weight of h_a in h_T [-]"))
    symbol: ClassVar[str] = "h_T"


@dataclass(frozen=True)
class PullBalanceCost:
    """Tension centring: h_T = 1/4 sum_i (T_ref / T_i)^2 + w h_a [dimensionless].

    T_i = the cable pulls at the free equilibrium (``controllers.model.tension.pull_terms``);
    minimising h_T raises the smaller pull first (the self-motion towards taut cables), and w
    h_a (Eq. 15, p1 = p2 = 1) keeps the joints centred as well. Where a pull is <= 0 (outside
    the admissible set) h_T is continued by its value and slope at T_ref / 100.

    Attributes:
        params: Robot parameters.
        pull_ref: T_ref [N].
        joint_weight: w [-].
    """

    params: Robot
    pull_ref: float = 5.0
    joint_weight: float = 0.0
    name: ClassVar[str] = "pull_balance"
    unit: ClassVar[str] = "1"
    gradient_unit: ClassVar[str] = "1/m"
    h_paper_to_si: ClassVar[float] = 1.0  # dimensionless
    k_units: ClassVar[tuple[str, str]] = _DIMENSIONLESS_K

    def __post_init__(self) -> None:
        if isinstance(self.params, Stack):  # its two cables are the paper robot's c1, c2
            raise ConfigError("controller.cost = 'pull_balance' is defined for the paper's "
                              "two-stage robot only; a stack takes 'distance_to_limits', "
                              "'joint_limits' or 'spring_energy'")  # fmt: skip

    def _pulls(self, q: np.ndarray):
        p = self.params
        return tension.pull_terms(q[..., 2], q[..., 3], p.K, p.l0c, p.L, np.sqrt)

    def value(self, q: np.ndarray) -> float | np.ndarray:
        """h_T(q) for q [m] of shape (4,) (a float) or (n, 4) (shape (n,))."""
        q = _as_q(q)
        c1, c2, *_ = self._pulls(q)
        lo = self.pull_ref / 100.0
        h = sum(self._f(np.asarray(c), lo) for c in (c1, c2))
        if self.joint_weight:
            h = h + self.joint_weight * JointLimitCost(self.params).value(q)
        return float(h) if q.ndim == 1 else h

    def _f(self, T: np.ndarray, lo: float) -> np.ndarray:
        r = self.pull_ref
        above = 0.25 * (r / np.maximum(T, lo)) ** 2
        below = 0.25 * (r / lo) ** 2 - 0.5 * r * r / lo**3 * (T - lo)  # its tangent at lo
        return np.where(lo <= T, above, below)

    def _df(self, T, lo: float):
        r = self.pull_ref
        return -0.5 * r * r / max(T, lo) ** 3 if np.ndim(T) == 0 else (
            -0.5 * r * r / np.maximum(T, lo) ** 3)  # fmt: skip

    def gradient(self, q: np.ndarray) -> np.ndarray:
        """dh_T/dq [1/m], shape of q: -1/2 T_ref^2 sum_i (dT_i/dq) / T_i^3 (+ w dh_a/dq)."""
        q = _as_q(q)
        c1, c2, d11, d12, d21, d22 = self._pulls(q)
        lo = self.pull_ref / 100.0
        f1, f2 = self._df(c1, lo), self._df(c2, lo)
        z = np.zeros_like(np.asarray(c1))
        g = np.stack([z, z, f1 * d11 + f2 * d21, f1 * d12 + f2 * d22], axis=-1)
        if self.joint_weight:
            g = g + self.joint_weight * JointLimitCost(self.params).gradient(q)
        return g

    def gradient_list(self, q: list[float]) -> list[float]:
        """Fast path of ``gradient``: 4 floats [m] -> 4 floats [1/m]."""
        p = self.params
        c1, c2, d11, d12, d21, d22 = tension.pull_terms(q[2], q[3], p.K, p.l0c, p.L)
        lo = self.pull_ref / 100.0
        f1, f2 = self._df(c1, lo), self._df(c2, lo)
        g = [0.0, 0.0, f1 * d11 + f2 * d21, f1 * d12 + f2 * d22]
        if self.joint_weight:
            ga = JointLimitCost(p).gradient_list(q)
            g = [a + self.joint_weight * b for a, b in zip(g, ga, strict=True)]
        return g


register_cost("pull_balance", PullBalanceCost, PullBalanceSettings)
