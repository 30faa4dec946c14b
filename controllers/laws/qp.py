"""The task-priority QP of law ``tension_qp``, for any number of redundant degrees of freedom.

Over the actuator rates qdot (n of them) with the task J qdot = v (m rows, m < n):

    stage 1:  min 1/2 |qdot - qdot_d|^2 + 1/2 lambda^2 |qdot|^2
              s.t. J qdot = v,  lo <= qdot <= hi,  G qdot <= h;

under the equality 1/2 lambda^2 |qdot|^2 only shrinks the self-motion part (the task part is
fixed): "damping on the secondary term only". With no limit active the solution is
qdot* = J^+ v + (I - J^+ J) qdot_d / (1 + lambda^2), Eq. 14 when qdot_d = -k grad h.

When stage 1 is infeasible the task gets a slack sigma = J qdot - v, weighted in the paper's
units (``TASK_WEIGHT``: each mm/s or deg/s of task rate counts the same), and the pull rows
(``soft`` rows of G) a slack s >= 0 a million times dearer (``SLACK_WEIGHT``):

    stage 2:  min 1/2 |qdot - qdot_d|^2 + W/2 |D sigma|^2 + W S/2 |s|^2
              s.t. lo <= qdot <= hi,  G_hard qdot <= h_hard,  G_soft qdot - s <= h_soft,

the least-violating task, pulls relaxed only where nothing else is feasible. When even that
is infeasible (the hard rows contradict each other, e.g. q beyond a barrier's band), stage 3
relaxes every barrier to "do not go further out" (h <- max(h, 0), lo <- min(lo, 0),
hi <- max(hi, 0)). ``solve_task_qp`` returns which stage answered; ``status = "failed"``
(solver error) leaves the fallback to the caller.

The solver is DAQP (a dual active-set solver, Arnstrom et al.; on this 4-variable problem about
9 us, against 27-67 us for quadprog, piqp and proxqp through qpsolvers and 1-2 ms for OSQP and
interior-point solvers: docs/tension-study.md). It is the one dependency beyond numpy that
``controllers`` imports, lazily, here (extra ``qp``). Numpy only otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from controllers.errors import ConfigError

__all__ = ["SLACK_WEIGHT", "TASK_WEIGHT", "QpResult", "daqp_module", "solve_task_qp"]

TASK_WEIGHT = 1e6
"""W: weight of the task slack against the secondary objective (a lexicographic order to
about 1e-6 of the secondary term)."""
SLACK_WEIGHT = 1e6
"""S: weight of a pull's slack against the task's."""
_PAPER_UNITS = (1e3, 1e3, 180.0 / math.pi)  # D: the task rate in mm/s, mm/s and deg/s
_TOL = 1e-9  # feasibility tolerance of a row [its unit per s]
_BIG = 1e20  # "no bound" for DAQP
_EQ, _INEQ = 5, 0  # DAQP's sense flags: equality, inequality


def daqp_module() -> Any:
    """The QP solver's module (imported on first use).

    Raises:
        ConfigError: DAQP is not installed (naming the extra that brings it).
    """
    try:
        import daqp
    except ImportError:
        raise ConfigError(
            "law 'tension_qp' needs the QP solver DAQP, which is not installed: "
            "pip install 'tensegrity-sim[qp]' (or pip install daqp)"
        ) from None
    return daqp


class QpResult(NamedTuple):
    """The rates a stage answered with.

    Attributes:
        qdot: Actuator rates [m/s], shape (n,) (zeros when failed).
        stage: 1 (the task exact), 2 (least-violating task), 3 (barriers relaxed), 0 (failed).
        task_residual: |D (J qdot - v)| in the paper's units (mm/s and deg/s).
        pull_slack: Largest violation of a soft row [its unit per s] (0 in stage 1).
        status: ``"ok"``, ``"relaxed"`` or ``"failed"`` (with DAQP's exit flag).
    """

    qdot: np.ndarray
    stage: int
    task_residual: float
    pull_slack: float
    status: str


def _solve(H, f, A, upper, lower, sense) -> tuple[np.ndarray | None, int]:
    daqp = daqp_module()
    try:
        x, _, flag, _ = daqp.solve(H, f, A, upper, lower, sense)
    except Exception:
        return None, -100
    return (np.asarray(x, dtype=float), flag) if flag in (1, 2) else (None, flag)


def solve_task_qp(
    J: np.ndarray,
    v: Sequence[float],
    qdot_d: Sequence[float],
    lam2: float,
    lo: Sequence[float],
    hi: Sequence[float],
    G: np.ndarray,
    h: Sequence[float],
    soft: Sequence[bool],
    weights: Sequence[float] = _PAPER_UNITS,
) -> QpResult:
    """Stages 1-3 of the module docstring (DAQP).

    Args:
        J: Task Jacobian, shape (m, n).
        v: Task rate, shape (m,) ([m/s], [m/s], [rad/s] for this robot).
        qdot_d: Desired rates of the secondary term [m/s], shape (n,).
        lam2: lambda^2 of the damping on the secondary term [-].
        lo, hi: Bounds on qdot [m/s], shape (n,) (+-inf: none).
        G: Rows of the inequalities G qdot <= h, shape (r, n).
        h: Their right-hand sides, shape (r,).
        soft: Which rows may take a slack in stage 2 (the pulls), shape (r,).
        weights: D, the task's units in the residual's norm (mm/s, mm/s, deg/s per SI unit).
    """
    J, G = np.asarray(J, dtype=float), np.asarray(G, dtype=float).reshape(-1, J.shape[1])
    v, qd = np.asarray(v, dtype=float), np.asarray(qdot_d, dtype=float)
    m, n = J.shape
    r = len(G)
    lo_b = np.maximum(np.asarray(lo, dtype=float), -_BIG)
    hi_b = np.minimum(np.asarray(hi, dtype=float), _BIG)
    h = np.asarray(h, dtype=float)
    w = np.asarray(weights, dtype=float)
    # stage 1: the task as equality rows after the inequality rows
    sense = np.zeros(n + r + m, dtype=np.int32)
    sense[n + r :] = _EQ
    x, _ = _solve((1.0 + lam2) * np.identity(n), -qd, np.concatenate([G, J]),
                  np.concatenate([hi_b, h, v]),
                  np.concatenate([lo_b, np.full(r, -_BIG), v]), sense)  # fmt: skip
    if x is not None:
        e = w * (J @ x - v)
        return QpResult(x, 1, math.sqrt(float(e @ e)), 0.0, "ok")
    # stages 2-3: variables (qdot, s) with s the soft rows' slacks
    soft = np.asarray(soft, dtype=bool)
    k = int(soft.sum())
    D2 = w * w
    H = np.zeros((n + k, n + k))
    H[:n, :n] = (1.0 + lam2) * np.eye(n) + TASK_WEIGHT * (J.T * D2) @ J
    H[n:, n:] = TASK_WEIGHT * SLACK_WEIGHT * np.eye(k)
    f = np.concatenate([-qd - TASK_WEIGHT * (J.T * D2) @ v, np.zeros(k)])
    A2 = np.hstack([G, np.zeros((r, k))])
    A2[np.flatnonzero(soft), n + np.arange(k)] = -1.0
    for stage, (lo2, hi2, h2) in enumerate(
        ((lo_b, hi_b, h), (np.minimum(lo_b, 0.0), np.maximum(hi_b, 0.0), np.maximum(h, 0.0))),
        start=2,
    ):
        up = np.concatenate([hi2, np.full(k, _BIG), h2])
        low = np.concatenate([lo2, np.zeros(k), np.full(r, -_BIG)])
        x, flag = _solve(H, f, A2, up, low, np.zeros(n + k + r, dtype=np.int32))
        if x is not None:
            q = x[:n]
            res = float(np.linalg.norm(w * (J @ q - v)))
            slack = float(x[n:].max()) if k else 0.0
            return QpResult(q, stage, res, max(slack, 0.0), "ok" if stage == 2 else "relaxed")
    return QpResult(np.zeros(n), 0, math.inf, math.inf, f"failed (DAQP exit flag {flag})")
