"""The trapezoid weights shared by the global plan and the run metrics."""

from __future__ import annotations

import numpy as np

from controllers.model.quadrature import trapezoid_weights


def test_weights_give_the_trapezoid_rule_on_uneven_samples(rng):
    """sum w f is the sum of the intervals' trapezoids, and is exact for a linear f."""
    t = np.sort(rng.uniform(0.0, 3.0, 50))
    f = np.sin(t) + t**2
    w = trapezoid_weights(t)
    assert w.shape == t.shape
    np.testing.assert_allclose(w @ f, np.sum(np.diff(t) * (f[1:] + f[:-1]) / 2), rtol=1e-13)
    np.testing.assert_allclose(w @ (2.0 * t + 1.0), (t[-1] ** 2 + t[-1]) - (t[0] ** 2 + t[0]))
    np.testing.assert_allclose(w.sum(), t[-1] - t[0])


def test_fewer_than_two_samples_weigh_nothing():
    """No interval, no integral."""
    assert trapezoid_weights(np.array([1.5])).tolist() == [0.0]
    assert trapezoid_weights(np.array([])).shape == (0,)
