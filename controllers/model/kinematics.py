"""The paper's analytic model: geometry, forward kinematics and Jacobian (Eqs. 1-2, 5-12).

Numpy only; nothing here imports MuJoCo. Every function takes ``q = [rho_b1, rho_b2, rho_c1,
rho_c2]`` [m] either as shape (4,) or as a batch (n, 4). Single configurations are evaluated with
Python floats (``math``), which is ~10x faster than numpy on 4-vectors and is what the 1 kHz
control loop calls; batches use the same formulas on arrays.

Frame: origin O0 = midpoint of A1B1, x to the right, y up; phi counter-clockwise positive.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from controllers.errors import InadmissibleError
from controllers.model.crosses import (
    bar_cross_jacobian,
    bar_cross_side,
    bar_cross_top,
    cable_cross_jacobian,
    cable_cross_spring,
    cable_cross_spring_squared,
    cable_cross_top,
)
from controllers.model.params import Params

__all__ = [
    "Nodes",
    "admissibility",
    "bar_cross_side",
    "cable_cross_spring",
    "cable_cross_spring_squared",
    "cross_sides",
    "forward",
    "forward_terms",
    "inverse",
    "is_admissible",
    "jacobian",
    "nodes",
    "sample_admissible",
    "spring_lengths",
    "spring_ranges",
]

SPRING_NAMES = ("b_bottom", "b_top", "b_left", "b_right", "c_bottom", "c_top")


def _as_q(q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (4,) or q.ndim > 2:
        raise ValueError(f"q must have shape (4,) or (n, 4), got {q.shape}")
    return q


def cross_sides(q: np.ndarray, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """(s, a) of Eqs. 1-2 [m] for q of shape (4,) or (n, 4): each shape () or (n,)."""
    return (
        bar_cross_side(q[..., 0], q[..., 1], np.sqrt),
        cable_cross_spring(q[..., 2], q[..., 3], params.L, np.sqrt),
    )


def forward_terms(rb1, rb2, rc1, rc2, L, lp, xp):
    """Eqs. 1, 2, 5-7 on separate lengths: the core of ``forward``, and the closed loop's joint
    feedback on Python floats (no array per control tick).

    ``rb1, rb2, rc1, rc2``: the actuator lengths [m], floats (xp = math) or arrays (xp = numpy).

    Args:
        L: Length of the cable cross's fixed bars [m].
        lp: Half thickness of the intermediate component [m].
        xp: ``math`` or ``numpy``.

    Returns:
        (x, y, phi) ([m], [m], [rad]).
    """
    xb, yb = bar_cross_top(rb1, rb2, xp.sqrt)  # Eqs. 1, 6
    xc, yc, phi = cable_cross_top(rc1, rc2, L, xp)  # Eqs. 2, 6, 7
    return xb + xc, yb + 2.0 * lp + yc, phi  # Eq. 5


def forward(q: np.ndarray, params: Params) -> np.ndarray:
    """End-effector pose from actuator lengths (Eqs. 1, 2, 5, 6, 7).

    x = x_b + x_c,  y = y_b + 2 l_p + y_c,  phi = 2 arccos((rho_c1 - rho_c2) / (2 L_A3B3)) - pi,
    with x_b = (rho_b1^2 - rho_b2^2) / (4 L_A1B1), y_b = rho_b1 rho_b2 / (2 L_A1B1),
    x_c = (rho_c1^2 - rho_c2^2) / (4 L_A3B3), y_c = (rho_c1 + rho_c2)/2 * sin(beta).

    Args:
        q: Actuator lengths [m], shape (4,) or (n, 4).
        params: Robot parameters.

    Returns:
        Pose [x, y, phi] of O_m ([m], [m], [rad]), shape (3,) or (n, 3).
    """
    q = _as_q(q)
    if q.ndim == 1:
        rb1, rb2, rc1, rc2 = q.tolist()
        try:
            return np.array(forward_terms(rb1, rb2, rc1, rc2, params.L, params.lp, math))
        except (ValueError, ZeroDivisionError):
            raise InadmissibleError(
                f"forward(q = {q.tolist()} m): the cable cross cannot close "
                "(needs rho_c1 rho_c2 < L^2 and |rho_c1 - rho_c2| < 2 L_A3B3)"
            ) from None
    x, y, phi = forward_terms(q[:, 0], q[:, 1], q[:, 2], q[:, 3], params.L, params.lp, np)
    return np.stack([x, y, phi], axis=-1)


def _jacobian_terms(rb1, rb2, rc1, rc2, L, sqrt):
    """Shared core of jacobian(): the 10 non-zero entries row-major (floats or arrays)."""
    j00, j01, j10, j11 = bar_cross_jacobian(rb1, rb2, sqrt)  # Eq. 8
    j02, j03, j12, j13, j22, j23 = cable_cross_jacobian(rc1, rc2, L, sqrt)  # Eqs. 9-10
    return j00, j01, j02, j03, j10, j11, j12, j13, j22, j23


def jacobian(q: np.ndarray, params: Params) -> np.ndarray:
    """Kinematic Jacobian J = dx/dq = [J_b, J_c] in closed form (Eqs. 8-12).

    J_b = 1/(8 L_A1B1^3) [[rho_b1 (rho_b1^2 + 3 rho_b2^2)/2, -rho_b2 (3 rho_b1^2 + rho_b2^2)/2],
    [rho_b2^3, rho_b1^3], [0, 0]] and J_c = 1/(8 L_A3B3^3) [[E1(1,2), -E1(2,1)],
    [E2(1,2)/W, E2(2,1)/W], [-E3(1,2), E3(2,1)]] with W = sqrt(4L^2 - (rho_c1 + rho_c2)^2) and
    E3 corrected (see docs/paper-notes.md, erratum E3).

    Args:
        q: Actuator lengths [m], shape (4,) or (n, 4).
        params: Robot parameters.

    Returns:
        J in [m/m] for the position rows and [rad/m] for phi, shape (3, 4) or (n, 3, 4).
    """
    q = _as_q(q)
    if q.ndim == 1:
        e = _jacobian_terms(*q.tolist(), params.L, math.sqrt)
        return np.array(
            [[e[0], e[1], e[2], e[3]], [e[4], e[5], e[6], e[7]], [0.0, 0.0, e[8], e[9]]]
        )
    e = _jacobian_terms(q[:, 0], q[:, 1], q[:, 2], q[:, 3], params.L, np.sqrt)
    J = np.zeros((q.shape[0], 3, 4))
    J[:, 0, 0], J[:, 0, 1], J[:, 0, 2], J[:, 0, 3] = e[0], e[1], e[2], e[3]
    J[:, 1, 0], J[:, 1, 1], J[:, 1, 2], J[:, 1, 3] = e[4], e[5], e[6], e[7]
    J[:, 2, 2], J[:, 2, 3] = e[8], e[9]
    return J


def inverse(x: np.ndarray, a: np.ndarray, params: Params) -> np.ndarray:
    """The self-motion manifold in closed form: the q reaching pose x with L_A3B3 = a.

    Inverts Eqs. 5-7: phi fixes the cable direction u = (cos b, sin b), b = (phi + pi)/2; with
    the cable-cross spring length a, rho_c1 - rho_c2 = 2 a cos b and rho_c1 rho_c2 = L^2 - a^2
    (Eq. 2); then O_b = O_m - (0, 2 l_p) - (rho_c1 + rho_c2)/2 u, and the rhombus gives
    rho_b1^2 = 2 s^2 (1 + cos t), rho_b2^2 = 2 s^2 (1 - cos t) with O_b = s (cos t, sin t).
    Admissibility is not checked (see ``is_admissible``).

    Args:
        x: Pose [x, y, phi] ([m], [m], [rad]), shape (3,).
        a: Cable-cross spring length(s) L_A3B3 [m], scalar or shape (n,).
        params: Robot parameters.

    Returns:
        q [m], shape (4,) for a scalar a, else (n, 4); NaN where no cross closes.
    """
    x = np.asarray(x, dtype=float)
    a_arr = np.atleast_1d(np.asarray(a, dtype=float))
    b = 0.5 * (x[2] + np.pi)
    cb, sb = np.cos(b), np.sin(b)
    with np.errstate(invalid="ignore"):
        d = 2.0 * a_arr * cb
        rc1 = 0.5 * (d + np.sqrt(d * d + 4.0 * (params.L**2 - a_arr**2)))
        rc2 = rc1 - d
        half = 0.5 * (rc1 + rc2)
        xb = x[0] - half * cb
        yb = x[1] - 2.0 * params.lp - half * sb
        s2 = xb * xb + yb * yb
        cth = xb / np.sqrt(s2)
        rb1 = np.sqrt(2.0 * s2 * (1.0 + cth))
        rb2 = np.sqrt(2.0 * s2 * (1.0 - cth))
    q = np.stack([rb1, rb2, rc1, rc2], axis=-1)
    q[~(yb > 0)] = np.nan  # the bar cross's top must be above its base
    return q[0] if np.ndim(a) == 0 else q


class Nodes(NamedTuple):
    """Node positions in the base frame [m], each shape (2,) (or (n, 2) for a batch)."""

    A1: np.ndarray
    B1: np.ndarray
    A2: np.ndarray
    B2: np.ndarray
    A3: np.ndarray
    B3: np.ndarray
    A4: np.ndarray
    B4: np.ndarray
    O0: np.ndarray
    Ob: np.ndarray
    Oc: np.ndarray
    Om: np.ndarray


def nodes(q: np.ndarray, params: Params) -> Nodes:
    """Positions of every node of the equilibrium configuration of q (Eqs. 1, 2, 5-7).

    The bar cross is the rhombus of side s (Eq. 1) with A1 = (-s/2, 0), B1 = (s/2, 0); the cable
    cross is the isosceles trapezoid with A3B3 = a (Eq. 2) centred on O_c = O_b + (0, 2 l_p),
    cables along u = (cos beta, sin beta), A4 = A3 + rho_c1 u, B4 = B3 + rho_c2 u.

    Args:
        q: Actuator lengths [m], shape (4,) or (n, 4).
        params: Robot parameters.
    """
    q = _as_q(q)
    rb1, rb2, rc1, rc2 = (q[..., i] for i in range(4))
    s, a = cross_sides(q, params)
    cth = (rb1**2 - rb2**2) / (4 * s**2)
    sth = rb1 * rb2 / (2 * s**2)
    cb = (rc1 - rc2) / (2 * a)
    sb = np.sqrt(1 - cb**2)

    def v(x, y):
        return np.stack(np.broadcast_arrays(x, y), axis=-1)

    zero = np.zeros_like(s)
    A1, B1 = v(-s / 2, zero), v(s / 2, zero)
    A2 = A1 + v(s * cth, s * sth)
    B2 = B1 + v(s * cth, s * sth)
    Ob = 0.5 * (A2 + B2)
    Oc = Ob + v(zero, zero + 2 * params.lp)
    A3, B3 = Oc - v(a / 2, zero), Oc + v(a / 2, zero)
    u = v(cb, sb)
    A4 = A3 + rc1[..., None] * u
    B4 = B3 + rc2[..., None] * u
    Om = 0.5 * (A4 + B4)
    return Nodes(A1, B1, A2, B2, A3, B3, A4, B4, v(zero, zero), Ob, Oc, Om)


def spring_lengths(q: np.ndarray, params: Params) -> np.ndarray:
    """Equilibrium lengths of the six equivalent springs [m] (Eqs. 1-2).

    Order: bar cross bottom A1B1, top A2B2, left A1A2, right B1B2 (all s), cable cross bottom
    A3B3 and top A4B4 (both a). Shape (6,) or (n, 6).
    """
    s, a = cross_sides(_as_q(q), params)
    return np.stack([s, s, s, s, a, a], axis=-1)


def spring_ranges(params: Params) -> np.ndarray:
    """Admissible [min, max] length of each spring [m], shape (6, 2), order of spring_lengths."""
    b = (params.l0b, params.l0b + params.delta_eb)
    c = (params.l0c, params.l0c + params.delta_ec)
    return np.array([b, b, b, b, c, c])


def admissibility(q: np.ndarray, params: Params, tol: float = 0.0) -> list[str]:
    """List every violated condition of one configuration (empty when admissible).

    Conditions: joint limits, springs within [l0, l0 + delta] (so springs and cables are in
    tension), and existence of the cable cross (rho_c1 rho_c2 < L^2, |cos beta| < 1).

    Args:
        q: Actuator lengths [m], shape (4,).
        params: Robot parameters.
        tol: Slack allowed on every bound [m].
    """
    q = _as_q(q)
    if q.ndim != 1:
        raise ValueError("admissibility() takes one configuration, shape (4,)")
    names = ("rho_b1", "rho_b2", "rho_c1", "rho_c2")
    out = []
    for n, v, lo, hi in zip(names, q, params.q_min, params.q_max, strict=True):
        if not (lo - tol <= v <= hi + tol):
            out.append(
                f"{n} = {v * 1e3:.3f} mm outside joint limits [{lo * 1e3:g}, {hi * 1e3:g}] mm"
            )
    a2 = cable_cross_spring_squared(q[2], q[3], params.L)
    if a2 <= 0.0:
        out.append("cable cross cannot close: rho_c1 * rho_c2 >= L^2")
        return out
    a = math.sqrt(a2)
    if abs(q[2] - q[3]) >= 2 * a:
        out.append("cable cross cannot close: |rho_c1 - rho_c2| >= 2 L_A3B3")
    lengths = spring_lengths(q, params)
    for n, ell, (lo, hi) in zip(SPRING_NAMES, lengths, spring_ranges(params), strict=True):
        if not (lo - tol <= ell <= hi + tol):
            out.append(f"spring {n} = {ell * 1e3:.3f} mm outside [{lo * 1e3:g}, {hi * 1e3:g}] mm")
    return out


def sample_admissible(
    params: Params, n: int, rng: np.random.Generator, margin: float = 0.0
) -> np.ndarray:
    """n configurations uniform in the joint box, kept where admissible (rejection sampling).

    Args:
        params: Robot parameters.
        n: Number of configurations.
        rng: Seeded generator.
        margin: Distance kept from every bound [m].

    Returns:
        Actuator lengths [m], shape (n, 4).
    """
    lo = np.asarray(params.q_min) + margin
    hi = np.asarray(params.q_max) - margin
    out: list[np.ndarray] = []
    count = 0
    while count < n:
        q = rng.uniform(lo, hi, size=(4 * n, 4))
        q = q[is_admissible(q, params, tol=-margin)]
        out.append(q)
        count += len(q)
    return np.concatenate(out)[:n]


def is_admissible(q: np.ndarray, params: Params, tol: float = 0.0) -> bool | np.ndarray:
    """Whether q respects joint limits, spring ranges and taut cables.

    Args:
        q: Actuator lengths [m], shape (4,) or (n, 4).
        params: Robot parameters.
        tol: Slack allowed on every bound [m].

    Returns:
        A bool, or a bool array of shape (n,) for a batch.
    """
    q = _as_q(q)
    lo = np.asarray(params.q_min) - tol
    hi = np.asarray(params.q_max) + tol
    ok = np.all((q >= lo) & (q <= hi), axis=-1)
    a2 = cable_cross_spring_squared(q[..., 2], q[..., 3], params.L)
    with np.errstate(invalid="ignore"):
        ok &= (a2 > 0.0) & (np.abs(q[..., 2] - q[..., 3]) < 2 * np.sqrt(a2))
        ell = spring_lengths(q, params)
    r = spring_ranges(params)
    ok &= np.all((ell >= r[:, 0] - tol) & (ell <= r[:, 1] + tol), axis=-1)
    return bool(ok) if q.ndim == 1 else ok
