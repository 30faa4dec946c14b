"""Redundancy resolution for the 4-actuator, 3-DOF manipulator (Section 3, Eqs. 13-14).

Linear algebra of a full-row-rank 3x4 Jacobian in closed form, and the two control laws.

* ``pinv_3x4(J, damping)``: J^+ = J^T (J J^T + lambda^2 I)^-1 with the 3x3 symmetric inverse by
  cofactors (lambda = 0: Moore-Penrose; lambda > 0: damped least squares). ``null_vector(J)``:
  the unit vector n spanning ker J, from the signed 3x3 minors (generalised cross product),
  so that I - J^+ J = n n^T. Both have a pure-Python-float twin (``*_fast``) on the flat
  row-major 12 entries of J; the equations are written once and evaluated on floats or arrays.
* ``PseudoInverseController`` (Eq. 13) and ``GradientProjectionController`` (Eq. 14), read as
  (docs/paper-notes.md (c), (d); P = -diag(gains) is 3x3 and acts on the task error):

      qdot = J^+(q) [P (x - x*) + xdot*] - k (I - J^+(q) J(q)) grad h(q)^T,

  where the feed-forward xdot* is optional and k = 0 (the pseudo-inverse controller) is Eq. 13.
  The gradient projection controller *is* the pseudo-inverse controller with a cost and k > 0:
  the law is written once.

Units (SI): q [m], x = [x, y, phi] ([m], [m], [rad]), gains [1/s], qdot [m/s]; k in
[m^2 / (s [h])], i.e. [m^2/s] for a dimensionless h and [m/(N s)] for an energy in [J].
``controllers.units`` converts the paper's mm/degree values.

Per control tick everything is Python floats (about 10x faster than numpy on 3x4 matrices):
``velocity`` costs a few microseconds; ``velocity_list`` skips the ndarray conversions.
"""

from __future__ import annotations

import inspect
import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from controllers.costs import Cost, JointLimitCost, make_cost
from controllers.errors import ConfigError, InadmissibleError
from controllers.kinematics import _jacobian_terms
from controllers.params import Params
from controllers.units import PAPER_GAINS_SI

__all__ = [
    "CONTROLLERS",
    "Controller",
    "GradientProjectionController",
    "PseudoInverseController",
    "TaskSettings",
    "make_controller",
    "null_vector",
    "null_vector_fast",
    "pinv_3x4",
    "pinv_3x4_fast",
    "pinv_apply_fast",
    "register_controller",
]

_sqrt = math.sqrt


# --- closed-form linear algebra of a 3x4 matrix (floats or arrays) ---------------------------


def _gram_inverse(j, lam2):
    """(J J^T + lam2 I)^-1 by cofactors: its 6 distinct entries i00, i01, i02, i11, i12, i22."""
    j00, j01, j02, j03, j10, j11, j12, j13, j20, j21, j22, j23 = j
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
    return c00 * r, c01 * r, c02 * r, c11 * r, c12 * r, c22 * r


def _pinv_terms(j, lam2):
    """J^T (J J^T + lam2 I)^-1, 4x3 row-major (12 entries)."""
    i00, i01, i02, i11, i12, i22 = _gram_inverse(j, lam2)
    j00, j01, j02, j03, j10, j11, j12, j13, j20, j21, j22, j23 = j
    out = []
    for r0, r1, r2 in ((j00, j10, j20), (j01, j11, j21), (j02, j12, j22), (j03, j13, j23)):
        out += [
            r0 * i00 + r1 * i01 + r2 * i02,
            r0 * i01 + r1 * i11 + r2 * i12,
            r0 * i02 + r1 * i12 + r2 * i22,
        ]
    return out


def _pinv_apply(j, v0, v1, v2, lam2):
    """J^T (J J^T + lam2 I)^-1 v for v = (v0, v1, v2): 4 entries."""
    i00, i01, i02, i11, i12, i22 = _gram_inverse(j, lam2)
    j00, j01, j02, j03, j10, j11, j12, j13, j20, j21, j22, j23 = j
    w0 = i00 * v0 + i01 * v1 + i02 * v2
    w1 = i01 * v0 + i11 * v1 + i12 * v2
    w2 = i02 * v0 + i12 * v1 + i22 * v2
    return [
        j00 * w0 + j10 * w1 + j20 * w2,
        j01 * w0 + j11 * w1 + j21 * w2,
        j02 * w0 + j12 * w1 + j22 * w2,
        j03 * w0 + j13 * w1 + j23 * w2,
    ]


