"""Law ``tension_qp`` on any stack of crosses: the QP of ``controllers.laws.tension_qp`` over the
stack's 2N actuator rates, its null space of dimension 2N - 3.

Per tick, with J (3 x 2N) from ``stack_kinematics``, v = P (x - x*) (+ xdot*) and
qdot_d = -k grad h:

    min 1/2 |qdot - qdot_d|^2 + 1/2 lambda^2 |qdot|^2   s.t.  J qdot = v,
        strokes:  gamma (q_min + m - q)/dt <= qdot <= gamma (q_max - m - q)/dt, |qdot| <= v_max,
        springs:  each cross's side (Eq. 1) or spring (Eq. 2) kept in [l0 + m, l0 + delta - m],
        pulls:    -(dT_i/dq) qdot <= gamma (T_i - T_min)/dt for each cable (T_i <= T_max likewise),

the discrete barriers of ``controllers.laws.qp_limits`` written for the stack (each cross's rows
on its own two actuators; the pulls and their derivatives of a cable cross are
``controllers.model.tension.pull_terms``, cross by cross). When no row is active at
qdot* = J^+ v - k/(1 + lambda^2) (I - J^+ J) grad h, that is the answer (Eq. 14 of
``redundancy.StackGradientProjectionController`` at lambda = 0); otherwise DAQP solves the
stages of ``controllers.laws.qp.solve_task_qp`` (task exact, then least-violating, then
barriers relaxed), the counters as the paper robot's law. The free model only (a stack carries
no gravity or loads) and the task ``eq13``. Numpy only (and DAQP, lazily).
"""

from __future__ import annotations

import numpy as np

from controllers.errors import ConfigError
from controllers.laws.base import Floats
from controllers.laws.qp import solve_task_qp
from controllers.laws.redundancy import _OnAStack
from controllers.laws.task import TaskController
from controllers.laws.tension_qp import DEFAULT_PERIOD, TensionQpController
from controllers.model.stack import Stack
from controllers.model.stack_kinematics import jacobian_list
from controllers.model.tension import pull_terms

__all__ = ["StackTensionQpController"]

_TOL = 1e-9  # a row holds at qdot* when g qdot* <= h + _TOL (1 + |h|)


