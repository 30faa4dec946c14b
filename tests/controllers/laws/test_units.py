"""Conversions of the paper's mm/degree settings to SI, checked by redoing the paper's
computation in its own units and comparing with the SI controllers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import support

from controllers.errors import ConfigError
from controllers.laws.costs import COSTS
from controllers.laws.redundancy import (
    GradientProjectionController,
    GradientProjectionSettings,
    PinvSettings,
    PseudoInverseController,
    null_vector,
)
from controllers.laws.units import (
    DEG,
    H_PAPER_TO_SI,
    MM,
    PAPER_GAINS,
    PAPER_GAINS_SI,
    PAPER_K,
    gains_from_paper,
    gains_to_paper,
    k_from_paper,
    k_to_paper,
    pose_from_paper,
    pose_to_paper,
)
from controllers.model.kinematics import forward, jacobian
from controllers.model.params import Params

SEED = 16_2021  # every random draw in this module derives from this
P = Params()


def draw_admissible(params: Params, n: int, seed: int = SEED) -> np.ndarray:
    """n seeded admissible configurations [m] (this module's seed)."""
    return support.draw_admissible(params, n, seed)


def test_paper_gains_in_si():
    """P = -diag(2, 2, 0.1) (mm, mm, deg) is P_SI = -diag(2, 2, 0.1 * 180/pi)."""
    assert gains_from_paper((2, 2, 0.1)) == (2.0, 2.0, 0.1 * 180 / math.pi)
    assert PAPER_GAINS == (2.0, 2.0, 0.1)
    assert gains_from_paper(PAPER_GAINS) == PAPER_GAINS_SI
    assert PAPER_GAINS_SI[2] == pytest.approx(5.7296, abs=1e-4)
    assert PseudoInverseController(P).gains == PAPER_GAINS_SI
    assert GradientProjectionController(P).gains == PAPER_GAINS_SI


def test_paper_k_in_si():
    """The paper's k = 1e6 (mm^2/s, h_a) is 1 m^2/s; for the spring energy the factor is 1e-3."""
    assert k_from_paper(PAPER_K, "joint_limits") == 1.0
    assert k_from_paper(1e6, "distance_to_limits") == 1.0
    assert k_from_paper(1.0, "spring_energy") == 1e-3
    assert GradientProjectionController(P).k == k_from_paper(PAPER_K, "joint_limits")


def test_conversions_round_trip():
    """gains and k converted to SI and back (and the reverse) give the inputs back."""
    rng = np.random.default_rng(SEED)
    for _ in range(200):
        g = tuple(rng.uniform(0.01, 100.0, size=3).tolist())
        for a, b in zip(gains_to_paper(gains_from_paper(g)), g, strict=True):
            assert a == pytest.approx(b, rel=4e-16)
        for a, b in zip(gains_from_paper(gains_to_paper(g)), g, strict=True):
            assert a == pytest.approx(b, rel=4e-16)
        k = float(10 ** rng.uniform(-3, 9))
        for name in H_PAPER_TO_SI:
            assert k_to_paper(k_from_paper(k, name), name) == pytest.approx(k, rel=4e-16)
            assert k_from_paper(k_to_paper(k, name), name) == pytest.approx(k, rel=4e-16)
        x = rng.normal(size=3)
        np.testing.assert_allclose(pose_to_paper(pose_from_paper(x)), x, rtol=4e-16)
    np.testing.assert_allclose(pose_from_paper([100.0, 500.0, 180.0]), [0.1, 0.5, math.pi])
    np.testing.assert_array_equal([MM, DEG], [1e-3, math.pi / 180])


def paper_jacobian(q_mm: np.ndarray) -> np.ndarray:
    """J in the paper's units: q in mm, positions in mm, phi in rad (rows [mm/mm], [rad/mm])."""
    return jacobian(q_mm * MM, P) * np.array([[1.0], [1.0], [MM]])


def test_gains_reproduce_the_paper_reading():
    """qdot_mm = J_mm^+ P (e_mm, e_mm, e_deg) equals 1e3 times the qdot of the controller
    built from settings in the paper's units."""
    rng = np.random.default_rng(SEED + 1)
    c = PseudoInverseController(P, PinvSettings(units="paper", P=PAPER_GAINS))
    for q in draw_admissible(P, 200):
        x = forward(q, P)
        x_ref = x + rng.normal(size=3) * np.array([5e-3, 5e-3, math.radians(3)])
        e_paper = pose_to_paper(x - x_ref)  # mm, mm, deg
        qd_mm = np.linalg.pinv(paper_jacobian(q / MM)) @ (-np.diag(PAPER_GAINS) @ e_paper)
        np.testing.assert_allclose(c.velocity(q, x, x_ref) / MM, qd_mm, rtol=1e-11, atol=0)


def h_a_paper(q_mm: np.ndarray) -> float:
    """Eq. 15 with lengths in mm (Table 1 strokes in mm), p1 = p2 = 1 [dimensionless]."""
    ab, ac = (500 + 200) / 2, (170 + 20) / 2
    rb1, rb2, rc1, rc2 = q_mm
    return 0.25 * sum(
        ((rb - ab) / (500 - ab)) ** 2 + ((rc - ac) / (170 - ac)) ** 2
        for rb, rc in ((rb1, rc1), (rb2, rc2))
    )


def energy_paper(q_mm: np.ndarray) -> float:
    """U1 + U2 in the paper's units: K = 0.25 N/mm, lengths in mm, energy in [N mm]."""
    K, L, l0b, l0c = 0.25, 200.0, 140.0, 100.0
    s = 0.5 * math.hypot(q_mm[0], q_mm[1])
    a = math.sqrt(L * L - q_mm[2] * q_mm[3])
    return 2 * K * (s - l0b) ** 2 + K * (a - l0c) ** 2


def fd(f, q: np.ndarray, step: float) -> np.ndarray:
    """Central differences of f at q with one step for every coordinate."""
    return np.array([(f(q + step * e) - f(q - step * e)) / (2 * step) for e in np.eye(4)])


@pytest.mark.parametrize(
    ("cost_name", "h_paper", "k_paper"),
    [("joint_limits", h_a_paper, 1e6), ("spring_energy", energy_paper, 0.7)],
)
def test_k_reproduces_the_paper_units(cost_name, h_paper, k_paper):
    """-k_paper (I - J^+ J) dh_paper/dq_mm [mm/s] is 1e3 times the null-space velocity of the
    controller built from k in the paper's units."""
    c = GradientProjectionController(P, GradientProjectionSettings(k=k_paper, cost=cost_name))
    assert c.k == k_from_paper(k_paper, cost_name)
    for q in draw_admissible(P, 200):
        q_mm = q / MM
        Jm = paper_jacobian(q_mm)
        n = null_vector(Jm)  # the paper's J has the same null space (a row scaled)
        g_paper = fd(h_paper, q_mm, 1e-4)  # gradient in the paper's units, independently
        qd_mm = -k_paper * n * (n @ g_paper)
        x = forward(q, P)
        # central differences in mm: truncation (1e-4 / 100)^2 ~ 1e-12 and round-off
        # eps |h| / 1e-4 ~ 1e-12 per entry, i.e. ~1e-9 of |grad h| in n . grad h
        err = np.abs(c.velocity(q, x, x) / MM - qd_mm)
        assert np.all(err <= 1e-9 * k_paper * np.linalg.norm(g_paper)), (err, qd_mm)


def test_every_cost_has_a_paper_unit_factor():
    """units knows how to convert k for exactly the registered costs."""
    assert set(H_PAPER_TO_SI) == set(COSTS)


def test_unknown_cost_name_lists_valid_names():
    """k_from_paper on an unknown cost raises ConfigError listing the valid names."""
    with pytest.raises(ConfigError) as err:
        k_from_paper(1e6, "h_b")
    assert all(name in str(err.value) for name in COSTS)


@pytest.mark.parametrize("bad", [(-2, -2, -0.1), (2, 2), (2, 0, 0.1), (2, 2, math.inf), "abc"])
def test_bad_gains_are_rejected(bad):
    """Gains must be the 3 positive magnitudes of -diag(P); the message says so."""
    with pytest.raises(ConfigError, match=r"-diag\(2, 2, 0\.1\)"):
        gains_from_paper(bad)


@pytest.mark.parametrize("bad", [-1.0, math.nan, "1e6", True])
def test_bad_k_is_rejected(bad):
    """k must be a finite number >= 0."""
    with pytest.raises(ConfigError, match="k_paper"):
        k_from_paper(bad, "joint_limits")