def _null_terms(j, sqrt):
    """Unit generalised cross product of the rows of J: n_i = (-1)^(i+1) M_i / |M|.

    M_i is the 3x3 minor of J without column i; det([J; n^T]) = |M| > 0 fixes the sign.
    """
    j00, j01, j02, j03, j10, j11, j12, j13, j20, j21, j22, j23 = j
    m01 = j10 * j21 - j11 * j20  # 2x2 minors of rows 1, 2
    m02 = j10 * j22 - j12 * j20
    m03 = j10 * j23 - j13 * j20
    m12 = j11 * j22 - j12 * j21
    m13 = j11 * j23 - j13 * j21
    m23 = j12 * j23 - j13 * j22
    n0 = -(j01 * m23 - j02 * m13 + j03 * m12)
    n1 = j00 * m23 - j02 * m03 + j03 * m02
    n2 = -(j00 * m13 - j01 * m03 + j03 * m01)
    n3 = j00 * m12 - j01 * m02 + j02 * m01
    r = 1.0 / sqrt(n0 * n0 + n1 * n1 + n2 * n2 + n3 * n3)
    return n0 * r, n1 * r, n2 * r, n3 * r


def _as_j(J: np.ndarray) -> np.ndarray:
    J = np.asarray(J, dtype=float)
    if J.shape[-2:] != (3, 4) or J.ndim > 3:
        raise ValueError(f"J must have shape (3, 4) or (n, 3, 4), got {J.shape}")
    return J


def _entries(J: np.ndarray) -> tuple[np.ndarray, ...]:
    """The 12 entries of a batch (n, 3, 4), row-major, each of shape (n,)."""
    return tuple(J[..., r, c] for r in range(3) for c in range(4))


def _check_damping(damping: float) -> float:
    if isinstance(damping, bool) or not isinstance(damping, numbers.Real):
        raise ConfigError(f"damping = {damping!r}: expected a finite number >= 0")
    if not (math.isfinite(damping) and damping >= 0):
        raise ConfigError(f"damping = {damping!r}: expected a finite number >= 0")
    return float(damping)


def pinv_3x4(J: np.ndarray, damping: float = 0.0) -> np.ndarray:
    """Closed-form (damped) pseudo-inverse of full-row-rank 3x4 matrices.

    J^+ = J^T (J J^T + lambda^2 I)^-1 with the 3x3 symmetric inverse by cofactors (no SVD).
    With lambda = 0 this is the Moore-Penrose pseudo-inverse (rank(J) = 3 required); with
    lambda > 0 it is the damped-least-squares inverse, defined for any J.

    Args:
        J: Shape (3, 4) or a batch (n, 3, 4); for the kinematic Jacobian [m/m] and [rad/m].
        damping: lambda, in the units of J's entries (SI: a number) [-].

    Returns:
        Shape (4, 3) or (n, 4, 3).

    Raises:
        ValueError: wrong shape, or (for one matrix, lambda = 0) J J^T singular.
    """
    lam2 = _check_damping(damping) ** 2
    J = _as_j(J)
    if J.ndim == 2:  # one matrix: the float path is faster than numpy on 0-d arrays
        try:
            out = np.array(_pinv_terms(J.ravel().tolist(), lam2)).reshape(4, 3)
        except ZeroDivisionError:
            out = np.full((4, 3), np.nan)
        if not np.all(np.isfinite(out)):
            raise ValueError("J J^T is singular (rank(J) < 3): use damping > 0")
        return out
    with np.errstate(divide="ignore", invalid="ignore"):
        t = _pinv_terms(_entries(J), lam2)
    return np.stack(t, axis=-1).reshape((*J.shape[:-2], 4, 3))


def pinv_3x4_fast(j: Sequence[float], damping: float = 0.0) -> list[float]:
    """Pure-float twin of ``pinv_3x4``: 12 row-major entries of J -> 12 of J^+ (4x3 row-major).

    Raises:
        ZeroDivisionError: J J^T singular with damping = 0.
    """
    return _pinv_terms(j, damping * damping)