class StackTensionQpController(_OnAStack, TensionQpController):
    """``tension_qp`` for any stack (module docstring); the settings and ``report`` of the
    paper robot's law.

    Args:
        params: The stack.
        settings: ``TensionQpSettings`` (``model = "free"``, ``task = "eq13"``).
        min_pull: T_min [N].
        max_pull: T_max [N] or None.
        control_period: dt of the barriers [s].
        load, mass, model_pose: Accepted for the preparation's interface; a load is refused.
    """

    __slots__ = ()

    def __init__(self, params: Stack, settings=None, min_pull: float = 0.0,
                 max_pull: float | None = None, control_period: float = DEFAULT_PERIOD,
                 load=None, mass=None, model_pose: bool = True) -> None:  # fmt: skip
        TaskController.__init__(self, params, settings)  # not the paper robot's limits
        self._stack_speed_limit()
        s = self._settings
        if s.model != "free" or s.task != "eq13":
            raise ConfigError(f"controller.model = {s.model!r}, controller.task = {s.task!r}: "
                              f"law 'tension_qp' on a stack takes model = 'free' and task = "
                              "'eq13' only (the loaded and shape-lag models are the paper "
                              "robot's)")  # fmt: skip
        self._dt = float(control_period)
        self._pull = (float(min_pull), max_pull)
        self._t = float("nan")
        self._model_pose = bool(model_pose)
        self._tracker = None
        self._lag = None
        self.reset_stats()

    def velocity_list(
        self, q: Floats, x: Floats, x_ref: Floats, xdot_ref: Floats | None = None
    ) -> list[float]:
        """One tick (module docstring) on the stack's 2N actuators; qdot [m/s]."""
        st = self._params
        if len(q) != st.n_actuators or len(x) != 3 or len(x_ref) != 3:
            raise ValueError(f"velocity_list needs q of {st.n_actuators}, x and x_ref of 3 floats")
        self.stats["ticks"] += 1
        qa = np.asarray(q, dtype=float)
        J = np.array(jacobian_list(q, st))
        v = np.array(self.task_velocity(x, x_ref, xdot_ref))
        W = np.linalg.inv(J @ J.T)
        qs = J.T @ (W @ v)
        qd = np.zeros(len(q))
        if self._k:
            qd = -self._k * np.asarray(self._cost.gradient_list(q), dtype=float)
            qs = qs + (qd - J.T @ (W @ (J @ qd))) / (1.0 + self._lam2)
        lo, hi = self._bounds_stack(qa)
        G, h, soft, names = self._rows(qa)
        gq = G @ qs
        bad = [f"bounds {i + 1}" for i in range(len(q))
               if not lo[i] - _TOL <= qs[i] <= hi[i] + _TOL]  # fmt: skip
        bad += [n for n, a, b in zip(names, gq, h, strict=True) if a > b + _TOL * (1.0 + abs(b))]
        if not bad:
            return qs.tolist()
        return self._solve_stack(J, v, qd, lo, hi, G, h, soft, qs, bad)

    def _bounds_stack(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Strokes as barriers, and the speed limit [m/s], shape (2N,) each."""
        st, m, c = self._params, self._settings.margin, self._settings.barrier_gain / self._dt
        lo = c * (np.asarray(st.q_min) + m - q)
        hi = c * (np.asarray(st.q_max) - m - q)
        if self._vmax is not None:
            vm = np.asarray(self._vmax, dtype=float)
            lo, hi = np.maximum(lo, -vm), np.minimum(hi, vm)
        return lo, hi

    def _rows(self, q: np.ndarray):
        """(G, h, soft, names): each cross's spring-range rows, each cable's pull rows."""
        st, m = self._params, self._settings.margin
        c = self._settings.barrier_gain / self._dt
        tmin, tmax = self._pull
        G, h, soft, names = [], [], [], []

        def row(k, g2, rhs, is_soft, name):
            g = np.zeros(len(q))
            g[2 * k : 2 * k + 2] = g2
            G.append(g), h.append(rhs), soft.append(is_soft), names.append(name)

        for k, s in enumerate(st.stages):
            r1, r2 = q[2 * k], q[2 * k + 1]
            lo_, hi_ = s.l0 + m, s.l0 + s.delta - m
            if s.is_cables:
                a = float(np.sqrt(s.L * s.L - r1 * r2))  # Eq. 2
                g2 = np.array([-r2, -r1]) / (2.0 * a)
                side = a
            else:
                side = 0.5 * float(np.hypot(r1, r2))  # Eq. 1
                g2 = np.array([r1, r2]) / (4.0 * side)
            row(k, g2, c * (hi_ - side), False, f"stage {k + 1} spring <= l0 + delta")
            row(k, -g2, c * (side - lo_), False, f"stage {k + 1} spring >= l0")
            if s.is_cables:
                t1, t2, d11, d12, d21, d22 = pull_terms(r1, r2, s.K, s.l0, s.L)
                for i, (t, d) in enumerate(((t1, (d11, d12)), (t2, (d21, d22)))):
                    row(k, -np.array(d), c * (t - tmin), True,
                        f"pull stage{k + 1}_cable_{i + 1} >= T_min")  # fmt: skip
                    if tmax is not None:
                        row(k, np.array(d), c * (tmax - t), True,
                            f"pull stage{k + 1}_cable_{i + 1} <= T_max")  # fmt: skip
        return np.array(G).reshape(-1, len(q)), np.array(h), soft, names

    def _solve_stack(self, J, v, qd, lo, hi, G, h, soft, qs, active) -> list[float]:
        """The QP of a tick where some row is active at qdot*; counted in ``stats``."""
        self._count_active(active)
        res = solve_task_qp(J, v, qd, self._lam2, lo, hi, G, h, soft)
        return self._answer(res, qs.tolist(), lo.tolist(), hi.tolist())


TensionQpController.stack_variant = StackTensionQpController
