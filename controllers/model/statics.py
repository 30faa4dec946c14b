"""Statics of the two Snelson crosses: potential energies (Eq. 4), their derivatives, tensions.

The energies are written, as in the paper, as functions of the actuated coordinates and of the
unconstrained ones: q_u1 = [L_A1B1, L_A1A2, L_B1B2] for the bar cross and q_u2 = L_A3B3 for the
cable cross; the remaining side (A2B2, resp. A4B4) follows from the closed geometry. The
gradient is taken by complex step (exact to round-off, no truncation error) and the Hessian by
central differences of that gradient.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controllers.model.kinematics import _as_q, cross_sides
from controllers.model.params import Params
from controllers.model.tension import pull_terms

__all__ = [
    "Tensions",
    "analytic_unconstrained",
    "energy_bar_cross",
    "energy_cable_cross",
    "energy_gradient",
    "energy_hessian",
    "potential_energy",
    "potential_energy_gradient",
    "tensions",
]


def _top_side_bar(rb1, rb2, d, e, f):
    """L_A2B2 of the quadrilateral with A1B1 = d, A1A2 = e, B1B2 = f, A1B2 = rb1, B1A2 = rb2."""
    xa = (d * d + e * e - rb2 * rb2) / (2 * d)  # A2 on circles (A1, e) and (B1, rb2)
    ya = np.sqrt(e * e - xa * xa)
    xb = (d * d + rb1 * rb1 - f * f) / (2 * d)  # B2 on circles (A1, rb1) and (B1, f)
    yb = np.sqrt(rb1 * rb1 - xb * xb)
    return np.sqrt((xb - xa) ** 2 + (yb - ya) ** 2)


def _top_side_cable(rc1, rc2, a, L):
    """L_A4B4 of the quadrilateral with A3B3 = a, A3B4 = B3A4 = L, A3A4 = rc1, B3B4 = rc2."""
    xa = (a * a + rc1 * rc1 - L * L) / (2 * a)  # A4 on circles (A3, rc1) and (B3, L)
    ya = np.sqrt(rc1 * rc1 - xa * xa)
    xb = (a * a + L * L - rc2 * rc2) / (2 * a)  # B4 on circles (A3, L) and (B3, rc2)
    yb = np.sqrt(L * L - xb * xb)
    return np.sqrt((xb - xa) ** 2 + (yb - ya) ** 2)


def energy_bar_cross(q1: np.ndarray, qu1: np.ndarray, params: Params) -> np.ndarray:
    """Potential energy U1 of the bar-actuated cross (Eq. 4) [J].

    U1 = K/2 ((L_A2B2(q1, q_u1) - l0b)^2 + sum_j (q_u1[j] - l0b)^2).

    Args:
        q1: ``[rho_b1, rho_b2]`` [m], shape (2,).
        qu1: ``[L_A1B1, L_A1A2, L_B1B2]`` [m], shape (3,) (complex allowed, for the complex step).
        params: Robot parameters.
    """
    d, e, f = qu1[0], qu1[1], qu1[2]
    top = _top_side_bar(q1[0], q1[1], d, e, f)
    return 0.5 * params.K * ((top - params.l0b) ** 2 + sum((u - params.l0b) ** 2 for u in qu1))


def energy_cable_cross(q2: np.ndarray, qu2: np.ndarray, params: Params) -> np.ndarray:
    """Potential energy U2 of the cable-actuated cross (Eq. 4) [J].

    U2 = K/2 ((L_A4B4(q2, q_u2) - l0c)^2 + (q_u2 - l0c)^2).

    Args:
        q2: ``[rho_c1, rho_c2]`` [m], shape (2,).
        qu2: ``[L_A3B3]`` [m], shape (1,).
        params: Robot parameters.
    """
    top = _top_side_cable(q2[0], q2[1], qu2[0], params.L)
    return 0.5 * params.K * ((top - params.l0c) ** 2 + (qu2[0] - params.l0c) ** 2)


def analytic_unconstrained(q: np.ndarray, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """The paper's equilibrium values of q_u1 (Eq. 1: all sides s) and q_u2 (Eq. 2: a) [m]."""
    q = _as_q(q)
    s, a = cross_sides(q, params)
    return np.array([s, s, s]), np.array([a])