def pinv_apply_fast(j: Sequence[float], v: Sequence[float], damping: float = 0.0) -> list[float]:
    """J^+ v with floats: 12 row-major entries of J, v of 3 -> 4 floats (no 4x3 matrix formed)."""
    v0, v1, v2 = v
    return _pinv_apply(j, v0, v1, v2, damping * damping)


def null_vector(J: np.ndarray) -> np.ndarray:
    """Unit vector spanning ker J of a full-row-rank 3x4 J (generalised cross product).

    n_i = (-1)^(i+1) M_i / |M| with M_i the minor of J without column i, so that J n = 0,
    |n| = 1, det([J; n^T]) > 0 and I - J^+ J = n n^T (J^+ the Moore-Penrose inverse).

    Args:
        J: Shape (3, 4) or (n, 3, 4).

    Returns:
        Shape (4,) or (n, 4) [dimensionless].

    Raises:
        ValueError: wrong shape, or (for one matrix) rank(J) < 3 (the null space is not 1-D).
    """
    J = _as_j(J)
    if J.ndim == 2:
        try:
            out = np.array(_null_terms(J.ravel().tolist(), _sqrt))
        except ZeroDivisionError:
            out = np.full(4, np.nan)
        if not np.all(np.isfinite(out)):
            raise ValueError("rank(J) < 3: the null space is not one-dimensional")
        return out
    with np.errstate(divide="ignore", invalid="ignore"):
        n = _null_terms(_entries(J), np.sqrt)
    return np.stack(n, axis=-1)


def null_vector_fast(j: Sequence[float]) -> list[float]:
    """Pure-float twin of ``null_vector``: 12 row-major entries of J -> 4 floats.

    Raises:
        ZeroDivisionError: rank(J) < 3.
    """
    return list(_null_terms(j, _sqrt))


# --- the control laws --------------------------------------------------------------------------


@runtime_checkable
class Controller(Protocol):
    """A resolved-rate law: actuator velocities from the measured state and the reference."""

    def velocity(
        self,
        q: np.ndarray,
        x: np.ndarray,
        x_ref: np.ndarray,
        xdot_ref: np.ndarray | None = None,
    ) -> np.ndarray:
        """Actuator velocity command qdot [m/s], shape (4,).

        Args:
            q: Measured actuator lengths [m], shape (4,).
            x: Measured (fed-back) pose [x, y, phi] ([m], [m], [rad]), shape (3,).
            x_ref: Reference pose, same units, shape (3,).
            xdot_ref: Its time derivative ([m/s], [m/s], [rad/s]), shape (3,).
        """
        ...


def _positive_floats(name: str, v: Any, n: int, unit: str) -> tuple[float, ...]:
    vals = [v] * n if isinstance(v, numbers.Real) and not isinstance(v, bool) else v
    try:
        out = tuple(float(x) for x in vals)
        ok = len(out) == n and all(
            math.isfinite(x) and x > 0 and not isinstance(y, bool)
            for x, y in zip(out, vals, strict=True)
        )
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ConfigError(f"{name} = {v!r}: expected {n} finite numbers > 0 {unit}")
    return out


