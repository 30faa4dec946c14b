"""The self-motion manifold on grids of a (controllers.model.manifold)."""

from __future__ import annotations

import numpy as np

from controllers.model import kinematics
from controllers.model.manifold import manifold_grid


def test_every_admissible_grid_point_reaches_its_pose(any_params, sample_q):
    """forward(q_pj) = x_p on the admissible points; they are exactly the admissible ones."""
    p = any_params
    X = kinematics.forward(sample_q(p, 5), p)
    a = np.linspace(p.l0c, p.l0c + p.delta_ec, 41)
    Q, ok = manifold_grid(X, a, p)
    assert Q.shape == (5, 41, 4) and ok.shape == (5, 41)
    assert ok.any(axis=1).all()  # each pose came from an admissible q
    for i, x in enumerate(X):
        np.testing.assert_allclose(kinematics.forward(Q[i][ok[i]], p), np.tile(x, (ok[i].sum(), 1)),
                                   atol=1e-12)  # fmt: skip
        for q, good in zip(Q[i], ok[i], strict=True):
            assert good == (np.isfinite(q).all() and kinematics.is_admissible(q, p))


def test_candidates_per_pose_equal_shared_ones(params, sample_q):
    """a of shape (P, m) gives, row by row, what the shared grid gives; no pose, no points."""
    X = kinematics.forward(sample_q(params, 3), params)
    a = np.linspace(params.l0c, params.l0c + params.delta_ec, 11)
    Q, ok = manifold_grid(X, a, params)
    Qp, okp = manifold_grid(X, np.tile(a, (3, 1)), params)
    np.testing.assert_array_equal(Q, Qp)
    np.testing.assert_array_equal(ok, okp)
    Q0, ok0 = manifold_grid(np.zeros((0, 3)), a, params)
    assert Q0.shape == (0, 11, 4) and ok0.shape == (0, 11)
