"""The self-motion manifold sampled: every q reaching given poses on a grid of a, admissible or not.

Every configuration reaching a pose x is q = inverse(x, a) for one cable-cross spring length a
(``kinematics.inverse``); the workspace analyses and the global plan evaluate it on grids of a,
pose by pose, and keep the admissible points. Numpy only.
"""

from __future__ import annotations

import numpy as np

from controllers.model import kinematics
from controllers.model.params import Params

__all__ = ["manifold_grid"]


def manifold_grid(x: np.ndarray, a: np.ndarray, params: Params) -> tuple[np.ndarray, np.ndarray]:
    """q_pj = inverse(x_p, a_pj) at every pose and candidate a, and whether each is admissible.

    Args:
        x: Poses [x, y, phi] ([m], [m], [rad]), shape (P, 3) or (3,).
        a: Cable-cross spring lengths [m]: shape (m,), the same for every pose, or (P, m).
        params: Robot parameters.

    Returns:
        (Q [m], shape (P, m, 4), NaN where no cross closes; admissible, bool, shape (P, m):
        joint limits, spring ranges, taut cables, ``kinematics.is_admissible``).
    """
    X = np.atleast_2d(np.asarray(x, dtype=float))
    a = np.asarray(a, dtype=float)
    A = np.broadcast_to(a, (len(X), a.shape[-1]))
    if len(X):
        Q = np.stack([kinematics.inverse(xp, ap, params) for xp, ap in zip(X, A, strict=True)])
    else:
        Q = np.zeros((0, a.shape[-1], 4))
    ok = kinematics.is_admissible(np.nan_to_num(Q.reshape(-1, 4), nan=-1.0), params)
    return Q, np.asarray(ok).reshape(A.shape)
