"""Law ``tension_qp``: Eq. 14 as a quadratic programme that keeps the cables pulling.

Per control tick, over the actuator rates qdot (``controllers.laws.qp``):

    min 1/2 |qdot - qdot_d|^2 + 1/2 lambda^2 |qdot|^2,   qdot_d = -k grad h(q)  (Eq. 14's term)
    s.t. J qdot = v = P (x - x*) (+ xdot*)               (Eq. 13's task rate, exact)
         the limits of ``controllers.laws.qp_limits``    (strokes, rates, springs, pulls)

with lambda the ``damping`` key (on the secondary term only: the task stays exact). The pulls
are discrete barriers -(dT_i/dq) qdot <= gamma (T_i - T_min)/dt (``barrier_gain`` gamma,
``tension.min_pull`` T_min, the control period dt). When no limit is active at the
unconstrained solution qdot* = J^+ v - k/(1 + lambda^2) n n^T grad h, that is the answer and no
QP is solved: qdot* is Eq. 14's, float for float (lambda = 0, no speed limit). Otherwise, with
one redundant degree of freedom (this robot), stage 1 is solved in closed form: every solution
of the task is qdot* + s n, so the optimum is s = 0 clipped to the interval the rows allow (the
tests show it equal to DAQP's to 1e-9 m/s); DAQP solves the other stages, and every stage for
more redundant degrees of freedom (``controllers.laws.qp``). When the task is infeasible the
least-violating task (then, as a last resort, the pulls relaxed, then every barrier relaxed to
"do not go further out") is taken and counted;
if the solver fails, the tick falls back to qdot* clipped into the rate bounds (counted in
``report()``: ``fallback_ticks``). A run never stops for the QP.

``model = "loaded"`` takes the pose fed back (with joint feedback), J and the pulls with dT/dq
from the loaded equilibrium (``controllers.laws.loaded.LoadedTracker``, about 4-7 ms a tick, as
``gravity_aware``); ``"free"`` from Eqs. 1-12 and ``controllers.model.tension``. The settings
are Eq. 14's keys (a scenario switches law with ``--set controller.law=tension_qp``) plus
``barrier_gain``, ``margin`` and ``model``; T_min, T_max, dt and the load are the scenario's,
handed over by the plant side (``tensegrity_sim.preparation.tension``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from controllers.laws.base import Floats
from controllers.laws.limits import solve_scaled_task
from controllers.laws.loaded import LoadedTracker
from controllers.laws.qp import solve_task_qp
from controllers.laws.qp_limits import (
    ActuatorLimit,
    PullLimit,
    RateChangeLimit,
    RateLimit,
    SpringRangeLimit,
    TickState,
)
from controllers.laws.registry import register_law
from controllers.laws.settings import Setting, setting
from controllers.laws.shape_lag import ShapeLagController, ShapeLagSettings
from controllers.laws.task import MARGIN, NullSpaceSettings, TaskController
from controllers.model.equilibrium import jacobian_from
from controllers.model.inertia import MassModel
from controllers.model.linalg import null_terms, pinv_apply_terms
from controllers.model.loads import Load
from controllers.model.params import Params
from controllers.model.tension import loaded_tension_jacobian, pull_terms

__all__ = ["DEFAULT_PERIOD", "TASKS", "TensionQpController", "TensionQpSettings"]

DEFAULT_PERIOD = 1.0 / 250.0
"""Control period assumed when none is handed over [s] (the paper set-up's 250 Hz)."""
_sqrt = math.sqrt
_ACT = ("b1", "b2", "c1", "c2")
_new = tuple.__new__  # a NamedTuple without its Python-level __new__ (the tick's fast path)
_LAG = ShapeLagSettings
TASKS = ("eq13", "shape_lag")
_TOL = 1e-9  # a row holds at qdot* when g qdot* <= h + _TOL (1 + |h|)


class TensionQpController(TaskController):
    """Eq. 14 with the limits and the pulls as constraints of a QP (module docstring).

    Args:
        params: Robot parameters.
        settings: ``TensionQpSettings`` (None: Eq. 14's defaults, gamma = 0.1, 1 mm margins).
        min_pull: T_min [N] (``tension.min_pull``).
        max_pull: T_max [N] or None (``tension.max_pull``).
        control_period: dt of the barriers [s].
        load: Gravity and tool loads (``model = "loaded"``).
        mass: Mass table figures (``model = "loaded"``).
        model_pose: With ``model = "loaded"``, feed back forward_loaded(q) (joint feedback).
    """

    __slots__ = ("_accel", "_act", "_bad_tick", "_c", "_checks", "_dt", "_lag", "_limits",
                 "_model_pose", "_pull", "_rate", "_t", "_tracker", "stats")  # fmt: skip

    def __init__(self, params: Params, settings: TensionQpSettings | None = None,
                 min_pull: float = 0.0, max_pull: float | None = None,
                 control_period: float = DEFAULT_PERIOD, load: Load | None = None,
                 mass: MassModel | None = None, model_pose: bool = True) -> None:  # fmt: skip
        super().__init__(params, settings)
        s = self._settings
        g = s.barrier_gain
        self._dt = float(control_period)
        self._act = ActuatorLimit(params, s.margin, g)
        self._rate = None if self._vmax is None else RateLimit(self._vmax)
        a = s.rate_change_limit
        self._accel = None if a is None else RateChangeLimit(a)
        self._lag = None if s.task == "eq13" else ShapeLagController(params, s.shape_lag())
        self._limits = (SpringRangeLimit(params, s.margin, g), PullLimit(min_pull, max_pull, g))
        box = (self._act, self._rate, self._accel)
        self._checks = (*(v for v in box if v is not None), *self._limits)  # the fast path's
        self._pull = (min_pull, max_pull)
        self._c = (params.K, params.l0c, params.L)
        self._tracker = LoadedTracker(params, load, mass) if s.model == "loaded" else None
        self._model_pose = bool(model_pose)
        self._t = math.nan
        self.reset_stats()

    def reset_stats(self) -> None:
        """Zero the counters of ``report``."""
        self.stats: dict[str, Any] = dict.fromkeys(
            ("ticks", "qp_ticks", "infeasible_ticks", "pull_relaxed_ticks", "relaxed_ticks",
             "fallback_ticks"), 0)  # fmt: skip
        self.stats |= {"max_task_residual": 0.0, "active_ticks": {}, "infeasible_intervals_s": []}
        self._bad_tick = -2

    def set_time(self, t: float) -> None:
        """Record the simulated time [s] (to timestamp infeasible ticks; the shape-lag task's
        filter advances to it)."""
        self._t = t
        if self._lag is not None:
            self._lag.set_time(t)

    def report(self) -> dict[str, Any]:
        """Counters of the QP (plain data for summary.json): ticks, ticks a limit was active
        (``qp_ticks``), the task infeasible (``infeasible_ticks``, ``infeasible_fraction``,
        ``infeasible_intervals_s``, the largest task residual in mm/s and deg/s), the pulls
        relaxed, every barrier relaxed, solver fallbacks, loaded-model fallbacks, and how often
        each limit was active."""
        st = dict(self.stats)
        n = st["ticks"]
        st["infeasible_fraction"] = st["infeasible_ticks"] / n if n else 0.0
        st["min_pull_N"], st["max_pull_N"] = self._pull
        st["barrier_gain"], st["control_period_s"] = self._settings.barrier_gain, self._dt
        st["model"] = self._settings.model
        if self._tracker is not None:
            st["model_fallback_ticks"] = self._tracker.fallback
        return st

    def _state(self, q: Floats, x: Floats) -> tuple[Floats, tuple[float, ...], TickState]:
        """(pose fed back, J row-major, the limits' state) from the law's model."""
        eq = None if self._tracker is None else self._tracker.update(q)
        if eq is None:  # the free model (or no loaded equilibrium this tick)
            c1, c2, d11, d12, d21, d22 = pull_terms(q[2], q[3], *self._c)
            dT = (0.0, 0.0, d11, d12, 0.0, 0.0, d21, d22)
            return x, self.jacobian_flat(q), _new(TickState, (q, self._dt, (c1, c2), dT))
        j = tuple(jacobian_from(eq, self._params).ravel().tolist())
        dT = tuple(loaded_tension_jacobian(eq.hessian)[2:].ravel().tolist())
        fb = eq.pose.tolist() if self._model_pose else x
        return fb, j, TickState(q, self._dt, tuple(eq.actuator_tensions[2:].tolist()), dT)

    def velocity_list(
        self, q: Floats, x: Floats, x_ref: Floats, xdot_ref: Floats | None = None
    ) -> list[float]:
        """One tick (module docstring) on Python floats (arguments in
        ``Controller.velocity_list``); qdot [m/s].

        Raises:
            InadmissibleError: q outside the model's domain (the cable cross cannot close).
            ValueError: feedforward without xdot_ref, or inputs of the wrong length.
        """
        if len(q) != 4 or len(x) != 3 or len(x_ref) != 3:
            raise ValueError("velocity_list needs q of 4, x and x_ref of 3 floats")
        self.stats["ticks"] += 1
        fb, j, st = self._state(q, x)
        out = None
        if self._lag is None:
            v, qd, qs = self._task(q, fb, j, x_ref, xdot_ref)  # qd: here grad h
        else:
            v, qd, qs, j = self._dynamic_task(q, fb, x_ref, xdot_ref)
        for lim in self._checks:
            if not lim.holds(st, qs):
                break
        else:  # nothing active: qdot* (no QP)
            out = qs
        if out is None:
            lo, hi = self._bounds(st)
            rows = [r for lim in self._limits for r in lim.rows(st)]
            q0, q1, q2, q3 = qs
            gq = [r.g[0] * q0 + r.g[1] * q1 + r.g[2] * q2 + r.g[3] * q3 for r in rows]
            active = [f"bounds {_ACT[i]}" for i in range(4)
                      if not lo[i] - _TOL <= qs[i] <= hi[i] + _TOL]  # fmt: skip
            active += [r.name for r, a in zip(rows, gq, strict=True)
                       if a > r.h + _TOL * (1.0 + abs(r.h))]  # fmt: skip
            if self._lag is None:  # qdot_d = -k grad h
                qd = [-self._k * g for g in qd]
            out = self._solve(j, v, qd, lo, hi, rows, gq, qs, active)
        if self._accel is not None:
            self._accel.prev = out
        return out

    def _task(self, q, x, j, x_ref, xdot_ref):
        """Eq. 13's task: (v, qdot_d = -k grad h, qdot* = J^+ v - k/(1 + lambda^2) n n^T grad h)
        on floats (Eq. 14's operations)."""
        v0, v1, v2 = self.task_velocity(x, x_ref, xdot_ref)
        qs = pinv_apply_terms(j, v0, v1, v2, 0.0)
        gh = self._cost.gradient_list(q) if self._k else (0.0, 0.0, 0.0, 0.0)
        if self._k:
            n0, n1, n2, n3 = null_terms(j, _sqrt)
            s = self._k / (1.0 + self._lam2) * (n0 * gh[0] + n1 * gh[1] + n2 * gh[2] + n3 * gh[3])
            qs = [qs[0] - s * n0, qs[1] - s * n1, qs[2] - s * n2, qs[3] - s * n3]
        return (v0, v1, v2), gh, qs

    def _dynamic_task(self, q, x, x_ref, xdot_ref):
        """The shape-lag task J_d qdot = w about qdot_n (``ShapeLagController.dynamic_task``):
        (w, qdot_n, qdot* = qdot_n' + J_d^+ (w - J_d qdot_n'), J_d row-major), qdot_n' =
        qdot_n / (1 + lambda^2)."""
        Jd, w, qn = self._lag.dynamic_task(q, x, x_ref, xdot_ref)
        jd = tuple(Jd.ravel().tolist())
        qn1 = qn / (1.0 + self._lam2)
        r = (w - Jd @ qn1).tolist()
        qs = [a + b for a, b in zip(qn1.tolist(), pinv_apply_terms(jd, *r, 0.0), strict=True)]
        return tuple(w.tolist()), qn.tolist(), qs, jd

    def _bounds(self, st: TickState) -> tuple[list[float], list[float]]:
        """The box limits combined: strokes, rates and rate changes [m/s]."""
        lo, hi = self._act.bounds(st)
        for lim in (self._rate, self._accel):
            b = None if lim is None else lim.bounds(st)
            if b is not None:
                lo = [max(a, c) for a, c in zip(lo, b[0], strict=True)]
                hi = [min(a, c) for a, c in zip(hi, b[1], strict=True)]
        return lo, hi

    def _solve(self, j, v, qd, lo, hi, rows, gq, qs, active) -> list[float]:
        """The QP of a tick where some limit is active at qdot*; counted in ``stats``."""
        self._count_active(active)
        exact = self._along_null_vector(j, lo, hi, rows, gq, qs)
        if exact is not None:
            return exact
        J = np.array(j).reshape(3, 4)
        G = np.array([r.g for r in rows]) if rows else np.zeros((0, 4))
        res = solve_task_qp(J, v, qd, self._lam2, lo, hi, G, [r.h for r in rows],
                            [r.soft for r in rows])  # fmt: skip
        return self._answer(res, qs, lo, hi)

    def _count_active(self, active: list[str]) -> None:
        """Count a tick where some limit is active at qdot*, and which (``stats``)."""
        st = self.stats
        st["qp_ticks"] += 1
        for name in active:
            st["active_ticks"][name] = st["active_ticks"].get(name, 0) + 1

    def _answer(self, res, qs, lo, hi) -> list[float]:
        """The rates of a solved tick [m/s] (qdot* within the rate bounds if the solver
        failed), its outcome counted in ``stats``."""
        st = self.stats
        if res.stage == 0:  # the solver failed: qdot* within the rate bounds
            st["fallback_ticks"] += 1
            return [min(max(a, lo_), hi_) for a, lo_, hi_ in zip(qs, lo, hi, strict=True)]
        if res.stage >= 2 and res.task_residual > 1e-6:
            st["infeasible_ticks"] += 1
            st["max_task_residual"] = max(st["max_task_residual"], res.task_residual)
            iv, n = st["infeasible_intervals_s"], st["ticks"]
            if iv and self._bad_tick == n - 1:
                iv[-1][1] = self._t
            else:
                iv.append([self._t, self._t])
            self._bad_tick = n
        st["pull_relaxed_ticks"] += res.pull_slack > 1e-9
        st["relaxed_ticks"] += res.stage == 3
        return res.qdot.tolist()

    def _along_null_vector(self, j, lo, hi, rows, gq, qs) -> list[float] | None:
        """Stage 1 in closed form for one redundant degree of freedom (J 3 x 4): every
        solution of the task is qdot* + s n (n spanning ker J), the objective along it is
        (1 + lambda^2)/2 s^2, so the optimum is s = 0 clipped to the interval the rows allow
        (``limits.solve_scaled_task`` at full task scale, the SNS law's one definition); None
        when the interval is empty (the task is infeasible: the QP's stages 2-3 then)."""
        n = null_terms(j, _sqrt)
        cons = []
        for i in range(4):  # lo_i <= qs_i + s n_i <= hi_i
            cons.append((0.0, n[i], hi[i] - qs[i]))
            cons.append((0.0, -n[i], qs[i] - lo[i]))
        n0, n1, n2, n3 = n
        for r, a in zip(rows, gq, strict=True):  # g (qs + s n) <= h
            g = r.g
            cons.append((0.0, g[0] * n0 + g[1] * n1 + g[2] * n2 + g[3] * n3, r.h - a))
        lam, s, ok = solve_scaled_task(cons, 0.0)
        if not ok or lam < 1.0:
            return None
        return [qs[0] + s * n[0], qs[1] + s * n[1], qs[2] + s * n[2], qs[3] + s * n[3]]


@dataclass(frozen=True)
class TensionQpSettings(NullSpaceSettings):
    """Scenario keys of law ``tension_qp``: Eq. 14's (``NullSpaceSettings``: units, P, k, cost
    and its keys, feedforward, damping on the secondary term, speed_limit as the rate limit)
    and the limits'.

    Attributes:
        barrier_gain: gamma in (0, 1]: the fraction of a margin (pull above T_min, stroke,
            spring range) that may be used up in one control period.
        margin: Distance kept from the strokes and spring ranges [m].
        model: ``"free"`` (Eqs. 1-12, ``controllers.model.tension``) or ``"loaded"`` (the
            loaded equilibrium with the scenario's load) for the pose, J and the pulls.
        task: ``"eq13"``: J qdot = P (x - x*) (+ xdot*); ``"shape_lag"``: the shape-lag
            model's J_d qdot = w about Eq. 14's self-motion (``controllers.laws.shape_lag``;
            its ``compensation`` and ``relinearize`` keys).
        compensation: As ``shape_lag``'s (``task = "shape_lag"``).
        relinearize: As ``shape_lag``'s [s] (``task = "shape_lag"``).
        rate_change_limit: Largest change of an actuator's commanded rate per second
            [m/s^2] (a step of the rate is a step of a servo's force), None: none.
    """

    barrier_gain: float = setting(
        0.1, Setting.number(lo=0.0, hi=1.0, lo_open=True, doc="barrier gain gamma")
    )
    margin: float = setting(1e-3, MARGIN)
    model: str = setting(
        "free", Setting.choice(("free", "loaded"), doc="model of the pose, J and the pulls")
    )
    task: str = setting(
        "eq13", Setting.choice(TASKS, doc="the task: Eq. 13's rate, or the shape-lag model's")
    )
    compensation: float | tuple[float, float, float] = setting(
        _LAG.default("compensation"), _LAG.specs()["compensation"]
    )
    relinearize: float = setting(_LAG.default("relinearize"), _LAG.specs()["relinearize"])
    rate_change_limit: float | None = setting(
        None,
        Setting.number(lo=0.0, lo_open=True, unit="m/s^2", doc="largest change of a rate per s"),
    )

    def shape_lag(self) -> ShapeLagSettings:
        """The settings of the shape-lag model of ``task = "shape_lag"`` (the shared keys)."""
        return ShapeLagSettings(units=self.units, P=self.P, feedforward=self.feedforward,
                                cost=self.cost, cost_settings=self.cost_settings, k=self.k,
                                compensation=self.compensation,
                                relinearize=self.relinearize)  # fmt: skip

    def label(self) -> str:
        """E.g. "tension QP, h_a, k = 1e+06, gamma = 0.5"."""
        k = f", k = {self.k:g}" if self.k else ""
        loaded = ", loaded model" if self.model == "loaded" else ""
        return f"tension QP, {self.cost_settings.label()}{k}, gamma = {self.barrier_gain:g}{loaded}"

    def caption(self) -> str:
        """The law in words, gamma and k in the scenario's units."""
        return (
            f"Eq. 14 as a QP with pull barriers (gamma = {self.barrier_gain:g}),  {self.k_text()}"
        )

    def paper_curve(self) -> str | None:
        """Not one of the paper's curves."""
        return None


register_law("tension_qp", TensionQpController, TensionQpSettings)
