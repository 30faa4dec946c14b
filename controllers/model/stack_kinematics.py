"""Forward kinematics and the 3 x 2N Jacobian of any stack of crosses, by composition.

Without gravity the intermediate components decouple the crosses' statics (paper, Sec. 2), so
each cross k maps its actuator lengths q_k = (rho_k1, rho_k2) to the pose of its top rail's
centre in the frame of its bottom rail (``controllers.model.crosses``: Eqs. 1, 2, 6, 7), and
the stack's pose is the composition of these transforms bottom-up,

    p_top,k = p_bot,k + R(theta_k) d_k(q_k),   theta_k+1 = theta_k + phi_k(q_k),
    p_bot,k+1 = p_top,k + R(theta_k+1) (0, 2 lp_k),

from p_bot,1 = O0 = (0, 0), theta_1 = 0; the end-effector O_m is p_top,N, its orientation
theta_N+1. For the paper's robot (bars under cables) this is Eq. 5. The Jacobian follows by
the chain rule: the columns of stage k are

    dO_m/dq_k = R(theta_k) dd_k/dq_k + dphi_k/dq_k E (O_m - p_top,k),   dphi/dq_k = dphi_k/dq_k,

E the rotation by +90 degrees (a turn of stage k's top swings everything above it about
p_top,k), with each cross's local Jacobian of Eqs. 8-10. A bar cross translates its top without
turning it (dphi_k/dq_k = 0), so only the cable crosses control phi.

Every function takes q [m] of shape (2N,) (Python floats inside: the control tick's path) or
a batch (n, 2N). Numpy only.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from controllers.errors import InadmissibleError
from controllers.model.crosses import (
    bar_cross_jacobian,
    bar_cross_side,
    bar_cross_top,
    cable_cross_jacobian,
    cable_cross_spring,
    cable_cross_top,
)
from controllers.model.stack import Stack

__all__ = [
    "StageNodes",
    "as_q",
    "forward",
    "forward_list",
    "jacobian",
    "jacobian_list",
    "nodes",
    "self_motion_dimension",
    "stage_tops",
    "task_problem",
    "task_rank",
]


def as_q(q: np.ndarray, stack: Stack) -> np.ndarray:
    """q as a float array of shape (2N,) or (n, 2N), or ValueError."""
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (stack.n_actuators,) or q.ndim > 2:
        n = stack.n_actuators
        raise ValueError(f"q must have shape ({n},) or (n, {n}) for this {stack.label()}, "
                         f"got {q.shape}")  # fmt: skip
    return q


def stage_tops(q: Sequence, stack: Stack, xp=math) -> list[tuple]:
    """Each cross's top in its bottom frame, (dx [m], dy [m], dphi [rad] or None for bars).

    Args:
        q: 2N actuator lengths [m]: floats (xp = math) or arrays of one shape (xp = numpy).
        stack: The stack.
        xp: ``math`` or ``numpy``.
    """
    out = []
    for k, s in enumerate(stack.stages):
        r1, r2 = q[2 * k], q[2 * k + 1]
        if s.is_cables:
            out.append(cable_cross_top(r1, r2, s.L, xp))
        else:
            out.append((*bar_cross_top(r1, r2, xp.sqrt), None))
    return out


def _frames(tops: list[tuple], stack: Stack, xp) -> tuple[list, list]:
    """Bottom and top rail frames of every stage: (x, y, theta, cos theta, sin theta)."""
    x = y = th = 0.0
    c, s = 1.0, 0.0
    bottoms, top_frames = [], []
    last = len(tops) - 1
    for k, (dx, dy, dphi) in enumerate(tops):
        bottoms.append((x, y, th, c, s))
        x, y = x + c * dx - s * dy, y + s * dx + c * dy
        if dphi is not None:  # a cable cross turns its top
            th = th + dphi
            c, s = xp.cos(th), xp.sin(th)
        top_frames.append((x, y, th, c, s))
        if k < last:  # the intermediate component: its upper rail 2 lp above the lower one
            h = 2.0 * stack.intermediates[k].lp
            x, y = x - s * h, y + c * h
    return bottoms, top_frames


def forward_list(q: Sequence[float], stack: Stack) -> tuple[float, float, float]:
    """The pose (x [m], y [m], phi [rad]) of O_m from 2N Python floats [m] (ValueError or
    ZeroDivisionError where a cable cross cannot close)."""
    _, tf = _frames(stage_tops(q, stack, math), stack, math)
    x, y, th, _, _ = tf[-1]
    return x, y, th


def _one(fun, q: np.ndarray, stack: Stack) -> np.ndarray:
    """``fun`` (a ``*_list`` function) of one configuration as an array, or InadmissibleError
    where a cable cross cannot close."""
    try:
        return np.array(fun(q.tolist(), stack))
    except (ValueError, ZeroDivisionError):
        raise InadmissibleError(
            f"{fun.__name__.removesuffix('_list')}(q = {q.tolist()} m): a cable cross cannot "
            "close (needs rho_1 rho_2 < L^2 and |rho_1 - rho_2| < 2a)"
        ) from None


def forward(q: np.ndarray, stack: Stack) -> np.ndarray:
    """End-effector pose of the stack, the composition of the crosses' transforms.

    Args:
        q: Actuator lengths [m], shape (2N,) or (n, 2N), bottom-up.
        stack: The stack.

    Returns:
        Pose [x, y, phi] of O_m ([m], [m], [rad]), shape (3,) or (n, 3).

    Raises:
        InadmissibleError: (one configuration) a cable cross cannot close.
    """
    q = as_q(q, stack)
    if q.ndim == 1:
        return _one(forward_list, q, stack)
    with np.errstate(invalid="ignore", divide="ignore"):
        cols = [q[:, i] for i in range(q.shape[1])]
        _, tf = _frames(stage_tops(cols, stack, np), stack, np)
    x, y, th, _, _ = tf[-1]
    return np.stack(np.broadcast_arrays(x, y, th), axis=-1)


def _local_jacobians(q: Sequence, stack: Stack, sqrt) -> list[tuple]:
    """Each cross's (jx1, jx2, jy1, jy2, jphi1, jphi2) in its bottom frame (Eqs. 8-10)."""
    out = []
    for k, s in enumerate(stack.stages):
        r1, r2 = q[2 * k], q[2 * k + 1]
        if s.is_cables:
            out.append(cable_cross_jacobian(r1, r2, s.L, sqrt))
        else:
            j00, j01, j10, j11 = bar_cross_jacobian(r1, r2, sqrt)
            out.append((j00, j01, j10, j11, None, None))
    return out


