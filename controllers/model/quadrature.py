"""Quadrature on sampled time series: the trapezoid rule as weights.

The global plan's objective (``tensegrity_sim.preparation.global_plan``) and the run metrics'
time integrals (``tensegrity_sim.runs.metrics``) use the same weights. Numpy only.
"""

from __future__ import annotations

import numpy as np

__all__ = ["trapezoid_weights"]


def trapezoid_weights(t: np.ndarray) -> np.ndarray:
    """w_k with sum_k w_k f_k = the trapezoidal integral of f over the samples t.

    Args:
        t: Sample times [s], shape (n,), increasing.

    Returns:
        Weights [s], shape (n,) (zeros for fewer than two samples).
    """
    t = np.asarray(t, dtype=float)
    w = np.zeros(len(t))
    if len(t) > 1:
        d = np.diff(t)
        w[:-1] += 0.5 * d
        w[1:] += 0.5 * d
    return w
