"""Eq. 14 with the shape lag inverted: a law that holds the RCM at speed (law "shape_lag").

At the paper's 5 mm/s the structure is quasi-static and forward(measured q) is the pose. At
50 mm/s it is not: the free coordinates of the two crosses (Eq. 4's q_u and the rail shifts)
lag their equilibrium, and the true pose differs from forward(q) by the *dynamic deviation*
d (docs/dynamics-at-speed.md). The small-motion model of ``controllers.model.dynamics`` predicts d
from the measured actuator motion alone. With e = z_f - z_f,eq(z_a) the free coordinates'
departure from their equilibrium for the actuated lengths z_a (K_ff z_f,eq = -K_fa z_a, the
springs' stiffness without the servos), the model's rows of the free coordinates give

    M_ff e'' + C_ff e' + K_ff e = -B_e z_a'' - D_e z_a',   d = C_f e,
    B_e = M_fa - M_ff K_ff^-1 K_fa,   D_e = C_fa - C_ff K_ff^-1 K_fa

(D_e is nearly zero: every damper of the plant is parallel to a spring with the same c/K, so
the quasi-static shape moves without viscous lag; the lag is inertial). With xi = e' + G z_a',
G = M_ff^-1 B_e, the input is the actuator velocity itself (no derivative):

    e' = xi - G z_a',   xi' = -M_ff^-1 (K_ff e + C_ff (xi - G z_a') + D_e z_a'),

discretised exactly (zero-order hold) over each control period and driven by the measured
actuator rates (q_k - q_{k-1}) / dt. The law then asks the *true* pose y = forward(q) + d to
follow the reference: dy/dt = J qdot + C_f (xi - G qdot), so

    (J - C_f G) qdot = xdot* - C_f xi + P (y_hat - x*),   y_hat = forward(q) + d_hat,

solved with the pseudo-inverse of the "dynamic Jacobian" J_d = J - C_f G (the pose velocity
right after a jump of the actuator velocity, when the light free coordinates have been
kicked), around Eq. 14's null-space motion qdot_n = -k (I - J^+ J) grad h (the static
self-motion, J qdot_n = 0), whose kick J_d qdot_n the task part cancels:

    qdot = qdot_n + J_d^+ [xdot* - C_f xi + P (y_hat - x*) - J_d qdot_n].

(Projecting the gradient with J_d's null vector instead moves forward(q): at the h_a optimum
q0 it commands 0.66 m/s at t = 0 and a 1 mm radius error at rest.)

``compensation`` c = (c_x, c_y, c_phi) scales the model's rows: C_f becomes diag(c) C_f in
d_hat, in the xi term and in J_d (0 gives Eq. 14 with feed-forward exactly). Full inversion
in x is out of reach: J - C_f G is singular in x (a jump of the actuator velocities does not
move the platform sideways at once); the default (0.8, 1, 1) is the best measured at 50 mm/s
(docs/dynamics-at-speed.md). The model is linearised again at
the measured q every ``relinearize`` seconds.

With ``estimator = "tracker"`` the fed-back pose x is a tracker's (noisy, ``latency`` seconds
old); the law then corrects the model's estimate with it: y_hat = forward(q) + d_hat + c, where
c low-passes (time constant ``tracker_filter``) the tracker's pose minus the model's estimate
of ``latency`` ago (a latency-compensated complementary estimate).

Units (SI): q [m], x [m, m, rad], gains [1/s], k [m^2/s] for h_a, times [s].
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from controllers.errors import InadmissibleError
from controllers.laws.registry import register_law
from controllers.laws.settings import Setting, setting
from controllers.laws.task import NullSpaceSettings, TaskController
from controllers.model import dynamics, kinematics, linear
from controllers.model.linalg import null_vector, pinv_3x4
from controllers.model.params import Params

__all__ = ["ESTIMATORS", "ShapeLagController", "ShapeLagSettings"]

ESTIMATORS = ("joint", "tracker")
_F = slice(4, 12)  # the free coordinates of controllers.model.dynamics.COORDINATES
_A = slice(0, 4)  # the actuated ones


class _LagModel:
    """The shape-lag filter of one linearisation: continuous matrices and a cached ZOH."""

    __slots__ = ("A", "B", "Cf", "G", "_Ad", "_Bd", "_dt")

    def __init__(self, q: np.ndarray, params: Params) -> None:
        lin = dynamics.linearize(q, params)
        Ks = lin.K.copy()
        Ks[_A, _A] -= np.diag(lin.kp)  # the springs' stiffness: servos excluded
        Cs = lin.C_damping.copy()
        Cs[_A, _A] -= np.diag(lin.kv)
        M = lin.M
        S = np.linalg.solve(Ks[_F, _F], Ks[_F, _A])  # z_f,eq = -S z_a
        Be = M[_F, _A] - M[_F, _F] @ S
        De = Cs[_F, _A] - Cs[_F, _F] @ S
        Mi = np.linalg.inv(M[_F, _F])
        self.G = Mi @ Be
        self.A = np.block([[np.zeros((8, 8)), np.eye(8)], [-Mi @ Ks[_F, _F], -Mi @ Cs[_F, _F]]])
        self.B = np.vstack([-self.G, Mi @ Cs[_F, _F] @ self.G - Mi @ De])
        self.Cf = lin.C[:, _F]
        self._dt = -1.0
        self._Ad = self._Bd = None

    def advance(self, s: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        """The state after dt [s] under the constant actuator rate u [m/s] (exact ZOH)."""
        if dt != self._dt:
            aug = np.zeros((20, 20))
            aug[:16, :16] = self.A * dt
            aug[:16, 16:] = self.B * dt
            E = linear.expm(aug)
            self._Ad, self._Bd, self._dt = E[:16, :16], E[:16, 16:], dt
        return self._Ad @ s + self._Bd @ u


class ShapeLagController(TaskController):
    """Eq. 14 with feed-forward, steering the model's true pose (module docstring).

    Args:
        params: Robot parameters.
        settings: ``ShapeLagSettings`` (None: Eq. 14's defaults with feed-forward, the
            compensation (0.8, 1, 1) of x, y, phi, a 0.1 s re-linearisation, joint estimate).

    Raises:
        ConfigError: params or settings of the wrong kind.
    """

    __slots__ = ("_c", "_corr", "_est", "_hist", "_lat", "_model", "_period", "_q_prev", "_s",
                 "_t_lin", "_t_now", "_t_prev", "_tau")  # fmt: skip

    def __init__(self, params: Params, settings: ShapeLagSettings | None = None) -> None:
        super().__init__(params, settings)
        s = self._settings
        self._c = np.array(s.compensation)
        self._period = s.relinearize
        self._est = s.estimator
        self._lat = s.latency
        self._tau = s.tracker_filter
        self._model: _LagModel | None = None
        self._t_lin = -math.inf
        self._s = np.zeros(16)
        self._q_prev: np.ndarray | None = None
        self._t_prev = 0.0
        self._t_now = 0.0
        self._hist: deque[np.ndarray] = deque()
        self._corr = np.zeros(3)

    def set_time(self, t: float) -> None:
        """The time of the coming tick t [s] (called by the loop before each tick); the filter
        advances to it in ``velocity``, with the measured lengths."""
        self._t_now = t

    def velocity(self, q, x, x_ref, xdot_ref=None) -> np.ndarray:
        """qdot [m/s], shape (4,), from measured q [m] (4,), fed-back x (3,), x* and xdot*.

        Raises:
            ValueError: xdot_ref missing.
        """
        Jd, w, qd_n = self.dynamic_task(q, x, x_ref, xdot_ref)
        # the task part also cancels the null motion's kick on the free coordinates
        qd = qd_n + pinv_3x4(Jd, self._lam) @ (w - Jd @ qd_n)
        return np.asarray(self.limit_speed(qd.tolist()))

    def dynamic_task(self, q, x, x_ref, xdot_ref=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One tick of the model and the law's task: (J_d (3, 4), w (3,), qdot_n (4,)).

        Advances the shape-lag filter to this tick with the measured rate, re-linearises when
        due, and returns the task J_d qdot = w = xdot* - C_f xi + P (y_hat - x*) and Eq. 14's
        static self-motion qdot_n [m/s] (module docstring); ``velocity`` solves it around
        qdot_n, law ``tension_qp`` (``task = "shape_lag"``) under its limits.

        Raises:
            ValueError: xdot_ref missing.
        """
        if xdot_ref is None and self._ff:
            raise ValueError("feedforward=True needs xdot_ref")
        q = np.asarray(q, dtype=float)
        t = self._t_now
        if self._q_prev is None:  # first tick: at rest in equilibrium (the loop's start)
            self._q_prev, self._t_prev = q.copy(), t
        dt = t - self._t_prev
        if dt > 0:
            u = (q - self._q_prev) / dt  # measured actuator rate over the last period
            self._s = self._model.advance(self._s, u, dt)
        if t - self._t_lin >= self._period - 1e-12:
            try:
                self._model, self._t_lin = _LagModel(q, self._params), t
            except InadmissibleError:  # measured q just outside the model's domain: keep
                if self._model is None:  # the last linearisation (none yet: cannot start)
                    raise
        self._q_prev, self._t_prev = q.copy(), t
        m, c = self._model, self._c
        e, xi = self._s[:8], self._s[8:]
        fq = kinematics.forward(q, self._params)
        y_model = fq + c * (m.Cf @ e)
        if self._est == "tracker":
            y_model = y_model + self._tracker_correction(np.asarray(x, float), y_model, dt)
        g = np.asarray(self._gains)
        ff = np.asarray(xdot_ref, float) if self._ff else np.zeros(3)
        w = ff - c * (m.Cf @ xi) - g * (y_model - np.asarray(x_ref))
        J = kinematics.jacobian(q, self._params)
        Jd = self.dynamic_jacobian(J)
        qd_n = np.zeros(4)
        if self._k:  # the static self-motion (J's null vector), as in Eq. 14
            n = null_vector(J)
            qd_n = -self._k * n * float(n @ np.asarray(self._cost.gradient_list(q.tolist())))
        return Jd, w, qd_n

    def dynamic_jacobian(self, J: np.ndarray) -> np.ndarray:
        """J_d = J - diag(c) C_f G of the current linearisation, shape (3, 4) ([m/m], [rad/m]):
        the pose rate right after a jump of the actuator velocity; the law solves
        J_d qdot = xdot* - C_f xi + P (y_hat - x*) around the null-space motion.

        Args:
            J: The kinematic Jacobian at the measured q (Eqs. 8-12), shape (3, 4).
        """
        m = self._model
        return J - self._c[:, None] * (m.Cf @ m.G)

    def _tracker_correction(self, x: np.ndarray, y_model: np.ndarray, dt: float) -> np.ndarray:
        """Low-passed (tracker pose - the model's estimate of ``latency`` ago) [m, m, rad]."""
        self._hist.append(y_model)
        n = round(self._lat / dt) if dt > 0 else 0
        while len(self._hist) > n + 1:
            self._hist.popleft()
        old = self._hist[0]
        if dt > 0:
            self._corr = self._corr + min(1.0, dt / self._tau) * (x - old - self._corr)
        return self._corr

    def report(self) -> dict[str, Any]:
        """The law's settings as used."""
        return {"compensation": self._c.tolist(), "relinearize_s": self._period,
                "estimator": self._est}  # fmt: skip


