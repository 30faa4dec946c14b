"""The self-motion left at given poses for a stack: a (2N - 3)-dimensional manifold.

The paper's robot has a one-dimensional self-motion, sampled in closed form
(``tensegrity_sim.analyses.self_motion``). A stack's is (2N - 3)-dimensional and has no closed
form; at each pose (``stack_manifold_stats``, warm-started from the previous pose):

* ``reachable``: some admissible configuration reaches it (``controllers.laws.stack_ik.reach``);
* ``best_margin``: the distance to the actuator limits at the optimum of the barrier cost h_d
  (``distance_to_limits``: the configuration farthest from every stroke limit in its sense), a
  lower bound of the largest margin on the manifold;
* ``arc_length`` (the self-motion extent): from that configuration, the longest admissible arc
  in q-space along one direction of an orthonormal basis of ker J, both ways (walked in steps
  of ``STEP``, re-projected onto the manifold), the largest over the 2N - 3 directions. For a
  one-dimensional manifold it is the paper's arc length of the component reached.

The a-range fields of ``SelfMotion`` (the paper's cable-cross spring length) are NaN. Numpy
only.
"""

from __future__ import annotations

import numpy as np

from controllers.laws import registry, stack_ik
from controllers.model import stack_kinematics as sk
from controllers.model import stack_statics as ss
from controllers.model.stack import Stack
from tensegrity_sim.analyses.self_motion import SelfMotion

__all__ = ["STEP", "self_motion_extent", "stack_manifold_stats", "stack_reachable"]

STEP = 2e-3  # [m] in q-space, the extent's resolution
_MAX_STEPS = 300


def _joint_margin(q: np.ndarray, stack: Stack) -> float:
    return float(np.min(np.minimum(q - np.asarray(stack.q_min), np.asarray(stack.q_max) - q)))


def self_motion_extent(q: np.ndarray, x: np.ndarray, stack: Stack) -> float:
    """The longest admissible arc through q along one basis direction of ker J [m]."""
    J = sk.jacobian(q, stack)
    Z = np.linalg.svd(J)[2][3:]  # rows: an orthonormal basis of ker J
    best = 0.0
    for z in Z:
        length = 0.0
        for sign in (1.0, -1.0):
            p, d = q.copy(), sign * z
            for _ in range(_MAX_STEPS):
                nxt = stack_ik.project(p + STEP * d, x, stack)
                if nxt is None or not ss.is_admissible(nxt, stack):
                    break
                length += float(np.linalg.norm(nxt - p))
                Jn = sk.jacobian(nxt, stack)
                step = nxt - p  # keep walking the same way, in the new tangent space
                t = step - Jn.T @ np.linalg.solve(Jn @ Jn.T, Jn @ step)
                d = t / np.linalg.norm(t) if np.linalg.norm(t) > 0 else d
                p = nxt
        best = max(best, length)
    return best


def stack_reachable(x: np.ndarray, stack: Stack) -> np.ndarray:
    """Whether each pose of x, shape (P, 3), is reachable (warm-started pose to pose)."""
    out, hint = np.zeros(len(x), dtype=bool), None
    for i, xi in enumerate(np.atleast_2d(x)):
        out[i], q = stack_ik.reach(xi, stack, hint)
        hint = q if out[i] else hint
    return out


def stack_manifold_stats(x: np.ndarray, stack: Stack, extent: bool = True) -> SelfMotion:
    """``SelfMotion`` of a stack at each pose of x, shape (P, 3) (see the module docstring).

    Args:
        x: Poses [x, y, phi] ([m], [m], [rad]), shape (P, 3) or (3,).
        stack: The stack.
        extent: Also walk the self-motion (``arc_length``); False: NaN (a cheaper map).
    """
    X = np.atleast_2d(np.asarray(x, dtype=float))
    P = len(X)
    ok = np.zeros(P, dtype=bool)
    margin, arc = np.full(P, np.nan), np.full(P, np.nan)
    cost = registry.make_cost("distance_to_limits", stack)
    hint = None
    for i, xi in enumerate(X):
        ok[i], q = stack_ik.reach(xi, stack, hint)
        if not ok[i]:
            continue
        q = stack_ik.optimum(xi, stack, cost, q)
        hint = q
        margin[i] = _joint_margin(q, stack)
        if extent:
            arc[i] = self_motion_extent(q, xi, stack)
    nan = np.full(P, np.nan)
    return SelfMotion(ok, nan, nan.copy(), nan.copy(), arc, ok.astype(int), margin, nan.copy())
