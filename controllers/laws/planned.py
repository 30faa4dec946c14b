"""Tracking a global plan: the task term of Eq. 13 plus a null-space pull towards q*(t).

``tensegrity_sim.preparation.global_plan`` computes offline a joint-space reference q*(t) along the
whole path (the self-motion minimising an integral cost, by dynamic programming). This controller,
numpy only like the rest of ``controllers``, tracks it:

    qdot = J^+(q) [P (x - x*) (+ xdot*)] + n n^T (K_q (q*(t) - q) + qdot*(t)),  P = -diag(gains),

with n the unit null vector of J(q) (I - J^+ J = n n^T). The first term is Eq. 13: the task
velocity J qdot = P (x - x*) (+ xdot*) is unchanged by the second term, which only moves along
the self-motion manifold: towards the plan at the rate K_q, with the plan's own velocity as
feed-forward. The plan is a table (t_k, q*_k, qdot*_k); ``set_time(t)`` interpolates it
linearly (and holds its ends), and the closed loop calls it before every ``velocity_list``.

Registered as law "global_plan" with its scenario keys (``PlanSettings``: the tracking gain and
the plan's grid); the plan itself is computed on the plant side, which registers the law's
preparation (``tensegrity_sim.preparation.registry``).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.errors import ConfigError
from controllers.laws.base import Floats
from controllers.laws.registry import register_law
from controllers.laws.settings import Setting, setting
from controllers.laws.task import MARGIN, TaskController, TaskLawSettings, WithCost
from controllers.model.linalg import null_terms, pinv_apply_terms
from controllers.model.params import Params

__all__ = ["PlanSettings", "PlannedController"]

_sqrt = math.sqrt


def _plan_arrays(
    plan_t: Sequence[float], plan_q: Sequence[Sequence[float]], plan_qdot
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    t = np.asarray(plan_t, dtype=float)
    q = np.asarray(plan_q, dtype=float)
    if t.ndim != 1 or len(t) < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ConfigError("plan_t: expected >= 2 finite, strictly increasing times [s]")
    if q.shape != (len(t), 4) or not np.all(np.isfinite(q)):
        raise ConfigError(f"plan_q: expected shape ({len(t)}, 4) of finite lengths [m]")
    if plan_qdot is None:
        qd = np.gradient(q, t, axis=0)
    else:
        qd = np.asarray(plan_qdot, dtype=float)
        if qd.shape != q.shape or not np.all(np.isfinite(qd)):
            raise ConfigError(f"plan_qdot: expected shape ({len(t)}, 4) of finite speeds [m/s]")
    return t, q, qd


class PlannedController(TaskController):
    """Eq. 13 plus a null-space pull towards a planned joint trajectory q*(t).

    qdot = J^+ [P (x - x*) (+ xdot*)] + n n^T (K_q (q*(t) - q) + qdot*(t)), then the optional
    speed limit (uniform scaling, as for Eqs. 13-14).

    Args:
        params: Robot parameters.
        settings: ``PlanSettings`` (None: the paper's gains, K_q = 2 1/s); its ``k_q`` is the
            null-space tracking gain K_q [1/s] (time constant 1/K_q of the self-motion error).
        plan_t: Plan times t_k [s], shape (n,), strictly increasing.
        plan_q: q*(t_k) [m], shape (n, 4).
        plan_qdot: dq*/dt(t_k) [m/s], shape (n, 4); default finite differences of plan_q.

    Raises:
        ConfigError: params or settings of the wrong kind, or a malformed plan.
    """

    __slots__ = ("_i", "_k_q", "_last", "_n", "_q", "_q_ref", "_qd", "_qdot_ref", "_t", "_t0")

    def __init__(
        self,
        params: Params,
        settings: PlanSettings | None = None,
        *,
        plan_t: Sequence[float],
        plan_q: Sequence[Sequence[float]],
        plan_qdot: Sequence[Sequence[float]] | None = None,
    ) -> None:
        super().__init__(params, settings)
        t, q, qd = _plan_arrays(plan_t, plan_q, plan_qdot)
        self._k_q = self._settings.k_q
        # Python floats: set_time and velocity_list run every control tick
        self._t = t.tolist()
        self._q = [tuple(r) for r in q.tolist()]
        self._qd = [tuple(r) for r in qd.tolist()]
        self._n = len(self._t)
        self._t0 = self._t[0]
        self._i = 0
        self._last = math.nan
        self.set_time(self._t0)

    # --- the plan -------------------------------------------------------------------------

    def set_time(self, t: float) -> None:
        """Select the plan at time t [s]: linear interpolation of q* and qdot*, ends held.

        Before t_0 the plan holds q*(t_0) with qdot* = 0; after t_(n-1), q*(t_(n-1)), 0.
        """
        ts = self._t
        if t <= ts[0] or t >= ts[-1]:
            k = 0 if t <= ts[0] else self._n - 1
            self._q_ref, self._qdot_ref = self._q[k], (0.0, 0.0, 0.0, 0.0)
            self._last = t
            return
        i = self._i  # time advances tick by tick: try the last segment first
        if not (ts[i] <= t < ts[i + 1]):
            i = bisect.bisect_right(ts, t) - 1
            self._i = i
        f = (t - ts[i]) / (ts[i + 1] - ts[i])
        a, b = self._q[i], self._q[i + 1]
        da, db = self._qd[i], self._qd[i + 1]
        g = 1.0 - f
        self._q_ref = (
            g * a[0] + f * b[0],
            g * a[1] + f * b[1],
            g * a[2] + f * b[2],
            g * a[3] + f * b[3],
        )
        self._qdot_ref = (
            g * da[0] + f * db[0],
            g * da[1] + f * db[1],
            g * da[2] + f * db[2],
            g * da[3] + f * db[3],
        )
        self._last = t

    @property
    def reference(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """(q*(t), qdot*(t)) selected by the last ``set_time`` ([m], [m/s])."""
        return self._q_ref, self._qdot_ref

    @property
    def time(self) -> float:
        """The time of the last ``set_time`` [s]."""
        return self._last

    @property
    def plan_q(self) -> np.ndarray:
        """The plan's q*(t_k) [m], shape (n, 4)."""
        return np.array(self._q)

    @property
    def plan_t(self) -> np.ndarray:
        """The plan's times t_k [s], shape (n,)."""
        return np.array(self._t)

    @property
    def k_q(self) -> float:
        """Null-space tracking gain [1/s]."""
        return self._k_q

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}(plan of {self._n} samples over [{self._t[0]:g}, "
            f"{self._t[-1]:g}] s, {self._settings!r})"
        )

    # --- the law ----------------------------------------------------------------------------

    def velocity_list(
        self, q: Floats, x: Floats, x_ref: Floats, xdot_ref: Floats | None = None
    ) -> list[float]:
        """qdot = J^+ [P (x - x*) (+ xdot*)] + n n^T (K_q (q* - q) + qdot*) on Python floats
        (arguments and result in ``Controller.velocity_list``).

        Raises:
            InadmissibleError: q outside the model's domain (the cable cross cannot close).
            ValueError: feedforward without xdot_ref.
        """
        rb1, rb2, rc1, rc2 = q
        v0, v1, v2 = self.task_velocity(x, x_ref, xdot_ref)
        j = self.jacobian_flat(q)
        qd = pinv_apply_terms(j, v0, v1, v2, self._lam2)
        n0, n1, n2, n3 = null_terms(j, _sqrt)
        r, rd, kq = self._q_ref, self._qdot_ref, self._k_q
        s = (
            n0 * (kq * (r[0] - rb1) + rd[0])
            + n1 * (kq * (r[1] - rb2) + rd[1])
            + n2 * (kq * (r[2] - rc1) + rd[2])
            + n3 * (kq * (r[3] - rc2) + rd[3])
        )
        qd = [qd[0] + s * n0, qd[1] + s * n1, qd[2] + s * n2, qd[3] + s * n3]
        return self.limit_speed(qd)


@dataclass(frozen=True)
class PlanSettings(WithCost, TaskLawSettings):
    """Scenario keys of law "global_plan": the task settings, the cost h the plan minimises
    (``WithCost``), the tracking gain and the plan's grid.

    Attributes:
        k_q: Null-space gain towards the planned q*(t) [1/s].
        margin: Joint margin the plan keeps on every sample [m].
        plan_dt: Time step of the plan's grid along the path [s].
        plan_n_a: Grid points over the self-motion parameter a at each plan step.
        plan_qdot_max: Largest actuator speed the plan's self-motion may ask for [m/s].
    """

    k_q: float = setting(
        2.0, Setting.number(lo=0.0, hi=1e3, unit="1/s", doc="null-space gain towards q*(t)")
    )
    margin: float = setting(1e-3, MARGIN)
    plan_dt: float = setting(
        0.1, Setting.number(lo=0.0, hi=10.0, lo_open=True, unit="s", doc="plan time step")
    )
    plan_n_a: int = setting(
        401, Setting.integer(lo=3, hi=100_000, doc="grid points over a per plan step")
    )
    plan_qdot_max: float = setting(
        0.02,
        Setting.number(lo=0.0, hi=1.0, lo_open=True, unit="m/s", doc="self-motion speed bound"),
    )

    def label(self) -> str:
        """E.g. "global plan, h_a"."""
        return f"global plan, {self.cost_settings.label()}"

    def caption(self) -> str:
        """The law, its tracking gain and the planned cost."""
        return (
            f"global plan (DP over the self-motion),  k_q = {self.k_q:g} 1/s, plan on {self.cost}"
        )


register_law("global_plan", PlannedController, PlanSettings)