def _jacobian_columns(q: Sequence, stack: Stack, xp) -> list[tuple]:
    """The 2N columns (dx, dy, dphi) of J by the chain rule (floats or arrays)."""
    bf, tf = _frames(stage_tops(q, stack, xp), stack, xp)
    xe, ye = tf[-1][0], tf[-1][1]
    cols = []
    for (jx1, jx2, jy1, jy2, jp1, jp2), (_, _, _, c, s), (xt, yt, _, _, _) in zip(
        _local_jacobians(q, stack, xp.sqrt), bf, tf, strict=True
    ):
        for jx, jy, jp in ((jx1, jy1, jp1), (jx2, jy2, jp2)):
            gx, gy = c * jx - s * jy, s * jx + c * jy
            if jp is None:
                cols.append((gx, gy, 0.0))
            else:  # the turn swings O_m about this stage's top centre
                cols.append((gx - jp * (ye - yt), gy + jp * (xe - xt), jp))
    return cols


def jacobian_list(q: Sequence[float], stack: Stack) -> list[list[float]]:
    """J(q) as 3 rows of 2N Python floats ([m/m], [rad/m]), from 2N floats [m]."""
    cols = _jacobian_columns(q, stack, math)
    return [[c[r] for c in cols] for r in range(3)]


def jacobian(q: np.ndarray, stack: Stack) -> np.ndarray:
    """The kinematic Jacobian J = dx/dq of the stack, analytic (chain rule of the crosses').

    Args:
        q: Actuator lengths [m], shape (2N,) or (n, 2N).
        stack: The stack.

    Returns:
        J in [m/m] for the position rows and [rad/m] for phi, shape (3, 2N) or (n, 3, 2N).

    Raises:
        InadmissibleError: (one configuration) a cable cross cannot close.
    """
    q = as_q(q, stack)
    if q.ndim == 1:
        return _one(jacobian_list, q, stack)
    with np.errstate(invalid="ignore", divide="ignore"):
        cols = _jacobian_columns([q[:, i] for i in range(q.shape[1])], stack, np)
    n = q.shape[0]
    return np.stack([np.stack([np.broadcast_to(c[r], (n,)) for c in cols], axis=-1)
                     for r in range(3)], axis=1)  # fmt: skip


