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
``velocity`` costs a few microseconds; ``velocity_list`` skips the ndarray conversions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from controllers.errors import ConfigError, InadmissibleError
from controllers.laws.base import Controller
from controllers.laws.costs import Cost, JointLimitCost
from controllers.laws.registry import CONTROLLERS, make_controller, register_law
from controllers.laws.task import NullSpaceSettings, TaskController, TaskLawSettings
from controllers.laws.units import PAPER_GAINS_SI
from controllers.model import checks
from controllers.model.linalg import (
    null_terms,
    null_vector,
    null_vector_fast,
    pinv_3x4,
    pinv_3x4_fast,
    pinv_apply_fast,
    pinv_apply_terms,
)
from controllers.model.params import Params

__all__ = [
    "CONTROLLERS",
    "Controller",
    "GradientProjectionController",
    "GradientProjectionSettings",
    "PinvSettings",
    "PseudoInverseController",
    "make_controller",
    "null_vector",
    "null_vector_fast",
    "pinv_3x4",
    "pinv_3x4_fast",
    "pinv_apply_fast",
]

_sqrt = math.sqrt


class PseudoInverseController(TaskController):
    """Eq. 13: qdot = J^+(q) [P (x - x*) (+ xdot*)], P = -diag(gains); no null-space term.

    J^+ is the Moore-Penrose inverse (damping = 0) or the damped-least-squares inverse
    J^T (J J^T + lambda^2 I)^-1. The task-space velocity J qdot equals P (x - x*) (+ xdot*)
    exactly when damping = 0 and the speed limit is inactive.

    Args:
        params: Robot parameters (L enters J).
        gains: Diagonal of -P, 3 positive numbers [1/s]; the default is the paper's
            P = -diag(2, 2, 0.1) in SI, (2, 2, 0.1 * 180/pi ~ 5.7296) (see ``units``).
        feedforward: Add J^+ xdot* (then ``xdot_ref`` is required).
        damping: DLS factor lambda >= 0 (SI entries of J J^T) [-].
        speed_limit: None, or the largest |qdot_i| [m/s], a scalar or 4 values; enforced by
            scaling the whole qdot uniformly, which keeps its direction.

    Raises:
        ConfigError: a setting is out of range or of the wrong type.
    """

    __slots__ = ("_cost", "_ff", "_fused", "_gains", "_k", "_lam", "_lam2", "_params", "_vmax")

    def __init__(
        self,
        params: Params,
        gains: Sequence[float] = PAPER_GAINS_SI,
        feedforward: bool = False,
        damping: float = 0.0,
        speed_limit: float | Sequence[float] | None = None,
    ) -> None:
        self._setup(params, gains, 0.0, None, feedforward, damping, speed_limit)

    def _setup(self, params, gains, k, cost, feedforward, damping, speed_limit) -> None:
        self._setup_task(params, gains, feedforward, damping, speed_limit)
        self._k = checks.nonnegative(k, "k", unit="m^2/(s [h])")
        if cost is not None and not callable(getattr(cost, "gradient_list", None)):
            raise ConfigError(
                f"cost = {cost!r}: expected a cost object (see controllers.laws.costs)"
            )
        self._cost = cost
        self._fused = self._fused_constants()

    def _fused_constants(self) -> tuple[float, ...] | None:
        """Constants of the fused tick (``velocity_list``), or None where a subclass replaces
        one of its pieces (then the pieces are called one by one).

        The products below are the leftmost factors of the formulas of ``_jacobian_terms``
        and ``JointLimitCost.gradient_list``, so hoisting them keeps every float bit for bit.
        """
        cls = type(self)
        if (cls.task_velocity is not TaskController.task_velocity
                or cls.jacobian_flat is not TaskController.jacobian_flat
                or cls.limit_speed is not TaskController.limit_speed):  # fmt: skip
            return None
        L = self._params.L
        L2 = L * L
        g0, g1, g2 = self._gains
        cost = self._cost
        if self._k and type(cost) is JointLimitCost:  # h_a's gradient inlined
            (c0, c1, c2, c3), (a0, a1, a2, a3) = cost.coef, cost.centre
            grad = (1.0, 2.0 * c0, a0, 2.0 * c1, a1, 2.0 * c2, a2, 2.0 * c3, a3)
        else:  # 0.0: no null-space term; -1.0: the cost's own gradient_list
            grad = (0.0 if not self._k else -1.0,) + (0.0,) * 8
        return (L2, 4.0 * L2, 8.0 * L2 * L2, g0, g1, g2, *grad)

    @property
    def k(self) -> float:
        """Null-space gain k [m^2 / (s [h])] (0 for Eq. 13)."""
        return self._k

    @property
    def cost(self) -> Cost | None:
        """The secondary objective h (None for Eq. 13)."""
        return self._cost

    def __repr__(self) -> str:
        cost = "" if self._cost is None else f", k={self._k!r}, cost={self._cost.name!r}"
        return (
            f"{type(self).__name__}(gains={self._gains!r}{cost}, feedforward={self._ff!r}, "
            f"damping={self._lam!r}, speed_limit={self._vmax!r})"
        )

    def velocity_list(
        self,
        q: Sequence[float],
        x: Sequence[float],
        x_ref: Sequence[float],
        xdot_ref: Sequence[float] | None = None,
    ) -> list[float]:
        """Eqs. 13-14 on Python floats (the control loop's fast path).

        qdot = J^+(q) [P (x - x*) + xdot*] - k (I - J^+ J) grad h(q)^T, P = -diag(gains),
        with I - J^+ J = n n^T the exact null-space projector (also when damping > 0, so the
        secondary term never disturbs the task), then uniform scaling to the speed limit.

        Args:
            q: Measured actuator lengths [m], 4 floats.
            x: Measured pose ([m], [m], [rad]), 3 floats.
            x_ref: Reference pose ([m], [m], [rad]), 3 floats.
            xdot_ref: Reference velocity ([m/s], [m/s], [rad/s]), 3 floats; used only with
                feedforward.

        Returns:
            qdot [m/s], 4 floats.

        Raises:
            InadmissibleError: q outside the model's domain (the cable cross cannot close).
            ValueError: feedforward without xdot_ref, or inputs of the wrong length.
        """
        if len(q) != 4 or len(x) != 3 or len(x_ref) != 3:
            raise ValueError("velocity_list needs q of 4, x and x_ref of 3 floats")
        fused = self._fused
        if fused is None:
            return self._velocity_pieces(q, x, x_ref, xdot_ref)
        # The pieces of _velocity_pieces (task_velocity, jacobian_flat, pinv_apply_terms,
        # null_terms, gradient_list, limit_speed) written out: the same formulas in the same
        # order, without the calls and their tuples (this runs every control tick).
        L2, L2x4, e2, g0, g1, g2, mode, t0, al0, t1, al1, t2, al2, t3, al3 = fused
        v0 = -g0 * (x[0] - x_ref[0])
        v1 = -g1 * (x[1] - x_ref[1])
        v2 = -g2 * (x[2] - x_ref[2])
        if self._ff:
            if xdot_ref is None:
                raise ValueError("feedforward=True needs xdot_ref")
            v0 += xdot_ref[0]
            v1 += xdot_ref[1]
            v2 += xdot_ref[2]
        rb1, rb2, rc1, rc2 = q
        try:  # J(q), Eqs. 8-12 (kinematics._jacobian_terms)
            # a product used twice is computed once (the same operation on the same operands)
            sq1, sq2 = rb1 * rb1, rb2 * rb2
            S = sq1 + sq2
            k_b = 1.0 / (S * _sqrt(S))
            j00 = k_b * rb1 * (sq1 + 3.0 * rb2 * rb2) / 2.0
            j01 = -k_b * rb2 * (3.0 * rb1 * rb1 + sq2) / 2.0
            j10 = k_b * rb2 * rb2 * rb2
            j11 = k_b * rb1 * rb1 * rb1
            a2 = L2 - rc1 * rc2
            a = _sqrt(a2)
            a2x8, a2x2 = 8.0 * a2, 2.0 * a2
            k_c = 1.0 / (a2x8 * a)
            nk_c = -k_c
            sig = rc1 + rc2
            d12 = rc1 - rc2
            r1x3, r2x3 = 3.0 * rc1, 3.0 * rc2
            W = _sqrt(L2x4 - sig * sig)
            sb = _sqrt(1.0 - d12**2 / (4.0 * a2))
            j02 = k_c * (L2x4 * rc1 - r2x3 * rc1 * rc1 - rc2 * rc2 * rc2)
            j03 = nk_c * (L2x4 * rc2 - r1x3 * rc2 * rc2 - rc1 * rc1 * rc1)
            j12 = k_c * (e2 - 4.0 * rc1 * L2 * (rc1 + r2x3) + rc2 * (r1x3 - rc2) * sig * sig) / W
            j13 = k_c * (e2 - 4.0 * rc2 * L2 * (rc2 + r1x3) + rc1 * (r2x3 - rc1) * sig * sig) / W
            j22 = nk_c * (a2x8 * (1.0 + rc2 * d12 / a2x2) / sb)
            j23 = k_c * (a2x8 * (1.0 + rc1 * (rc2 - rc1) / a2x2) / sb)
        except (ValueError, ZeroDivisionError):
            raise InadmissibleError(
                f"velocity(q = {[rb1, rb2, rc1, rc2]} m): J is undefined, the cable cross "
                "cannot close (needs rho_c1 rho_c2 < L^2 and |rho_c1 - rho_c2| < 2 L_A3B3)"
            ) from None
        j20 = j21 = 0.0
        lam2 = self._lam2
        # (J J^T + lam2 I)^-1 by cofactors (linalg._gram_inverse)
        a = j00 * j00 + j01 * j01 + j02 * j02 + j03 * j03 + lam2
        b = j00 * j10 + j01 * j11 + j02 * j12 + j03 * j13
        c = j00 * j20 + j01 * j21 + j02 * j22 + j03 * j23
        d = j10 * j10 + j11 * j11 + j12 * j12 + j13 * j13 + lam2
        e = j10 * j20 + j11 * j21 + j12 * j22 + j13 * j23
        f = j20 * j20 + j21 * j21 + j22 * j22 + j23 * j23 + lam2
        c00 = d * f - e * e
        c01 = c * e - b * f
        c02 = b * e - c * d
        c11 = a * f - c * c
        c12 = b * c - a * e
        c22 = a * d - b * b
        r = 1.0 / (a * c00 + b * c01 + c * c02)
        i00, i01, i02, i11, i12, i22 = c00 * r, c01 * r, c02 * r, c11 * r, c12 * r, c22 * r
        # J^T (J J^T + lam2 I)^-1 v (linalg.pinv_apply_terms)
        w0 = i00 * v0 + i01 * v1 + i02 * v2
        w1 = i01 * v0 + i11 * v1 + i12 * v2
        w2 = i02 * v0 + i12 * v1 + i22 * v2
        qd0 = j00 * w0 + j10 * w1 + j20 * w2
        qd1 = j01 * w0 + j11 * w1 + j21 * w2
        qd2 = j02 * w0 + j12 * w1 + j22 * w2
        qd3 = j03 * w0 + j13 * w1 + j23 * w2
        if mode:
            if mode > 0.0:  # h_a (JointLimitCost.gradient_list)
                gh0 = t0 * (rb1 - al0)
                gh1 = t1 * (rb2 - al1)
                gh2 = t2 * (rc1 - al2)
                gh3 = t3 * (rc2 - al3)
            else:
                gh0, gh1, gh2, gh3 = self._cost.gradient_list(list(q))
            # the unit null vector n, I - J^+ J = n n^T (linalg.null_terms)
            m01 = j10 * j21 - j11 * j20
            m02 = j10 * j22 - j12 * j20
            m03 = j10 * j23 - j13 * j20
            m12 = j11 * j22 - j12 * j21
            m13 = j11 * j23 - j13 * j21
            m23 = j12 * j23 - j13 * j22
            n0 = -(j01 * m23 - j02 * m13 + j03 * m12)
            n1 = j00 * m23 - j02 * m03 + j03 * m02
            n2 = -(j00 * m13 - j01 * m03 + j03 * m01)
            n3 = j00 * m12 - j01 * m02 + j02 * m01
            r = 1.0 / _sqrt(n0 * n0 + n1 * n1 + n2 * n2 + n3 * n3)
            n0, n1, n2, n3 = n0 * r, n1 * r, n2 * r, n3 * r
            s = self._k * (n0 * gh0 + n1 * gh1 + n2 * gh2 + n3 * gh3)
            qd = [qd0 - s * n0, qd1 - s * n1, qd2 - s * n2, qd3 - s * n3]
        else:
            qd = [qd0, qd1, qd2, qd3]
        if self._vmax is None:
            return qd
        return self.limit_speed(qd)

    def _velocity_pieces(
        self,
        q: Sequence[float],
        x: Sequence[float],
        x_ref: Sequence[float],
        xdot_ref: Sequence[float] | None,
    ) -> list[float]:
        """``velocity_list`` by its pieces, for subclasses that replace one of them (e.g. a
        loaded Jacobian): the same formulas as the fused tick."""
        v0, v1, v2 = self.task_velocity(x, x_ref, xdot_ref)
        j = self.jacobian_flat(q)
        qd = pinv_apply_terms(j, v0, v1, v2, self._lam2)
        if self._k:
            gh = self._cost.gradient_list(list(q))
            n0, n1, n2, n3 = null_terms(j, _sqrt)
            s = self._k * (n0 * gh[0] + n1 * gh[1] + n2 * gh[2] + n3 * gh[3])
            qd = [qd[0] - s * n0, qd[1] - s * n1, qd[2] - s * n2, qd[3] - s * n3]
        return self.limit_speed(qd)


