"""Redundancy resolution for the 4-actuator, 3-DOF manipulator (Section 3, Eqs. 13-14).

* ``PseudoInverseController`` (Eq. 13, law "pinv") and ``GradientProjectionController``
  (Eq. 14, law "gradient_projection"), read as (docs/paper-notes.md (c), (d); P = -diag(gains) is
  3x3 and acts on the task error):

      qdot = J^+(q) [P (x - x*) + xdot*] - k (I - J^+(q) J(q)) grad h(q)^T,

  where the feed-forward xdot* is optional and k = 0 (the pseudo-inverse controller) is Eq. 13.
  The gradient projection controller *is* the pseudo-inverse controller with a cost and k > 0:
  the law is written once.
* ``PinvSettings`` and ``GradientProjectionSettings``: their scenario keys, registered with
  the controllers (``controllers.laws.registry``).

The closed-form J^+ and null vector are in ``controllers.model.linalg`` (re-exported here).

Units (SI): q [m], x = [x, y, phi] ([m], [m], [rad]), gains [1/s], qdot [m/s]; k in
[m^2 / (s [h])], i.e. [m^2/s] for a dimensionless h and [m/(N s)] for an energy in [J].
``controllers.laws.units`` converts the paper's mm/degree values.

Per control tick everything is Python floats (about 10x faster than numpy on 3x4 matrices):
``velocity_list`` calls the one implementation of each piece (``TaskController``'s task
velocity and J, ``linalg``'s J^+ v and null vector, the cost's gradient), about 5 us a tick.

For any stack of crosses (``controllers.model.stack.Stack``) the same laws are built as their
``Stack...`` variants (``TaskController.stack_variant``): J is the stack's 3 x 2N Jacobian
(``stack_kinematics``), J^+ = J^T (J J^T + lambda^2 I)^-1 by the 3x3 cofactor inverse and the
null-space projector I - J^T (J J^T)^-1 J (any null-space dimension 2N - 3), on Python floats.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from operator import mul

from controllers.errors import ConfigError, InadmissibleError
from controllers.laws.base import Controller, Floats
from controllers.laws.registry import CONTROLLERS, make_controller, register_law
from controllers.laws.task import NullSpaceSettings, TaskController, TaskLawSettings
from controllers.model.linalg import (
    null_terms,
    null_vector,
    pinv_3x4,
    pinv_apply_terms,
    symmetric_inverse_3x3,
)
from controllers.model.stack import Stack
from controllers.model.stack_kinematics import jacobian_list

__all__ = [
    "CONTROLLERS",
    "Controller",
    "GradientProjectionController",
    "GradientProjectionSettings",
    "PinvSettings",
    "PseudoInverseController",
    "StackGradientProjectionController",
    "StackPseudoInverseController",
    "make_controller",
    "null_vector",
    "pinv_3x4",
]

_sqrt = math.sqrt


class PseudoInverseController(TaskController):
    """Eq. 13: qdot = J^+(q) [P (x - x*) (+ xdot*)], P = -diag(gains); no null-space term.

    J^+ is the Moore-Penrose inverse (damping = 0) or the damped-least-squares inverse
    J^T (J J^T + lambda^2 I)^-1. The task-space velocity J qdot equals P (x - x*) (+ xdot*)
    exactly when damping = 0 and the speed limit is inactive; a speed limit scales the whole
    qdot uniformly, which keeps its direction.

    Args:
        params: Robot parameters (L enters J).
        settings: ``PinvSettings`` (None: the paper's P = -diag(2, 2, 0.1), i.e. SI gains
            (2, 2, 0.1 * 180/pi ~ 5.7296) 1/s, see ``units``; no feed-forward, damping or
            speed limit).

    Raises:
        ConfigError: params or settings of the wrong kind.
    """

    __slots__ = ()

    def velocity_list(
        self, q: Floats, x: Floats, x_ref: Floats, xdot_ref: Floats | None = None
    ) -> list[float]:
        """Eqs. 13-14 on Python floats (the control loop's fast path; arguments in
        ``Controller.velocity_list``).

        qdot = J^+(q) [P (x - x*) + xdot*] - k (I - J^+ J) grad h(q)^T, P = -diag(gains),
        with I - J^+ J = n n^T the exact null-space projector (also when damping > 0, so the
        secondary term never disturbs the task), then uniform scaling to the speed limit.

        Raises:
            InadmissibleError: q outside the model's domain (the cable cross cannot close).
            ValueError: feedforward without xdot_ref, or inputs of the wrong length.
        """
        if len(q) != 4 or len(x) != 3 or len(x_ref) != 3:
            raise ValueError("velocity_list needs q of 4, x and x_ref of 3 floats")
        v0, v1, v2 = self.task_velocity(x, x_ref, xdot_ref)
        j = self.jacobian_flat(q)
        qd = pinv_apply_terms(j, v0, v1, v2, self._lam2)
        if self._k:
            gh = self._cost.gradient_list(q)
            n0, n1, n2, n3 = null_terms(j, _sqrt)
            s = self._k * (n0 * gh[0] + n1 * gh[1] + n2 * gh[2] + n3 * gh[3])
            qd = [qd[0] - s * n0, qd[1] - s * n1, qd[2] - s * n2, qd[3] - s * n3]
        return qd if self._vmax is None else self.limit_speed(qd)


class GradientProjectionController(PseudoInverseController):
    """Eq. 14 (gradient projection, Liegeois 1977), read consistently with Eq. 13:

    qdot = J^+(q) [P (x - x*) (+ xdot*)] - k (I - J^+(q) J(q)) grad h(q)^T,  P = -diag(gains).

    The null-space term moves along the self-motion manifold only (J (I - J^+ J) = 0) and
    decreases h to first order. k = 0 gives Eq. 13 bit for bit: the law is the one of
    ``PseudoInverseController``, evaluated by the same code.

    Args:
        params: Robot parameters.
        settings: ``GradientProjectionSettings`` (None: the paper's gains, k = 1e6 mm^2/s
            = 1 m^2/s and h_a of Eq. 15). k in SI is [m^2/s] for h_a, [m/(N s)] for the
            spring energy.

    Raises:
        ConfigError: params or settings of the wrong kind.
    """

    __slots__ = ()


class _OnAStack:
    """Eqs. 13-14 for any stack: qdot = J^+ v - k (I - J^+ J) grad h, J of shape (3, 2N).

    The same settings and pieces as the paper's law (``TaskController``: the task velocity v,
    the cost, the speed limit), with J from ``stack_kinematics.jacobian_list`` and J^+ by a
    3x3 solve (damped when ``damping`` > 0; the null-space projector is always the exact one,
    I - J^T (J J^T)^-1 J, so the secondary term never disturbs the task).
    """

    __slots__ = ()
    supports_stacks = True

    def __init__(self, params: Stack, settings: TaskLawSettings | None = None) -> None:
        super().__init__(params, settings)
        self._stack_speed_limit()

    def _stack_speed_limit(self) -> None:
        """One speed limit for all the stack's 2N actuators (a list of 4 is the paper's)."""
        v, n = self._vmax, self._params.n_actuators
        if v is not None and len(v) != n:
            if len(set(v)) > 1:
                raise ConfigError(f"controller.speed_limit = {list(v)}: this "
                                  f"{self._params.label()} has {n} actuators; give one speed "
                                  "for all")  # fmt: skip
            self._vmax = (v[0],) * n

    def velocity_list(
        self, q: Floats, x: Floats, x_ref: Floats, xdot_ref: Floats | None = None
    ) -> list[float]:
        """Eqs. 13-14 for the stack's 2N actuators (arguments in ``Controller.velocity_list``),
        on Python floats: J^+ v = J^T (J J^T + lambda^2 I)^-1 v by the 3x3 cofactor inverse
        (``linalg.symmetric_inverse_3x3``), the projector's term grad h - J^T (J J^T)^-1 J
        grad h likewise.

        Raises:
            InadmissibleError: q outside the model's domain (a cable cross cannot close), or
                J J^T singular.
        """
        st = self._params
        if len(q) != st.n_actuators or len(x) != 3 or len(x_ref) != 3:
            raise ValueError(f"velocity_list needs q of {st.n_actuators}, x and x_ref of 3 floats")
        v0, v1, v2 = self.task_velocity(x, x_ref, xdot_ref)
        try:
            r0, r1, r2 = self._stack_rows(q)
            a, b, c = _dot(r0, r0), _dot(r0, r1), _dot(r0, r2)
            d, e, f = _dot(r1, r1), _dot(r1, r2), _dot(r2, r2)
            lam2 = self._lam2
            i00, i01, i02, i11, i12, i22 = symmetric_inverse_3x3(a + lam2, b, c, d + lam2, e,
                                                                f + lam2)  # fmt: skip
            w0 = i00 * v0 + i01 * v1 + i02 * v2
            w1 = i01 * v0 + i11 * v1 + i12 * v2
            w2 = i02 * v0 + i12 * v1 + i22 * v2
            qd = [x0 * w0 + x1 * w1 + x2 * w2 for x0, x1, x2 in zip(r0, r1, r2, strict=True)]
            if self._k:
                gh = self._cost.gradient_list(list(q))
                if lam2:  # the projector is the exact one: the undamped Gram inverse
                    i00, i01, i02, i11, i12, i22 = symmetric_inverse_3x3(a, b, c, d, e, f)
                t0, t1, t2 = _dot(r0, gh), _dot(r1, gh), _dot(r2, gh)
                u0 = i00 * t0 + i01 * t1 + i02 * t2
                u1 = i01 * t0 + i11 * t1 + i12 * t2
                u2 = i02 * t0 + i12 * t1 + i22 * t2
                k = self._k
                qd = [p - k * (g - (x0 * u0 + x1 * u1 + x2 * u2))
                      for p, g, x0, x1, x2 in zip(qd, gh, r0, r1, r2, strict=True)]  # fmt: skip
        except (ValueError, ZeroDivisionError):
            raise InadmissibleError(
                f"velocity(q = {list(q)} m): J is undefined or J J^T is singular (a cable "
                "cross cannot close, or rank J < 3)"
            ) from None
        return qd if self._vmax is None else self.limit_speed(qd)

    def _stack_rows(self, q: Floats) -> list[list[float]]:
        """J(q)'s three rows, 2N floats each (``stack_kinematics.jacobian_list``; a law on
        another model of the stack, e.g. the loaded one, gives its own)."""
        return jacobian_list(q, self._params)


def _dot(u: list[float], w: list[float]) -> float:
    return sum(map(mul, u, w))


class StackPseudoInverseController(_OnAStack, PseudoInverseController):
    """Eq. 13 (law "pinv") for any stack (``_OnAStack``)."""

    __slots__ = ()


class StackGradientProjectionController(_OnAStack, GradientProjectionController):
    """Eq. 14 (law "gradient_projection") for any stack (``_OnAStack``)."""

    __slots__ = ()


PseudoInverseController.stack_variant = StackPseudoInverseController
GradientProjectionController.stack_variant = StackGradientProjectionController


@dataclass(frozen=True)
class PinvSettings(TaskLawSettings):
    """Scenario keys of Eq. 13 (law "pinv"): the task settings only (``TaskLawSettings``)."""

    def label(self) -> str:
        """ "Eq. 13"."""
        return "Eq. 13"

    def caption(self) -> str:
        """The law in words; no null-space gain."""
        return "pseudo-inverse (Eq. 13),  no k (no null-space term)"

    def paper_curve(self) -> str:
        """Eq. 13 is the paper's k = 0 curve."""
        return "eq13"


@dataclass(frozen=True)
class GradientProjectionSettings(NullSpaceSettings):
    """Scenario keys of Eq. 14 (law "gradient_projection"): task settings, k, cost h and the
    cost's keys (``NullSpaceSettings``). k = 0 is Eq. 13."""

    def label(self) -> str:
        """ "Eq. 13" for k = 0, else e.g. "Eq. 14, h_a, k = 1e+06"."""
        if not self.k:
            return "Eq. 13"
        return f"Eq. 14, {self.cost_settings.label()}, k = {self.k:g}"

    def caption(self) -> str:
        """The law in words and k in the scenario's units."""
        law = ("gradient projection with k = 0 = Eq. 13" if self.k == 0
               else "gradient projection (Eq. 14)")  # fmt: skip
        return f"{law},  {self.k_text()}"

    def paper_curve(self) -> str | None:
        """k = 0: the paper's Eq. 13 curve; h_a with k > 0: its Eq. 14 curve."""
        if self.k == 0:
            return "eq13"
        return "eq14" if self.cost == "joint_limits" else None


register_law("pinv", PseudoInverseController, PinvSettings)
register_law("gradient_projection", GradientProjectionController, GradientProjectionSettings)
