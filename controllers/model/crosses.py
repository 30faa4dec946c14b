"""One Snelson cross on its own: Eqs. 1-2 and 5-10 stage by stage, the one definitions.

A cross's statics are decoupled from its neighbours' (the intermediate components, paper
Sec. 2), so each cross maps its two actuator lengths to the pose of its top rail's centre in
the frame of its bottom rail (origin at the bottom rail's centre, x along the rail):

* ``bar_cross_top``: the bar-actuated cross's rhombus (Eq. 1), its top translated by
  (x_b, y_b) of Eq. 6, not rotated; ``bar_cross_jacobian``: its 2x2 Jacobian (Eq. 8).
* ``cable_cross_top``: the cable-actuated cross's isosceles trapezoid (Eq. 2), its top at
  (x_c, y_c) of Eq. 6 and turned by phi of Eq. 7; ``cable_cross_jacobian``: its 3x2 Jacobian
  (Eq. 9, with Eq. 10's E3 as corrected, docs/paper-notes.md).

The paper's two-stage model (``controllers.model.kinematics``) and any stack
(``controllers.model.stack_kinematics``) call these, so every caller gets the same float
operations, to the last bit. Each takes Python floats (``math``: the control tick's) or arrays
of one shape (``numpy``). Numpy only.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "bar_cross_jacobian",
    "bar_cross_side",
    "bar_cross_top",
    "cable_cross_jacobian",
    "cable_cross_spring",
    "cable_cross_spring_squared",
    "cable_cross_top",
]

_acos, _pi = math.acos, math.pi


def bar_cross_side(rb1, rb2, sqrt=math.sqrt):
    """Eq. 1: the side s = L_A1B1 = 1/2 sqrt(rho_b1^2 + rho_b2^2) of the bar cross's rhombus [m].

    The one definition of Eq. 1, so that every caller (the model, the costs, the laws, the
    plant's assembly) gets the same float operations, to the last bit.

    Args:
        rb1, rb2: Bar lengths rho_b1, rho_b2 [m], floats or arrays of one shape.
        sqrt: ``math.sqrt`` for floats (the control tick's), ``np.sqrt`` for arrays.
    """
    return 0.5 * sqrt(rb1 * rb1 + rb2 * rb2)


def cable_cross_spring_squared(rc1, rc2, L):
    """Eq. 2 squared: a^2 = L^2 - rho_c1 rho_c2 [m^2], <= 0 where the cable cross cannot close.

    Args:
        rc1, rc2, L: Cable lengths and fixed-bar length [m], as ``cable_cross_spring``'s.
    """
    return L * L - rc1 * rc2


def cable_cross_spring(rc1, rc2, L, sqrt=math.sqrt):
    """Eq. 2: the length a = L_A3B3 = L_A4B4 = sqrt(L^2 - rho_c1 rho_c2) of the cable cross's
    two springs [m], the one definition (as Eq. 1's).

    Args:
        rc1, rc2: Cable lengths rho_c1, rho_c2 [m], floats or arrays of one shape.
        L: Length of the cable cross's fixed bars [m].
        sqrt: ``math.sqrt`` for floats (ValueError where the cross cannot close) or
            ``np.sqrt`` for arrays (NaN there).
    """
    return sqrt(cable_cross_spring_squared(rc1, rc2, L))


def bar_cross_top(rb1, rb2, sqrt=math.sqrt):
    """Eqs. 1 and 6: the bar cross's top centre in its bottom frame, (x_b, y_b) [m].

    x_b = (rho_b1^2 - rho_b2^2) / (4 s),  y_b = rho_b1 rho_b2 / (2 s),  s of Eq. 1; the top
    side stays parallel to the bottom one (the rhombus), so the top does not turn.

    Args:
        rb1, rb2: Bar lengths [m], floats or arrays.
        sqrt: ``math.sqrt`` or ``np.sqrt``.
    """
    s = bar_cross_side(rb1, rb2, sqrt)  # Eq. 1
    return (rb1 * rb1 - rb2 * rb2) / (4.0 * s), rb1 * rb2 / (2.0 * s)  # Eq. 6


def cable_cross_top(rc1, rc2, L, xp):
    """Eqs. 2, 6 and 7: the cable cross's top centre in its bottom frame and its turn,
    (x_c [m], y_c [m], phi [rad]).

    With a of Eq. 2 and cos(beta) = (rho_c1 - rho_c2) / (2a) the cables' direction:
    x_c = (rho_c1^2 - rho_c2^2) / (4a),  y_c = (rho_c1 + rho_c2)/2 sin(beta),
    phi = 2 arccos((rho_c1 - rho_c2) / (2a)) - pi (counter-clockwise positive).

    Args:
        rc1, rc2: Cable lengths [m], floats (xp = math) or arrays (xp = numpy).
        L: Length of the fixed bars [m].
        xp: ``math`` or ``numpy``.
    """
    sqrt = xp.sqrt
    a = cable_cross_spring(rc1, rc2, L, sqrt)  # Eq. 2
    c = (rc1 - rc2) / (2.0 * a)  # cos(beta), cable direction
    sb = sqrt(1.0 - c * c)
    xc = (rc1 * rc1 - rc2 * rc2) / (4.0 * a)  # Eq. 6
    yc = 0.5 * (rc1 + rc2) * sb
    phi = 2.0 * _acos(c) - _pi if xp is math else 2.0 * np.arccos(c) - np.pi  # Eq. 7
    return xc, yc, phi


def bar_cross_jacobian(rb1, rb2, sqrt=math.sqrt):
    """Eq. 8: d(x_b, y_b)/d(rho_b1, rho_b2), the 2x2 entries (j00, j01, j10, j11) [m/m].

    J_b = 1/(8 L_A1B1^3) [[rho_b1 (rho_b1^2 + 3 rho_b2^2)/2, -rho_b2 (3 rho_b1^2 + rho_b2^2)/2],
    [rho_b2^3, rho_b1^3]]; its phi row is zero (the top does not turn).

    Args:
        rb1, rb2: Bar lengths [m], floats or arrays.
        sqrt: ``math.sqrt`` or ``np.sqrt``.
    """
    S = rb1 * rb1 + rb2 * rb2
    k_b = 1.0 / (S * sqrt(S))  # 1 / (8 L_A1B1^3), since L_A1B1 = sqrt(S) / 2
    j00 = k_b * rb1 * (rb1 * rb1 + 3.0 * rb2 * rb2) / 2.0  # Eq. 8
    j01 = -k_b * rb2 * (3.0 * rb1 * rb1 + rb2 * rb2) / 2.0
    j10 = k_b * rb2 * rb2 * rb2
    j11 = k_b * rb1 * rb1 * rb1
    return j00, j01, j10, j11


def cable_cross_jacobian(rc1, rc2, L, sqrt=math.sqrt):
    """Eqs. 9-10: d(x_c, y_c, phi)/d(rho_c1, rho_c2), the entries (jx1, jx2, jy1, jy2, jphi1,
    jphi2) [m/m] and [rad/m].

    J_c = 1/(8 L_A3B3^3) [[E1(1,2), -E1(2,1)], [E2(1,2)/W, E2(2,1)/W], [-E3(1,2), E3(2,1)]]
    with W = sqrt(4L^2 - (rho_c1 + rho_c2)^2) and E3 corrected (docs/paper-notes.md, erratum
    E3).

    Args:
        rc1, rc2: Cable lengths [m], floats or arrays.
        L: Length of the fixed bars [m].
        sqrt: ``math.sqrt`` (ValueError outside the domain) or ``np.sqrt`` (NaN there).
    """
    a2 = cable_cross_spring_squared(rc1, rc2, L)  # Eq. 2
    a = sqrt(a2)
    k_c = 1.0 / (8.0 * a2 * a)
    L2 = L * L
    sig = rc1 + rc2
    W = sqrt(4.0 * L2 - sig * sig)
    sb = sqrt(1.0 - (rc1 - rc2) ** 2 / (4.0 * a2))

    # Eq. 9 with Eq. 10's E1, E2, E3 (E_k(i, j) written out, i, j = 1, 2 and 2, 1: this runs
    # every control tick, and nested functions cost more than the arithmetic)
    # E1(ri, rj) = 4 L^2 ri - 3 rj ri^2 - rj^3
    j02 = k_c * (4.0 * L2 * rc1 - 3.0 * rc2 * rc1 * rc1 - rc2 * rc2 * rc2)
    j03 = -k_c * (4.0 * L2 * rc2 - 3.0 * rc1 * rc2 * rc2 - rc1 * rc1 * rc1)
    # E2(ri, rj) = 8 L^4 - 4 ri L^2 (ri + 3 rj) + rj (3 ri - rj) sig^2
    e2 = 8.0 * L2 * L2
    j12 = k_c * (e2 - 4.0 * rc1 * L2 * (rc1 + 3.0 * rc2) + rc2 * (3.0 * rc1 - rc2) * sig * sig) / W
    j13 = k_c * (e2 - 4.0 * rc2 * L2 * (rc2 + 3.0 * rc1) + rc1 * (3.0 * rc2 - rc1) * sig * sig) / W
    # E3(ri, rj) = 8 a^2 (1 + rj (ri - rj) / (2 a^2)) / sin(beta), as corrected: rho_j (rho_i -
    # rho_j), not rho_i (rho_i - rho_j)
    j22 = -k_c * (8.0 * a2 * (1.0 + rc2 * (rc1 - rc2) / (2.0 * a2)) / sb)
    j23 = k_c * (8.0 * a2 * (1.0 + rc1 * (rc2 - rc1) / (2.0 * a2)) / sb)
    return j02, j03, j12, j13, j22, j23