class GradientProjectionController(PseudoInverseController):
    """Eq. 14 (gradient projection, Liegeois 1977), read consistently with Eq. 13:

    qdot = J^+(q) [P (x - x*) (+ xdot*)] - k (I - J^+(q) J(q)) grad h(q)^T,  P = -diag(gains).

    The null-space term moves along the self-motion manifold only (J (I - J^+ J) = 0) and
    decreases h to first order. k = 0 gives Eq. 13 bit for bit: the law is the one of
    ``PseudoInverseController``, evaluated by the same code.

    Args:
        params: Robot parameters.
        gains: Diagonal of -P [1/s] (default: the paper's, in SI).
        k: Null-space gain >= 0 [m^2 / (s [h])]: [m^2/s] for h_a (paper's k = 1e6 mm^2/s is
            1 m^2/s), [m/(N s)] for the spring energy.
        cost: The secondary objective h (default: ``JointLimitCost(params)``, Eq. 15).
        feedforward: Add J^+ xdot*.
        damping: DLS factor lambda >= 0 [-] (on the task term only).
        speed_limit: None, or the largest |qdot_i| [m/s], a scalar or 4 values.

    Raises:
        ConfigError: a setting is out of range or of the wrong type.
    """

    __slots__ = ()

    def __init__(
        self,
        params: Params,
        gains: Sequence[float] = PAPER_GAINS_SI,
        k: float = 1.0,
        cost: Cost | None = None,
        feedforward: bool = False,
        damping: float = 0.0,
        speed_limit: float | Sequence[float] | None = None,
    ) -> None:
        if cost is None and isinstance(params, Params):
            cost = JointLimitCost(params)
        self._setup(params, gains, k, cost, feedforward, damping, speed_limit)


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
