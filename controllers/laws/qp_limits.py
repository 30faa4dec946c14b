"""The limits of law ``tension_qp``, each a set of rows G qdot <= h over the actuator rates.

In the style of mink's limits (``mink/limits/``): one class per limit, built once from the
robot and the settings, asked every tick for its rows at the state (``TickState``). A box
limit gives bounds (lo <= qdot <= hi) instead of rows. The barriers are discrete: a quantity
f that must stay >= f_min may decrease over one control period dt by at most the fraction
gamma of its margin,

    -(df/dq) qdot <= gamma (f - f_min) / dt,

so that, to first order, f approaches its bound geometrically and never crosses it (and, from
beyond it, returns at that rate). ``holds(state, qdot)`` checks a candidate without building
rows (the law's fast path, when nothing is active):

* ``ActuatorLimit``: the strokes less a margin, q_min + m <= q <= q_max - m (bounds);
* ``RateLimit``: |qdot_i| <= v_max,i, the law's ``speed_limit`` (bounds);
* ``RateChangeLimit``: |qdot_i - qdot_i,prev| <= a_max dt, the drives' acceleration (bounds;
  a step of the commanded rate is a step of the servos' force: the cables' transient);
* ``SpringRangeLimit``: the bar-cross side s (Eq. 1) and the cable-cross spring a (Eq. 2) in
  [l0 + m, l0 + delta - m] (rows);
* ``PullLimit``: each cable's pull T_i >= T_min (and <= T_max when set), the form of mink's
  ``CollisionAvoidanceLimit`` (rows, marked soft: the QP's last resort relaxes them).

Everything is on Python floats (the control tick's). Numpy only.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

from controllers.model.kinematics import bar_cross_side, cable_cross_spring
from controllers.model.params import Params

__all__ = [
    "ActuatorLimit",
    "PullLimit",
    "RateChangeLimit",
    "RateLimit",
    "Row",
    "SpringRangeLimit",
    "TickState",
]


_new = tuple.__new__  # a NamedTuple without its Python-level __new__ (the tick's fast path)
_PULL_NAMES = ((0, "pull c1 >= T_min", "pull c1 <= T_max"), (1, "pull c2 >= T_min",
                                                            "pull c2 <= T_max"))  # fmt: skip
_TOL = 1e-9  # a row g qdot <= h holds when g qdot <= h + _TOL (1 + |h|)


def _ok(lhs: float, h: float) -> bool:
    return lhs <= h + _TOL * (1.0 + abs(h))


class TickState(NamedTuple):
    """What the limits read at a tick.

    Attributes:
        q: Measured actuator lengths [m], 4 floats.
        dt: Control period [s].
        pulls: Cable pulls [c1, c2] [N] at q (the law's model).
        pull_jacobian: d[c1, c2]/dq [N/m], 8 floats row-major (2 x 4).
    """

    q: Sequence[float]
    dt: float
    pulls: Sequence[float]
    pull_jacobian: Sequence[float]


class Row(NamedTuple):
    """One inequality g . qdot <= h.

    Attributes:
        g: Its coefficients, 4 floats.
        h: Its bound [the row's unit per s].
        soft: Whether the QP may relax it as a last resort (the pulls).
        name: What it limits, for reports (e.g. ``"pull c1 >= T_min"``).
    """

    g: tuple[float, float, float, float]
    h: float
    soft: bool
    name: str


class ActuatorLimit:
    """Strokes as a discrete barrier on each actuator: bounds on qdot [m/s].

    lo_i = -gamma (q_i - q_min,i - m) / dt, hi_i = gamma (q_max,i - m - q_i) / dt.

    Args:
        params: Robot parameters (the strokes).
        margin: Distance kept from the strokes' ends [m].
        gain: gamma in (0, 1].
    """

    __slots__ = ("_gain", "_hi", "_lo")

    def __init__(self, params: Params, margin: float, gain: float) -> None:
        self._lo = tuple(v + margin for v in params.q_min)
        self._hi = tuple(v - margin for v in params.q_max)
        self._gain = gain

    def holds(self, st: TickState, qdot: Sequence[float]) -> bool:
        """Whether qdot [m/s] is within the bounds (the fast path: no lists built)."""
        c = self._gain / st.dt
        (l0, l1, l2, l3), (h0, h1, h2, h3) = self._lo, self._hi
        q0, q1, q2, q3 = st.q
        v0, v1, v2, v3 = qdot  # unrolled: every tick of the law passes here
        return (c * (l0 - q0) - _TOL <= v0 <= c * (h0 - q0) + _TOL
                and c * (l1 - q1) - _TOL <= v1 <= c * (h1 - q1) + _TOL
                and c * (l2 - q2) - _TOL <= v2 <= c * (h2 - q2) + _TOL
                and c * (l3 - q3) - _TOL <= v3 <= c * (h3 - q3) + _TOL)  # fmt: skip

    def bounds(self, st: TickState) -> tuple[list[float], list[float]]:
        """(lo, hi) [m/s], 4 floats each."""
        c = self._gain / st.dt
        q = st.q
        return ([c * (a - b) for a, b in zip(self._lo, q, strict=True)],
                [c * (a - b) for a, b in zip(self._hi, q, strict=True)])  # fmt: skip


class RateLimit:
    """|qdot_i| <= v_max,i: bounds on qdot [m/s].

    Args:
        vmax: Largest rate of each actuator [m/s], 4 floats.
    """

    __slots__ = ("_hi", "_lo")

    def __init__(self, vmax: Sequence[float]) -> None:
        self._hi = [float(v) for v in vmax]
        self._lo = [-v for v in self._hi]

    def holds(self, st: TickState, qdot: Sequence[float]) -> bool:
        """Whether |qdot_i| <= v_max,i [m/s]."""
        return all(abs(v) <= h + _TOL for v, h in zip(qdot, self._hi, strict=True))

    def bounds(self, st: TickState) -> tuple[list[float], list[float]]:
        """(lo, hi) [m/s], 4 floats each."""
        return self._lo, self._hi


class RateChangeLimit:
    """|qdot_i - qdot_prev,i| <= a_max dt: bounds on qdot [m/s] about the last command.

    Args:
        amax: Largest change of an actuator's rate per second [m/s^2].
    """

    __slots__ = ("_a", "prev")

    def __init__(self, amax: float) -> None:
        self._a = float(amax)
        self.prev: Sequence[float] | None = None  # the last tick's qdot (set by the law)

    def holds(self, st: TickState, qdot: Sequence[float]) -> bool:
        """Whether |qdot_i - qdot_prev,i| <= a_max dt (always on the first tick)."""
        p = self.prev
        d = self._a * st.dt + _TOL
        return p is None or all(abs(v - w) <= d for v, w in zip(qdot, p, strict=True))

    def bounds(self, st: TickState) -> tuple[list[float], list[float]] | None:
        """(lo, hi) [m/s], 4 floats each; None on the first tick."""
        p = self.prev
        if p is None:
            return None
        d = self._a * st.dt
        return [v - d for v in p], [v + d for v in p]


class SpringRangeLimit:
    """The springs within their ranges as discrete barriers on s (Eq. 1) and a (Eq. 2).

    ds/drho_bi = rho_bi / (4 s), da/drho_c1 = -rho_c2 / (2 a) (1 <-> 2); rows
    ds/dq qdot <= gamma (s_max - s)/dt and -ds/dq qdot <= gamma (s - s_min)/dt, likewise a.

    Args:
        params: Robot parameters (free lengths, elongations, L).
        margin: Distance kept from the ranges' ends [m].
        gain: gamma in (0, 1].
    """

    __slots__ = ("_L", "_gain", "_range")

    def __init__(self, params: Params, margin: float, gain: float) -> None:
        self._L, self._gain = params.L, gain
        self._range = (params.l0b + margin, params.l0b + params.delta_eb - margin,
                       params.l0c + margin, params.l0c + params.delta_ec - margin)  # fmt: skip

    def holds(self, st: TickState, qdot: Sequence[float]) -> bool:
        """Whether qdot [m/s] satisfies the four rows (the fast path: no rows built)."""
        rb1, rb2, rc1, rc2 = st.q
        c = self._gain / st.dt
        smin, smax, amin, amax = self._range
        s = bar_cross_side(rb1, rb2)  # Eq. 1
        ds = (rb1 * qdot[0] + rb2 * qdot[1]) / (4.0 * s)
        a = cable_cross_spring(rc1, rc2, self._L)  # Eq. 2
        da = -(rc2 * qdot[2] + rc1 * qdot[3]) / (2.0 * a)
        return (_ok(ds, c * (smax - s)) and _ok(-ds, c * (s - smin))
                and _ok(da, c * (amax - a)) and _ok(-da, c * (a - amin)))  # fmt: skip

    def rows(self, st: TickState) -> list[Row]:
        """Four rows: s below its maximum and above its minimum, then a likewise."""
        rb1, rb2, rc1, rc2 = st.q
        c = self._gain / st.dt
        smin, smax, amin, amax = self._range
        s = bar_cross_side(rb1, rb2)  # Eq. 1
        gs = (rb1 / (4.0 * s), rb2 / (4.0 * s), 0.0, 0.0)
        a = cable_cross_spring(rc1, rc2, self._L)  # Eq. 2
        ga = (0.0, 0.0, -rc2 / (2.0 * a), -rc1 / (2.0 * a))
        ns = (-gs[0], -gs[1], 0.0, 0.0)
        na = (0.0, 0.0, -ga[2], -ga[3])
        return [
            _new(Row, (gs, c * (smax - s), False, "bar-cross spring <= l0b + delta_eb")),
            _new(Row, (ns, c * (s - smin), False, "bar-cross spring >= l0b")),
            _new(Row, (ga, c * (amax - a), False, "cable-cross spring <= l0c + delta_ec")),
            _new(Row, (na, c * (a - amin), False, "cable-cross spring >= l0c")),
        ]


class PullLimit:
    """Each cable's pull as a discrete barrier (soft rows):
    -(dT_i/dq) qdot <= gamma (T_i - T_min)/dt, and (dT_i/dq) qdot <= gamma (T_max - T_i)/dt
    when T_max is set.

    Args:
        min_pull: T_min [N].
        max_pull: T_max [N], or None.
        gain: gamma in (0, 1].
    """

    __slots__ = ("_gain", "_max", "_min")

    def __init__(self, min_pull: float, max_pull: float | None, gain: float) -> None:
        self._min, self._max, self._gain = min_pull, max_pull, gain

    def holds(self, st: TickState, qdot: Sequence[float]) -> bool:
        """Whether qdot [m/s] satisfies the rows (the fast path: no rows built)."""
        c = self._gain / st.dt
        d, (t1, t2) = st.pull_jacobian, st.pulls
        v0, v1, v2, v3 = qdot  # unrolled: every tick of the law passes here
        r1 = d[0] * v0 + d[1] * v1 + d[2] * v2 + d[3] * v3
        r2 = d[4] * v0 + d[5] * v1 + d[6] * v2 + d[7] * v3
        if not (_ok(-r1, c * (t1 - self._min)) and _ok(-r2, c * (t2 - self._min))):
            return False
        m = self._max
        return m is None or (_ok(r1, c * (m - t1)) and _ok(r2, c * (m - t2)))

    def rows(self, st: TickState) -> list[Row]:
        """Two rows (the pulls above T_min), four with T_max."""
        c = self._gain / st.dt
        d = st.pull_jacobian
        out = []
        for i, low_name, high_name in _PULL_NAMES:
            r, T = 4 * i, st.pulls[i]
            g = (d[r], d[r + 1], d[r + 2], d[r + 3])
            out.append(_new(Row, ((-g[0], -g[1], -g[2], -g[3]), c * (T - self._min), True,
                                  low_name)))  # fmt: skip
            if self._max is not None:
                out.append(_new(Row, (g, c * (self._max - T), True, high_name)))
        return out
