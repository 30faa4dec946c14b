"""The limits of law ``tension_qp``, each a set of rows G qdot <= h over the actuator rates.

In the style of mink's limits (``mink/limits/``): one class per limit, built once from the
robot and the settings, asked every tick for its rows at the state (``TickState``). A box
limit gives bounds (lo <= qdot <= hi) instead of rows. The barriers are discrete: a quantity
f that must stay >= f_min may decrease over one control period dt by at most the fraction
gamma of its margin,

    -(df/dq) qdot <= gamma (f - f_min) / dt,

so that, to first order, f approaches its bound geometrically and never crosses it (and, from
beyond it, returns at that rate):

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

    def rows(self, st: TickState) -> list[Row]:
        """Four rows: s below its maximum and above its minimum, then a likewise."""
        rb1, rb2, rc1, rc2 = st.q
        c = self._gain / st.dt
        smin, smax, amin, amax = self._range
        s = bar_cross_side(rb1, rb2)  # Eq. 1
        gs = (rb1 / (4.0 * s), rb2 / (4.0 * s), 0.0, 0.0)
        a = cable_cross_spring(rc1, rc2, self._L)  # Eq. 2
        ga = (0.0, 0.0, -rc2 / (2.0 * a), -rc1 / (2.0 * a))
        return [
            Row(gs, c * (smax - s), False, "bar-cross spring <= l0b + delta_eb"),
            Row(tuple(-v for v in gs), c * (s - smin), False, "bar-cross spring >= l0b"),
            Row(ga, c * (amax - a), False, "cable-cross spring <= l0c + delta_ec"),
            Row(tuple(-v for v in ga), c * (a - amin), False, "cable-cross spring >= l0c"),
        ]


class PullLimit:
    """Each cable's pull as a discrete barrier (soft rows):

        -(dT_i/dq) qdot + (Z/dt) (qdot_i - qdot_prev,i) <= gamma (T_i - T_min)/dt,

    and the mirror row (dT_i/dq) qdot - (Z/dt) (...) <= gamma (T_max - T_i)/dt when T_max is
    set. With Z = 0 this is the static pull's barrier; Z [N s/m] adds the drives' transient: a
    step of a cable's commanded rate by d costs about Z d of pull while its servo catches up
    (the light nodes must be accelerated through the cable; measured on the plant in
    docs/tension-study.md).

    Args:
        min_pull: T_min [N].
        max_pull: T_max [N], or None.
        gain: gamma in (0, 1].
        impedance: Z [N s/m] (0: the static barrier).
    """

    __slots__ = ("_gain", "_max", "_min", "_z", "prev")

    def __init__(self, min_pull: float, max_pull: float | None, gain: float,
                 impedance: float = 0.0) -> None:  # fmt: skip
        self._min, self._max, self._gain, self._z = min_pull, max_pull, gain, impedance
        self.prev: Sequence[float] | None = None  # the last tick's qdot (set by the law)

    def rows(self, st: TickState) -> list[Row]:
        """Two rows (the pulls above T_min), four with T_max."""
        c = self._gain / st.dt
        z = self._z / st.dt if self.prev is not None else 0.0
        d = st.pull_jacobian
        out = []
        for i, name in ((0, "c1"), (1, "c2")):
            g, T = list(d[4 * i : 4 * i + 4]), st.pulls[i]
            g[2 + i] -= z  # d(pull)/d(qdot) of the transient
            zp = z * self.prev[2 + i] if z else 0.0
            low = c * (T - self._min) + zp
            out.append(Row(tuple(-v for v in g), low, True, f"pull {name} >= T_min"))
            if self._max is not None:
                out.append(Row(tuple(g), c * (self._max - T) - zp, True, f"pull {name} <= T_max"))
        return out