class TaskSettings:
    """Read-only views of the settings every task-space controller holds (a mixin).

    Subclasses set ``_params``, ``_gains``, ``_ff``, ``_lam`` and ``_vmax`` in ``__init__``.
    """

    __slots__ = ()

    @property
    def params(self) -> Params:
        """Robot parameters."""
        return self._params

    @property
    def gains(self) -> tuple[float, float, float]:
        """Diagonal of -P [1/s]."""
        return self._gains

    @property
    def feedforward(self) -> bool:
        """Whether xdot* is added to the task velocity (J^+ xdot*)."""
        return self._ff

    @property
    def damping(self) -> float:
        """DLS factor lambda [-]."""
        return self._lam

    @property
    def speed_limit(self) -> tuple[float, float, float, float] | None:
        """Largest |qdot_i| per actuator [m/s], or None for no limit."""
        return self._vmax

    # --- pieces of every law, on Python floats --------------------------------------------
    def _task_velocity(
        self, x: Sequence[float], x_ref: Sequence[float], xdot_ref: Sequence[float] | None
    ) -> tuple[float, float, float]:
        """v = P (x - x*) [+ xdot* with feedforward], P = -diag(gains) (Eq. 13's task term)."""
        g0, g1, g2 = self._gains
        v0 = -g0 * (x[0] - x_ref[0])
        v1 = -g1 * (x[1] - x_ref[1])
        v2 = -g2 * (x[2] - x_ref[2])
        if self._ff:
            if xdot_ref is None:
                raise ValueError("feedforward=True needs xdot_ref")
            v0 += xdot_ref[0]
            v1 += xdot_ref[1]
            v2 += xdot_ref[2]
        return v0, v1, v2

    def _jacobian_flat(self, q: Sequence[float]) -> tuple[float, ...]:
        """J(q) row-major as 12 floats (Eqs. 8-12), or InadmissibleError outside the domain."""
        rb1, rb2, rc1, rc2 = q
        try:
            j00, j01, j02, j03, j10, j11, j12, j13, j22, j23 = _jacobian_terms(
                rb1, rb2, rc1, rc2, self._params.L, _sqrt
            )
        except (ValueError, ZeroDivisionError):
            raise InadmissibleError(
                f"velocity(q = {[rb1, rb2, rc1, rc2]} m): J is undefined, the cable cross "
                "cannot close (needs rho_c1 rho_c2 < L^2 and |rho_c1 - rho_c2| < 2 L_A3B3)"
            ) from None
        return (j00, j01, j02, j03, j10, j11, j12, j13, 0.0, 0.0, j22, j23)

    def _limit_speed(self, qd: list[float]) -> list[float]:
        """Scale qdot uniformly so no |qdot_i| exceeds the speed limit (keeps the direction)."""
        vmax = self._vmax
        if vmax is not None:
            m = max(abs(a) / b for a, b in zip(qd, vmax, strict=True))
            if m > 1.0:  # scale the whole vector; clip only absorbs the last rounding
                qd = [min(max(a / m, -b), b) for a, b in zip(qd, vmax, strict=True)]
        return qd

    def velocity(
        self,
        q: np.ndarray,
        x: np.ndarray,
        x_ref: np.ndarray,
        xdot_ref: np.ndarray | None = None,
    ) -> np.ndarray:
        """Actuator velocity command [m/s], shape (4,): ``velocity_list`` on ndarrays.

        Args:
            q: Measured actuator lengths [m], shape (4,).
            x: Measured (fed-back) pose ([m], [m], [rad]), shape (3,).
            x_ref: Reference pose ([m], [m], [rad]), shape (3,).
            xdot_ref: Reference velocity ([m/s], [m/s], [rad/s]), shape (3,); used only with
                feedforward.
        """
        return np.array(
            self.velocity_list(
                np.asarray(q, dtype=float).tolist(),
                np.asarray(x, dtype=float).tolist(),
                np.asarray(x_ref, dtype=float).tolist(),
                None if xdot_ref is None else np.asarray(xdot_ref, dtype=float).tolist(),
            )
        )


class PseudoInverseController(TaskSettings):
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

    __slots__ = ("_cost", "_ff", "_gains", "_k", "_lam", "_lam2", "_params", "_vmax")

    name = "pinv"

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
        if not isinstance(params, Params):
            raise ConfigError(f"params = {params!r}: expected a Params")
        if not isinstance(feedforward, bool | np.bool_):
            raise ConfigError(f"feedforward = {feedforward!r}: expected true or false")
        if (
            isinstance(k, bool)
            or not isinstance(k, numbers.Real)
            or not (math.isfinite(k) and k >= 0)
        ):
            raise ConfigError(f"k = {k!r}: expected a finite number >= 0 [m^2/(s [h])]")
        if cost is not None and not callable(getattr(cost, "gradient_list", None)):
            raise ConfigError(f"cost = {cost!r}: expected a cost object (see controllers.costs)")
        self._params = params
        self._gains = _positive_floats("gains", gains, 3, "[1/s]")
        self._k = float(k)
        self._cost = cost
        self._ff = bool(feedforward)
        self._lam = _check_damping(damping)
        self._lam2 = self._lam * self._lam
        self._vmax = (
            None
            if speed_limit is None
            else _positive_floats("speed_limit", speed_limit, 4, "[m/s]")
        )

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
        v0, v1, v2 = self._task_velocity(x, x_ref, xdot_ref)
        j = self._jacobian_flat(q)
        qd = _pinv_apply(j, v0, v1, v2, self._lam2)
        if self._k:
            gh = self._cost.gradient_list(list(q))
            n0, n1, n2, n3 = _null_terms(j, _sqrt)
            s = self._k * (n0 * gh[0] + n1 * gh[1] + n2 * gh[2] + n3 * gh[3])
            qd = [qd[0] - s * n0, qd[1] - s * n1, qd[2] - s * n2, qd[3] - s * n3]
        return self._limit_speed(qd)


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

    name = "gradient_projection"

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