class StageNodes(NamedTuple):
    """One cross's nodes in the base frame [m] (each shape (2,)) and its rails.

    Attributes:
        A_bot, B_bot: The bottom nodes (on the rail below: the base or a component).
        A_top, B_top: The top nodes (on the rail above); bar 1 is A_bot-B_top, bar 2
            B_bot-A_top; the sides A_bot-A_top, B_bot-B_top are springs (bars) or cables.
        O_bot, O_top: The bottom and top rail centres.
        theta_bot, theta_top: The rails' angles [rad] (counter-clockwise from x).
        side: The bottom and top sides' length, s (Eq. 1) or a (Eq. 2) [m].
    """

    A_bot: np.ndarray
    B_bot: np.ndarray
    A_top: np.ndarray
    B_top: np.ndarray
    O_bot: np.ndarray
    O_top: np.ndarray
    theta_bot: float
    theta_top: float
    side: float


def nodes(q: np.ndarray, stack: Stack) -> tuple[StageNodes, ...]:
    """Every cross's nodes at the equilibrium of q [m], shape (2N,), bottom-up.

    In its bottom frame a bar cross is the rhombus A_bot = (-s/2, 0), B_bot = (s/2, 0),
    A_top = A_bot + d, B_top = B_bot + d (d of Eq. 6); a cable cross the isosceles trapezoid
    A_bot = (-a/2, 0), B_bot = (a/2, 0), A_top = A_bot + rho_1 u, B_top = B_bot + rho_2 u,
    u = (cos beta, sin beta) the cables' direction.
    """
    q = as_q(q, stack).tolist()
    bf, tf = _frames(stage_tops(q, stack, math), stack, math)
    out = []
    for k, st in enumerate(stack.stages):
        r1, r2 = q[2 * k], q[2 * k + 1]
        x0, y0, th0, c, s = bf[k]
        if st.is_cables:
            side = cable_cross_spring(r1, r2, st.L)
            cb = (r1 - r2) / (2.0 * side)
            u = np.array([cb, math.sqrt(1.0 - cb * cb)])
            local = [(-side / 2, 0.0), (side / 2, 0.0)]
            local += [np.array(local[0]) + r1 * u, np.array(local[1]) + r2 * u]
        else:
            side = bar_cross_side(r1, r2)
            dx, dy = bar_cross_top(r1, r2)
            local = [(-side / 2, 0.0), (side / 2, 0.0), (dx - side / 2, dy), (dx + side / 2, dy)]
        R = np.array([[c, -s], [s, c]])
        o = np.array([x0, y0])
        pts = [o + R @ np.asarray(p, dtype=float) for p in local]
        out.append(StageNodes(*pts, o, np.array(tf[k][:2]), th0, tf[k][2], side))
    return tuple(out)


# --- what the stack can do -----------------------------------------------------------------


def task_rank(stack: Stack, q: np.ndarray) -> int:
    """rank J(q) (numerically, relative tolerance 1e-9), at most 3."""
    s = np.linalg.svd(jacobian(q, stack), compute_uv=False)
    return int(np.sum(s > 1e-9 * max(float(s[0]), 1e-300)))


def self_motion_dimension(stack: Stack, q: np.ndarray) -> int:
    """Dimension of the self-motion manifold at q: 2N - rank J(q)."""
    return stack.n_actuators - task_rank(stack, q)


def task_problem(stack: Stack) -> str | None:
    """Why the stack cannot span the three-coordinate task (x, y, phi), or None if it can.

    The task needs rank J = 3: at least three actuators (N >= 2), and a cable cross (bar
    crosses translate their tops without turning them, so phi has no actuator).
    """
    if stack.n_actuators < 3:
        return (f"rank J <= {stack.n_actuators} < 3: fewer than three actuators "
                f"({stack.label()}) for the three task coordinates (x, y, phi)")  # fmt: skip
    if not stack.cable_actuators:
        return (f"rank J = 2 < 3: no cable cross ({stack.label()}); bar crosses translate "
                "their tops without turning them, so no actuator moves phi")  # fmt: skip
    return None
