"""Cable pulls and bar forces as functions of q, and their Jacobian dT/dq (free and loaded).

Without loads the forces are those of ``statics.tensions`` (force densities of the rhombus and
of the isosceles trapezoid, Eqs. 1-2, 4): with s = 1/2 sqrt(rho_b1^2 + rho_b2^2) and
a = sqrt(L^2 - rho_c1 rho_c2),

    T_b = K (s - l0b)  (the four bar-cross springs),   b_i = -T_b rho_bi / s,
    T_a = K (a - l0c)  (the two cable-cross springs),  c1 = T_a rho_c2 / a,  c2 = T_a rho_c1 / a,

and the fixed bars -T_a L / a. The pulls depend on the cable lengths only (the crosses'
statics are decoupled). ``pull_terms`` is the one definition of the pulls and their
derivatives (floats for the control tick, arrays for maps; ``statics.tensions`` calls it):

    dc1/drho_c1 = -K l0c rho_c2^2 / (2 a^3),
    dc1/drho_c2 = K (1 - l0c / a) - K l0c rho_c1 rho_c2 / (2 a^3),

and 1 <-> 2 for c2. ``tension_jacobian`` gives dT/dq of every element.

Under loads the actuator forces are T(q) = -dV/dq at the loaded equilibrium z*(q)
(``equilibrium.equilibrium_loaded``'s ``actuator_tensions``); since the passive coordinates
move with q as dz/dq = -H_zz^-1 H_zq, their Jacobian is minus the Schur complement of the
loaded potential's Hessian:

    dT/dq = -(H_qq - H_qz H_zz^-1 H_zq)   (``loaded_tension_jacobian``).

Numpy only.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from controllers.model.kinematics import _as_q, bar_cross_side, cable_cross_spring
from controllers.model.params import Params

__all__ = [
    "TensionJacobian",
    "loaded_tension_jacobian",
    "pull_jacobian",
    "pull_terms",
    "pulls",
    "tension_jacobian",
]


def pull_terms(rc1, rc2, K, l0c, L, sqrt=math.sqrt):
    """The cable pulls and their derivatives: (c1, c2, dc1/drc1, dc1/drc2, dc2/drc1, dc2/drc2).

    c1 = K (a - l0c) rho_c2 / a, c2 = K (a - l0c) rho_c1 / a, a = sqrt(L^2 - rho_c1 rho_c2)
    (Eq. 2); derivatives in the module docstring. The one definition of the pulls: floats for
    the control tick (``math.sqrt``), arrays for maps (``np.sqrt``).

    Args:
        rc1, rc2: Cable lengths rho_c1, rho_c2 [m], floats or arrays of one shape.
        K: Spring stiffness [N/m].
        l0c: Free length of the cable-cross springs [m].
        L: Length of the cable cross's fixed bars [m].
        sqrt: ``math.sqrt`` or ``np.sqrt``.

    Returns:
        Pulls [N] and derivatives [N/m], six floats or arrays.
    """
    a = cable_cross_spring(rc1, rc2, L, sqrt)  # Eq. 2
    Ta = K * (a - l0c)
    c1 = Ta * rc2 / a
    c2 = Ta * rc1 / a
    w = K * l0c / (2.0 * a * a * a)
    g = K * (1.0 - l0c / a)
    return c1, c2, -w * rc2 * rc2, g - w * rc1 * rc2, g - w * rc1 * rc2, -w * rc1 * rc1


def pulls(q: np.ndarray, params: Params) -> np.ndarray:
    """Cable pulls [c1, c2] at the free equilibrium [N], shape (2,) or (n, 2)."""
    q = _as_q(q)
    c1, c2, *_ = pull_terms(q[..., 2], q[..., 3], params.K, params.l0c, params.L, np.sqrt)
    return np.stack([c1, c2], axis=-1)


def pull_jacobian(q: np.ndarray, params: Params) -> np.ndarray:
    """d[c1, c2]/dq at the free equilibrium [N/m], shape (2, 4) or (n, 2, 4)."""
    return tension_jacobian(q, params).cables


class TensionJacobian(NamedTuple):
    """dT/dq of every element at the free equilibrium [N/m] (order of ``statics.Tensions``).

    Attributes:
        springs: The six equivalent springs, shape (..., 6, 4).
        cables: Cables c1, c2, shape (..., 2, 4).
        bars: Actuated bars b1, b2 and the fixed bars A3B4, B3A4, shape (..., 4, 4).
    """

    springs: np.ndarray
    cables: np.ndarray
    bars: np.ndarray


def tension_jacobian(q: np.ndarray, params: Params) -> TensionJacobian:
    """dT/dq of the springs, cables and bars at the free equilibrium [N/m].

    Bar cross: dT_b/drho_bi = K rho_bi / (4 s), db_i/drho_bj = -K (delta_ij (1 - l0b/s) +
    l0b rho_bi rho_bj / (4 s^3)). Cable cross: dT_a/drho_c1 = -K rho_c2 / (2 a) (1 <-> 2),
    the pulls as ``pull_terms``, and the fixed bars -K L (1 - l0c/a): d/drho_c1 =
    K L l0c rho_c2 / (2 a^3) (1 <-> 2).

    Args:
        q: Actuator lengths [m], shape (4,) or (n, 4).
        params: Robot parameters.
    """
    q = _as_q(q)
    K, L = params.K, params.L
    rb1, rb2, rc1, rc2 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    s = bar_cross_side(rb1, rb2, np.sqrt)  # Eq. 1
    a = cable_cross_spring(rc1, rc2, L, np.sqrt)  # Eq. 2
    _, _, d11, d12, d21, d22 = pull_terms(rc1, rc2, K, params.l0c, L, np.sqrt)
    zero = np.zeros_like(s)
    bar_spring = np.stack([K * rb1 / (4.0 * s), K * rb2 / (4.0 * s), zero, zero], -1)
    cable_spring = np.stack([zero, zero, -K * rc2 / (2.0 * a), -K * rc1 / (2.0 * a)], -1)
    springs = np.stack([bar_spring] * 4 + [cable_spring] * 2, axis=-2)
    cables = np.stack([np.stack([zero, zero, d11, d12], -1),
                       np.stack([zero, zero, d21, d22], -1)], axis=-2)  # fmt: skip
    u = params.l0b / (4.0 * s**3)
    v = 1.0 - params.l0b / s
    bar1 = np.stack([-K * (v + u * rb1 * rb1), -K * u * rb1 * rb2, zero, zero], -1)
    bar2 = np.stack([-K * u * rb1 * rb2, -K * (v + u * rb2 * rb2), zero, zero], -1)
    f = K * L * params.l0c / (2.0 * a**3)
    fixed = np.stack([zero, zero, f * rc2, f * rc1], -1)
    bars = np.stack([bar1, bar2, fixed, fixed], axis=-2)
    return TensionJacobian(springs, cables, bars)


def loaded_tension_jacobian(hessian: np.ndarray) -> np.ndarray:
    """dT/dq of the actuator forces [b1, b2, c1, c2] at a loaded equilibrium [N/m], (4, 4).

    dT/dq = -(H_qq - H_qz H_zz^-1 H_zq) (module docstring): the loaded potential's Hessian
    with the passive coordinates eliminated (``equilibrium.LoadedEquilibrium.hessian``).

    Args:
        hessian: d2V/dz2 at the equilibrium, shape (12, 12); z[:4] = q.
    """
    H = np.asarray(hessian, dtype=float)
    Hqq, Hqz, Hzz = H[:4, :4], H[:4, 4:], H[4:, 4:]
    return -(Hqq - Hqz @ np.linalg.solve(Hzz, Hqz.T))