def _energy(cross: int):
    if cross not in (1, 2):
        raise ValueError(f"cross must be 1 (bar-actuated) or 2 (cable-actuated), got {cross}")
    return energy_bar_cross if cross == 1 else energy_cable_cross


def energy_gradient(cross: int, qi: np.ndarray, qu: np.ndarray, params: Params) -> np.ndarray:
    """dU_i/dq_ui [N] by complex step, shape (3,) for cross 1 and (1,) for cross 2."""
    U = _energy(cross)
    qu = np.asarray(qu, dtype=float)
    h = 1e-30
    g = np.empty(qu.shape)
    for j in range(qu.size):
        z = qu.astype(complex)
        z[j] += 1j * h
        g[j] = np.imag(U(np.asarray(qi, dtype=float), z, params)) / h
    return g


def energy_hessian(cross: int, qi: np.ndarray, qu: np.ndarray, params: Params) -> np.ndarray:
    """d2U_i/dq_ui2 [N/m] (central differences of energy_gradient), symmetric."""
    qu = np.asarray(qu, dtype=float)
    h = 1e-6
    H = np.empty((qu.size, qu.size))
    for j in range(qu.size):
        e = np.zeros(qu.size)
        e[j] = h
        g_plus = energy_gradient(cross, qi, qu + e, params)
        g_minus = energy_gradient(cross, qi, qu - e, params)
        H[:, j] = (g_plus - g_minus) / (2 * h)
    return 0.5 * (H + H.T)


def potential_energy(q: np.ndarray, params: Params) -> float | np.ndarray:
    """U1 + U2 at the analytic equilibrium [J]: 2K (s - l0b)^2 + K (a - l0c)^2.

    Args:
        q: Actuator lengths [m], shape (4,) or (n, 4).
        params: Robot parameters.
    """
    q = _as_q(q)
    s, a = cross_sides(q, params)
    return 2 * params.K * (s - params.l0b) ** 2 + params.K * (a - params.l0c) ** 2


def potential_energy_gradient(q: np.ndarray, params: Params) -> np.ndarray:
    """d(U1 + U2)/dq [N], shape (4,) or (n, 4).

    dU/drho_bi = K (s - l0b) rho_bi / s;  dU/drho_c1 = -K (a - l0c) rho_c2 / a (and 1 <-> 2).
    """
    q = _as_q(q)
    s, a = cross_sides(q, params)
    tb = params.K * (s - params.l0b) / s
    tc = -params.K * (a - params.l0c) / a
    return np.stack([tb * q[..., 0], tb * q[..., 1], tc * q[..., 3], tc * q[..., 2]], axis=-1)


class Tensions(NamedTuple):
    """Axial forces at equilibrium [N], tension positive (bars are in compression: negative).

    Attributes:
        springs: The six equivalent springs, order of ``kinematics.spring_lengths``.
        cables: Cables c1 (A3A4), c2 (B3B4).
        bars: Actuated bars b1 (A1B2), b2 (B1A2), fixed bars A3B4, B3A4.
    """

    springs: np.ndarray
    cables: np.ndarray
    bars: np.ndarray


def tensions(q: np.ndarray, params: Params) -> Tensions:
    """Tensions in every spring, cable and bar at the analytic equilibrium [N].

    Force densities of the self-stressed rhombus and isosceles trapezoid (the rails carry no
    load): bar cross T = K (s - l0b) in the four springs, -T rho_bi / s in bar i; cable cross
    T_c = K (a - l0c) in the two springs, T_c rho_c2 / a in cable c1, T_c rho_c1 / a in c2
    (``tension.pull_terms``) and -T_c L / a in each fixed bar. Their Jacobian dT/dq is
    ``tension.tension_jacobian``.

    Args:
        q: Actuator lengths [m], shape (4,) or (n, 4).
        params: Robot parameters.
    """
    q = _as_q(q)
    s, a = cross_sides(q, params)
    T = params.K * (s - params.l0b)
    Tc = params.K * (a - params.l0c)
    springs = np.stack([T, T, T, T, Tc, Tc], axis=-1)
    c1, c2, *_ = pull_terms(q[..., 2], q[..., 3], params.K, params.l0c, params.L, np.sqrt)
    cables = np.stack([c1, c2], axis=-1)
    bars = np.stack(
        [-T * q[..., 0] / s, -T * q[..., 1] / s, -Tc * params.L / a, -Tc * params.L / a], axis=-1
    )
    return Tensions(springs, cables, bars)
