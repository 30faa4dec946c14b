"""Limit-aware redundancy resolution: hard actuator limits with the RCM task kept (SNS).

Eq. 14 only *discourages* the limits (the gradient of h_a); when the path needs a joint beyond
its stroke the loop clips the command and the RCM task is distorted. Here the limits are hard
constraints of each tick's velocity, in the spirit of Saturation in the Null Space (Flacco,
De Luca, Khatib 2012), solved exactly for this 3x4 case:

    maximise lambda in [0, 1], then minimise |s - s_h|, over (lambda, s), subject to
    qdot = lambda J^+ v + s n,          (so J qdot = lambda v: the task, scaled by lambda)
    lo_i <= qdot_i <= hi_i              (actuator limits as velocity bounds, i = 1..4)
    ds/dt, da/dt within their bounds    (the springs' ranges, linearised, optional)

with v = P (x - x*) (+ xdot*) the task velocity of Eq. 13, n the unit null vector of J (the
null space is one-dimensional) and s_h = -k n^T grad h the secondary task of Eq. 14. The
position limits become velocity bounds over a horizon T (a few control periods):

    lo_i = max(-vmax_i, (q_min,i + margin - q_i) / T),
    hi_i = min(vmax_i, (q_max,i - margin - q_i) / T),

so q_i approaches q_min,i + margin at most exponentially with time constant T and never crosses
it (for T >= the control period). Each constraint reads alpha lambda + beta s <= gamma; the
problem has two unknowns and is solved in closed form:

1. lambda = 1 feasible (the s-interval [max of the lower bounds, min of the upper bounds] is not
   empty): s = clip(s_h, s_lo, s_hi). J qdot = v exactly (damping = 0): the task is untouched,
   only the secondary task is saturated.
2. Otherwise the task itself is infeasible: Fourier-Motzkin elimination of s leaves bounds on
   lambda from every pair (lower bound on s, upper bound on s); lambda is the largest feasible
   value and s is clipped into its (then usually one-point) interval. The tick is counted
   (``infeasible_ticks``), ``last_scale`` < 1 and, with ``set_time``, the intervals of time are
   recorded (``infeasible_intervals``): the task is scaled, and it is *reported*, not hidden.
3. If even lambda = 0 is infeasible (q already inside the margin band with bounds that cannot
   all be met), the position bounds are relaxed to "do not go further out" (lo_i <= 0 <= hi_i)
   and the tick is counted in ``relaxed_ticks``.

Everything per tick is Python floats (about 10-15 us). The law is registered as "sns" with its
scenario keys (``SnsSettings``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from controllers.laws.base import Floats
from controllers.laws.registry import register_law
from controllers.laws.settings import Setting, setting
from controllers.laws.task import MARGIN, NullSpaceSettings, TaskController
from controllers.model import checks
from controllers.model.kinematics import bar_cross_side, cable_cross_spring
from controllers.model.linalg import null_terms, pinv_apply_terms
from controllers.model.params import Params

__all__ = ["DEFAULT_SPEED", "SnsController", "SnsSettings", "solve_scaled_task"]

DEFAULT_SPEED = 0.02
"""Default hard bound on |qdot_i| of the SNS controller [m/s] (4x the paper's path speed; in
the MuJoCo plant a 50 mm/s step of a cable's speed slackens it for a fraction of a second)."""

_sqrt = math.sqrt
_EPS = 1e-12  # |beta| below this: the constraint does not involve s


def _lam_bounds(c: float, r: float, lo: float, hi: float) -> tuple[float, float] | None:
    """[lo, hi] narrowed by the constraint c lam <= r; None when no lam meets it."""
    if c > _EPS:
        return lo, min(hi, r / c)
    if c < -_EPS:
        return max(lo, r / c), hi
    return None if r < -1e-15 else (lo, hi)


def solve_scaled_task(
    rows: Sequence[tuple[float, float, float]], s_pref: float
) -> tuple[float, float, bool]:
    """The 2-variable problem of the module docstring: max lambda in [0, 1], then s nearest s_pref.

    Args:
        rows: Constraints (alpha, beta, gamma) meaning alpha lambda + beta s <= gamma.
        s_pref: Preferred null-space coordinate s_h [m/s].

    Returns:
        (lambda, s, feasible); when no lambda in [0, 1] satisfies every row, feasible is False
        (and lambda, s are not a solution: the caller relaxes the rows).
    """
    # lambda = 1 first: the usual, feasible case costs one pass
    s_lo, s_hi, ok = -math.inf, math.inf, True
    for al, be, ga in rows:
        if be > _EPS:
            v = (ga - al) / be
            if v < s_hi:
                s_hi = v
        elif be < -_EPS:
            v = (ga - al) / be
            if v > s_lo:
                s_lo = v
        elif al > ga + 1e-15:
            ok = False
    if ok and s_lo <= s_hi:
        return 1.0, min(max(s_pref, s_lo), s_hi), True
    # Fourier-Motzkin: s <= g_u - a_u lam (beta > 0), s >= g_l - a_l lam (beta < 0)
    lam_lo, lam_hi = 0.0, 1.0
    ups, lows = [], []
    for al, be, ga in rows:
        if be > _EPS:
            ups.append((ga / be, al / be))
        elif be < -_EPS:
            lows.append((ga / be, al / be))
        elif (bounds := _lam_bounds(al, ga, lam_lo, lam_hi)) is None:
            return 0.0, s_pref, False
        else:
            lam_lo, lam_hi = bounds
    for gl, a_l in lows:
        for gu, a_u in ups:
            # (a_u - a_l) lam <= g_u - g_l
            if (bounds := _lam_bounds(a_u - a_l, gu - gl, lam_lo, lam_hi)) is None:
                return 0.0, s_pref, False
            lam_lo, lam_hi = bounds
    if lam_lo > lam_hi + 1e-12:
        return 0.0, s_pref, False
    lam = max(lam_hi, 0.0)
    s_lo = max((g - a * lam for g, a in lows), default=-math.inf)
    s_hi = min((g - a * lam for g, a in ups), default=math.inf)
    # s_lo > s_hi only by round-off (the interval is then a single point)
    s = 0.5 * (s_lo + s_hi) if s_lo > s_hi else min(max(s_pref, s_lo), s_hi)
    return lam, s, True


class SnsController(TaskController):
    """Eq. 14 with hard actuator limits and SNS task scaling (module docstring).

    qdot = lambda J^+ [P (x - x*) (+ xdot*)] + s n,  P = -diag(gains), with lambda = 1 and
    s = clip(-k n^T grad h, s_lo, s_hi) whenever the velocity bounds allow the full task,
    else the largest lambda < 1 that they allow (reported in ``last_scale``,
    ``infeasible_ticks``, ``infeasible_intervals``).

    Args:
        params: Robot parameters (L enters J; the strokes and spring ranges are the limits).
        settings: ``SnsSettings`` (None: Eq. 14's defaults, 1 mm margins, a 20 ms horizon).
            Its speed limit is enforced as hard bounds (with task scaling, not by scaling qdot
            afterwards); none gives ``DEFAULT_SPEED`` (0.02 m/s, 4x the paper's path speed):
            the bounds must be finite, since with only the position bounds the far side of a
            stroke allows (q_max - q)/T ~ metres per second and, next to a limit, the nearly
            singular reduced Jacobian would use it.

    Raises:
        ConfigError: params or settings of the wrong kind, or margins that leave nothing of
            a stroke or a spring range (``SnsSettings.check_params``).
    """

    __slots__ = (
        "_T",
        "_bad_tick",
        "_hi",
        "_lo",
        "_springs",
        "_srange",
        "_t",
        "infeasible_intervals",
        "infeasible_ticks",
        "last_active",
        "last_scale",
        "min_scale",
        "relaxed_ticks",
        "ticks",
    )

    def __init__(self, params: Params, settings: SnsSettings | None = None) -> None:
        super().__init__(params, settings)
        s = self._settings
        if self._vmax is None:
            self._vmax = (DEFAULT_SPEED,) * 4
        self._T = s.horizon
        self._springs = s.spring_limits
        self._lo = tuple(v + s.margin for v in params.q_min)
        self._hi = tuple(v - s.margin for v in params.q_max)
        sm = s.spring_margin
        self._srange = (
            params.l0b + sm,
            params.l0b + params.delta_eb - sm,
            params.l0c + sm,
            params.l0c + params.delta_ec - sm,
        )
        self._t = math.nan
        self.reset_stats()

    # --- reporting --------------------------------------------------------------------------

    def reset_stats(self) -> None:
        """Zero the counters (``ticks``, ``infeasible_ticks``, ``relaxed_ticks``, intervals)."""
        self.ticks = 0
        self.infeasible_ticks = 0
        self.relaxed_ticks = 0
        self.last_scale = 1.0
        self.min_scale = 1.0
        self.last_active: tuple[int, ...] = ()
        self.infeasible_intervals: list[list[float]] = []  # [t_first, t_last] [s]
        self._bad_tick = -2

    def set_time(self, t: float) -> None:
        """Record the simulated time [s] (used only to timestamp infeasible intervals)."""
        self._t = t

    def report(self) -> dict[str, object]:
        """Counters and infeasible time intervals, plain data (for summaries)."""
        return {
            "ticks": self.ticks,
            "infeasible_ticks": self.infeasible_ticks,
            "infeasible_fraction": self.infeasible_ticks / self.ticks if self.ticks else 0.0,
            "relaxed_ticks": self.relaxed_ticks,
            "min_scale": self.min_scale,
            "infeasible_intervals_s": [list(iv) for iv in self.infeasible_intervals],
        }

    @property
    def margin(self) -> float:
        """Distance kept from the limits [m]."""
        return self._settings.margin

    @property
    def spring_margin(self) -> float:
        """Distance kept from the spring-range bounds [m]."""
        return self._settings.spring_margin

    @property
    def horizon(self) -> float:
        """Horizon T of the velocity bounds [s]."""
        return self._T

    # --- the law ------------------------------------------------------------------------------

    def bounds(self, q: Sequence[float]) -> tuple[list[float], list[float]]:
        """Velocity bounds (lo, hi) from the actuator limits at q [m/s], 4 floats each.

        lo_i = max(-vmax_i, (q_min,i + margin - q_i)/T), hi_i = min(vmax_i, (q_max,i - margin -
        q_i)/T); where they cross (q outside the margin band and a speed limit), lo_i = hi_i.
        """
        T, vmax = self._T, self._vmax
        lo = [max((a - b) / T, -v) for a, b, v in zip(self._lo, q, vmax, strict=True)]
        hi = [min((a - b) / T, v) for a, b, v in zip(self._hi, q, vmax, strict=True)]
        return [min(a, b) for a, b in zip(lo, hi, strict=True)], hi

    def velocity_list(
        self, q: Floats, x: Floats, x_ref: Floats, xdot_ref: Floats | None = None
    ) -> list[float]:
        """One tick of the law (module docstring) on Python floats (arguments in
        ``Controller.velocity_list``); qdot [m/s] within the velocity bounds.

        Raises:
            InadmissibleError: q outside the model's domain (the cable cross cannot close).
            ValueError: feedforward without xdot_ref.
        """
        rb1, rb2, rc1, rc2 = q
        v0, v1, v2 = self.task_velocity(x, x_ref, xdot_ref)
        L = self._params.L
        j = self.jacobian_flat(q)
        p = pinv_apply_terms(j, v0, v1, v2, self._lam2)
        n = null_terms(j, _sqrt)
        if self._k:
            gh = self._cost.gradient_list([rb1, rb2, rc1, rc2])
            s_h = -self._k * (n[0] * gh[0] + n[1] * gh[1] + n[2] * gh[2] + n[3] * gh[3])
        else:
            s_h = 0.0
        lo, hi = self.bounds(q)
        rows = []
        for i in range(4):  # lo_i <= lam p_i + s n_i <= hi_i
            rows.append((p[i], n[i], hi[i]))
            rows.append((-p[i], -n[i], -lo[i]))
        if self._springs:
            self._spring_rows(rows, q, p, n, L)
        lam, s, ok = solve_scaled_task(rows, s_h)
        if not ok:  # q inside the margin band already: do not go further out
            self.relaxed_ticks += 1
            lo = [min(a, 0.0) for a in lo]
            hi = [max(a, 0.0) for a in hi]
            rows = [(r[0], r[1], max(r[2], 0.0)) for r in rows]
            lam, s, ok = solve_scaled_task(rows, s_h)
            if not ok:  # cannot happen (lam = s = 0 satisfies the relaxed rows); be safe
                lam, s = 0.0, 0.0
        self.ticks += 1
        self.last_scale = lam
        if lam < 1.0:
            self.infeasible_ticks += 1
            if lam < self.min_scale:
                self.min_scale = lam
            iv, t = self.infeasible_intervals, self._t
            if iv and self._bad_tick == self.ticks - 1:  # continues the last interval
                iv[-1][1] = t
            else:
                iv.append([t, t])
            self._bad_tick = self.ticks
        qd = [lam * p[0] + s * n[0], lam * p[1] + s * n[1],
              lam * p[2] + s * n[2], lam * p[3] + s * n[3]]  # fmt: skip
        tol = 1e-12
        self.last_active = tuple(
            i for i in range(4) if qd[i] <= lo[i] + tol or qd[i] >= hi[i] - tol
        )
        return qd

    def _spring_rows(self, rows: list, q: Sequence[float], p, n, L: float) -> None:
        """Append the linearised spring-range rows: l_min <= ell + T dell/dt <= l_max."""
        rb1, rb2, rc1, rc2 = q
        T = self._T
        smin, smax, amin, amax = self._srange
        sb = bar_cross_side(rb1, rb2)  # Eq. 1
        c0, c1 = rb1 / (4.0 * sb), rb2 / (4.0 * sb)  # ds/drho_b
        al, be = c0 * p[0] + c1 * p[1], c0 * n[0] + c1 * n[1]
        rows.append((al, be, (smax - sb) / T))
        rows.append((-al, -be, (sb - smin) / T))
        a = cable_cross_spring(rc1, rc2, L)  # Eq. 2
        d2, d3 = -rc2 / (2.0 * a), -rc1 / (2.0 * a)  # da/drho_c
        al, be = d2 * p[2] + d3 * p[3], d2 * n[2] + d3 * n[3]
        rows.append((al, be, (amax - a) / T))
        rows.append((-al, -be, (a - amin) / T))


@dataclass(frozen=True)
class SnsSettings(NullSpaceSettings):
    """Scenario keys of law "sns": those of Eq. 14 (``NullSpaceSettings``) and the limits'.

    ``speed_limit`` = 0 (none) gives the controller's own bound ``DEFAULT_SPEED``.

    Attributes:
        margin: Distance kept from the joint limits [m] (also < half the shortest stroke).
        spring_margin: Distance kept from the spring ranges [m] (also < delta_ec / 2).
        horizon: Time within which an actuator may reach its limit [s]; >= one control period.
        spring_limits: Also bound the linearised rates of the bar-cross side s and of the
            cable-cross spring a so that they stay ``spring_margin`` inside [l0, l0 + delta]
            (written to the resolved scenario only when off). ``spring_margin`` is separate
            from ``margin``: a ~ 190-199 mm on the paper's path, so a large actuator margin
            applied to a <= l0c + delta_ec would remove most of the self-motion.
    """

    margin: float = setting(1e-3, MARGIN)
    spring_margin: float = setting(
        1e-3, Setting.number(lo=0.0, hi=0.05, unit="m", doc="distance kept from the spring ranges")
    )
    horizon: float = setting(
        0.02, Setting.number(lo=0.0, hi=10.0, lo_open=True, unit="s", doc="horizon T [s]")
    )

    spring_limits: bool = setting(
        True, Setting.boolean(doc="also bound the springs' rates"), omit_default=True
    )

    def check_params(self, params: Params, where: str = "") -> None:
        """The margins leave part of every stroke and of the cable-cross spring range [m]."""
        half = 0.5 * min(b - a for a, b in zip(params.q_min, params.q_max, strict=True))
        for key, value, hi, what in (
            ("margin", self.margin, half, "half the shortest stroke"),
            ("spring_margin", self.spring_margin, 0.5 * params.delta_ec, "delta_ec / 2"),
        ):
            if value >= hi:
                allowed = checks.range_text(0.0, hi, hi_open=True, unit="m")
                raise checks.fail(self.qualified(key), value, f"{allowed} ({what})", where)

    def check_context(self, params: Params, control_period: float, where: str = "") -> None:
        """The horizon is at least one control period [s] (else q could cross a limit)."""
        if self.horizon < control_period:
            raise checks.fail(
                self.qualified("horizon"),
                self.horizon,
                f">= one control period 1/control_rate = {control_period:g} s",
                where,
            )

    def label(self) -> str:
        """E.g. "hard limits, h_a, k = 1e+06"."""
        k = f", k = {self.k:g}" if self.k else ""
        return f"hard limits, {self.cost_settings.label()}{k}"

    def caption(self) -> str:
        """The law with its margin, and k in the scenario's units."""
        return f"hard limits (SNS, {self.margin * 1e3:g} mm margin),  {self.k_text()}"


register_law("sns", SnsController, SnsSettings)