@dataclass(frozen=True)
class ShapeLagSettings(NullSpaceSettings):
    """Scenario keys of law "shape_lag": Eq. 14's (``NullSpaceSettings``; feed-forward on by
    default) and the model's."""

    feedforward: bool = setting(True, Setting.boolean(doc="add J_d^+ xdot* (on by default here)"))
    compensation: float | tuple[float, float, float] = setting(
        (0.8, 1.0, 1.0),
        Setting.vector(3, lo=0.0, hi=1.5, scalar=True,
                       doc="fraction of the predicted shape lag compensated in x, y, phi "
                       "(one value for all three; 0: Eq. 14 + FF)"),
    )  # fmt: skip
    relinearize: float = setting(
        0.1,
        Setting.number(lo=1e-3, hi=100.0, unit="s", doc="period of the model's re-linearisation"),
    )
    estimator: str = setting(
        "joint",
        Setting.choice(
            ESTIMATORS, doc="pose estimate: forward(q) + model lag, or corrected by a tracker"
        ),
    )
    latency: float = setting(
        0.0,
        Setting.number(
            lo=0.0, hi=1.0, unit="s", doc="the tracker's latency (estimator = 'tracker')"
        ),
    )
    tracker_filter: float = setting(0.2, Setting.number(
        lo=1e-3, hi=100.0, unit="s", doc="time constant of the tracker correction"))  # fmt: skip

    def label(self) -> str:
        """E.g. "shape-lag inversion, h_a, k = 1e+06"."""
        est = ", tracker" if self.estimator == "tracker" else ""
        return f"shape-lag inversion{est}, {self.cost_settings.label()}, k = {self.k:g}"

    def caption(self) -> str:
        """The law in words and k."""
        return f"Eq. 14 + feed-forward, shape lag inverted (model),  {self.k_text()}"


register_law("shape_lag", ShapeLagController, ShapeLagSettings)