CONTROLLERS: dict[str, type] = {
    PseudoInverseController.name: PseudoInverseController,
    GradientProjectionController.name: GradientProjectionController,
}
"""Controller classes by registry name. Beyond Eqs. 13-14, "global_plan"
(``controllers.planned``: tracking an offline plan) and "sns" (``controllers.limits``: hard
actuator limits by saturation in the null space) register themselves on import (bottom of
this module)."""


def register_controller(cls: type) -> type:
    """Add a controller class to ``CONTROLLERS`` under ``cls.name`` (usable as a decorator).

    The class must take ``params`` first and its settings as keyword arguments, and have
    ``velocity_list(q, x, x_ref, xdot_ref)``; it may have ``set_time(t)``.

    Raises:
        ConfigError: no ``name``/``velocity_list``, or the name is taken by another class.
    """
    name = getattr(cls, "name", None)
    if not isinstance(name, str) or not callable(getattr(cls, "velocity_list", None)):
        raise ConfigError(f"{cls!r}: a controller needs a str name and velocity_list()")
    if CONTROLLERS.get(name, cls) is not cls:
        raise ConfigError(f"controller name {name!r} is already registered")
    CONTROLLERS[name] = cls
    return cls


def _settings_of(cls: type) -> list[str]:
    names = list(inspect.signature(cls.__init__).parameters)
    return [n for n in names if n not in ("self", "params")]


def make_controller(name: str, params: Params, **settings: Any) -> Any:
    """Build a controller by name: "pinv" (Eq. 13), "gradient_projection" (Eq. 14),
    "global_plan" (``controllers.planned``) or "sns" (``controllers.limits``).

    For controllers with a ``cost`` setting ("gradient_projection", "sns"), ``cost`` may be a
    cost object or a registry name (``controllers.costs.COSTS``), in which case
    ``cost_settings`` (a mapping) is passed to ``make_cost``.

    Args:
        name: Controller name.
        params: Robot parameters.
        **settings: Keyword arguments of the controller's constructor (SI units).

    Raises:
        ConfigError: unknown name or setting (the message lists the valid ones), or a value
            out of range.
    """
    if name not in CONTROLLERS:
        raise ConfigError(
            f"unknown controller {name!r}; valid controllers: {', '.join(sorted(CONTROLLERS))}"
        )
    cls = CONTROLLERS[name]
    valid = _settings_of(cls)
    if "cost" in valid:
        valid.append("cost_settings")
    unknown = [k for k in settings if k not in valid]
    if unknown:
        raise ConfigError(
            f"controller {name!r}: unknown setting(s) {', '.join(map(repr, unknown))}; "
            f"valid settings: {', '.join(valid)}"
        )
    cost_settings = settings.pop("cost_settings", None)
    cost = settings.get("cost")
    if cost_settings is not None:
        if not isinstance(cost_settings, Mapping):
            raise ConfigError(f"cost_settings = {cost_settings!r}: expected a mapping")
        if not isinstance(cost, str):
            raise ConfigError("cost_settings needs cost given by name (a string)")
    if isinstance(cost, str):
        settings["cost"] = make_cost(cost, params, **dict(cost_settings or {}))
    return cls(params, **settings)


# Controllers built on this module's linear algebra register themselves when imported; import
# them last so that CONTROLLERS is complete whichever module is imported first (a module that
# is still initialising is taken from sys.modules as is).
from controllers import limits, planned  # noqa: E402, F401
