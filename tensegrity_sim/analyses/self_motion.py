"""The self-motion range left at given poses: the admissible part of the 1-D manifold.

At each pose the closed-form self-motion manifold (``kinematics.inverse``) is sampled on a grid
of the cable-cross spring length a (``controllers.model.manifold.manifold_grid``) and reduced to
its admissible range of a, its arc length in q-space and the best distance to the actuator
limits (``manifold_stats``); ``reachable`` keeps only whether some point is admissible.
``tensegrity_sim.analyses.workspace`` maps them about the RCM and along a path. Numpy only.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controllers.model.manifold import manifold_grid
from controllers.model.params import Params
from tensegrity_sim.config.reachability import a_grid, joint_margin

__all__ = ["SelfMotion", "manifold_stats", "reachable"]

_REFINE_PASSES = 2  # local refinement of the best margin (resolution da / 100)
_REFINE_POINTS = 21


class SelfMotion(NamedTuple):
    """The admissible part of the self-motion manifold at each of P poses (all shape (P,)).

    The manifold is sampled at n_a values of a (the cable-cross spring length) in
    [l0c, l0c + delta_ec]; lengths are resolved to one grid step (delta_ec / (n_a - 1)).

    Attributes:
        reachable: Some grid point is admissible (``kinematics.is_admissible``).
        a_min: Smallest admissible a [m] (NaN if unreachable).
        a_max: Largest admissible a [m] (NaN if unreachable).
        a_length: Total length of the admissible a-intervals [m] (0 for a single point).
        arc_length: Arc length of the admissible part in q-space, sum |q(a_j+1) - q(a_j)|
            over consecutive admissible grid points [m].
        components: Number of disjoint admissible intervals.
        best_margin: Largest distance to the actuator limits on the admissible part,
            max_a joint_margin(q(x, a)) [m] (NaN if unreachable), refined around the best
            grid point to 1/100 of a grid step.
        a_best: The a where best_margin is attained [m] (NaN if unreachable).
    """

    reachable: np.ndarray
    a_min: np.ndarray
    a_max: np.ndarray
    a_length: np.ndarray
    arc_length: np.ndarray
    components: np.ndarray
    best_margin: np.ndarray
    a_best: np.ndarray


def manifold_stats(x: np.ndarray, params: Params, n_a: int = 401) -> SelfMotion:
    """Self-motion range left at each pose: admissible a-range, q-space arc, best margin.

    For each pose x_p, q_pj = kinematics.inverse(x_p, a_j) on the grid a_j (vectorised over j),
    admissible_pj = kinematics.is_admissible(q_pj) (joint limits, springs in [l0, l0 + delta],
    taut cables), then reductions over j (see ``SelfMotion``).

    Args:
        x: Poses [x, y, phi] ([m], [m], [rad]), shape (P, 3) or (3,).
        params: Robot parameters.
        n_a: Grid points over a (401: 0.25 mm steps for Table 1).

    Returns:
        ``SelfMotion`` with arrays of shape (P,).
    """
    X = np.atleast_2d(np.asarray(x, dtype=float))
    a = a_grid(params, n_a)
    P = len(X)
    Q, ok = manifold_grid(X, a, params)
    seg = ok[:, 1:] & ok[:, :-1]
    dq = np.linalg.norm(np.diff(np.nan_to_num(Q), axis=1), axis=-1)
    arc = np.sum(np.where(seg, dq, 0.0), axis=1)
    a_len = seg.sum(axis=1) * (a[1] - a[0])
    comps = np.sum(ok[:, 1:] & ~ok[:, :-1], axis=1) + ok[:, 0]
    reach_ = ok.any(axis=1)
    first = np.argmax(ok, axis=1)
    last = n_a - 1 - np.argmax(ok[:, ::-1], axis=1)
    nan = np.full(P, np.nan)
    m = np.where(ok, joint_margin(Q, params), -np.inf)
    j_best = np.argmax(m, axis=1)
    best, a_best = m[np.arange(P), j_best], a[j_best]
    # The margin peaks where two joints' distances to their limits cross (a kink), so the
    # grid misses up to |dq/da| da / 2 (0.75 mm for Table 1 at n_a = 401): refine twice
    # on 21 points between the best grid point's neighbours.
    lo_a, hi_a = a[np.maximum(j_best - 1, 0)], a[np.minimum(j_best + 1, n_a - 1)]
    idx = np.flatnonzero(reach_)
    for _ in range(_REFINE_PASSES if len(idx) else 0):
        A = np.linspace(lo_a[idx], hi_a[idx], _REFINE_POINTS, axis=1)  # (r, 21)
        Qr, okr = manifold_grid(X[idx], A, params)
        mr = np.where(okr, joint_margin(Qr, params), -np.inf)
        kb = np.argmax(mr, axis=1)
        better = mr[np.arange(len(idx)), kb] > best[idx]
        best[idx[better]] = mr[np.arange(len(idx)), kb][better]
        a_best[idx[better]] = A[np.arange(len(idx)), kb][better]
        lo_a[idx] = A[np.arange(len(idx)), np.maximum(kb - 1, 0)]
        hi_a[idx] = A[np.arange(len(idx)), np.minimum(kb + 1, _REFINE_POINTS - 1)]
    return SelfMotion(
        reachable=reach_,
        a_min=np.where(reach_, a[first], nan),
        a_max=np.where(reach_, a[last], nan),
        a_length=a_len,
        arc_length=arc,
        components=comps.astype(int),
        best_margin=np.where(reach_, best, nan),
        a_best=np.where(reach_, a_best, nan),
    )


def reachable(x: np.ndarray, params: Params, n_a: int) -> np.ndarray:
    """Whether each pose of x (shape (P, 3)) is reachable: the first field of manifold_stats."""
    _, ok = manifold_grid(x, a_grid(params, n_a), params)
    return ok.any(axis=1)
