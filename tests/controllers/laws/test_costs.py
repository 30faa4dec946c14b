"""Secondary objectives h(q): values against the paper's formulas, gradients against central
finite differences, fast (pure-float) paths against the numpy paths, and the registry.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import support
from support import ALT_A

from controllers.errors import ConfigError, TensegrityError
from controllers.laws.costs import (
    COSTS,
    Cost,
    DistanceToLimitsCost,
    JointLimitCost,
    SpringEnergyCost,
    make_cost,
)
from controllers.model import statics
from controllers.model.params import Params

SEED = 15_2021  # every random draw in this module derives from this
N_CONFIGS = 200

TABLE1 = Params()
# A second valid parameter set differing from Table 1 in every geometric and elastic value.
ALT = ALT_A
PARAMS = {"table1": TABLE1, "alt": ALT}


def draw_admissible(params: Params, n: int, seed: int = SEED) -> np.ndarray:
    """n seeded admissible configurations [m] (this module's seed)."""
    return support.draw_admissible(params, n, seed)


def fd_gradient(f, q: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Central finite differences of a scalar function at q with one step per coordinate."""
    g = np.empty(4)
    for i in range(4):
        e = np.zeros(4)
        e[i] = steps[i]
        g[i] = (f(q + e) - f(q - e)) / (2.0 * steps[i])
    return g


def all_costs(params: Params) -> list[Cost]:
    """One instance of every registered cost, plus h_a with unequal weights."""
    return [cls(params) for cls in COSTS.values()] + [JointLimitCost(params, p1=0.3, p2=2.5)]


# --- gradients ----------------------------------------------------------------------------------


def fd_steps(cost: Cost, q: np.ndarray) -> np.ndarray:
    """Per-coordinate steps [m]: 1e-6, or 1e-4 of the distance to the nearest point where h is
    not analytic (the limits, and where the barrier switches), so no difference straddles one."""
    p = cost.params
    lo, hi = np.asarray(p.q_min), np.asarray(p.q_max)
    kinks = [lo, hi]
    if isinstance(cost, DistanceToLimitsCost):
        m = cost.eps * (hi - lo)
        kinks += [lo + m, hi - m]
    dist = np.min([np.abs(q - k) for k in kinks], axis=0)
    return np.minimum(1e-6, 1e-4 * dist)


@pytest.mark.parametrize("pname", list(PARAMS))
def test_gradients_match_central_differences(pname):
    """Every cost's gradient equals central differences of its value at 200 admissible q."""
    p = PARAMS[pname]
    for cost in all_costs(p):
        for q in draw_admissible(p, N_CONFIGS):
            steps = fd_steps(cost, q)
            fd = fd_gradient(cost.value, q, steps)
            g = cost.gradient(q)
            # Error bound of a central difference: truncation (step/dist)^2 <= 1e-8 of the
            # largest entry, plus round-off 4 eps |h| / step per coordinate.
            atol = 1e-7 * np.max(np.abs(g)) + 4 * np.finfo(float).eps * abs(cost.value(q)) / steps
            assert np.all(np.abs(g - fd) <= atol), (cost.name, q, g, fd)


def test_barrier_continuation_is_smooth_and_repels():
    """Near and past a limit the barrier is its C2 quadratic continuation and still repels."""
    p = TABLE1
    cost = DistanceToLimitsCost(p)
    lo, hi = np.asarray(p.q_min), np.asarray(p.q_max)
    m = cost.eps * (hi[0] - lo[0])  # where 1/r switches to the quadratic
    centre = 0.5 * (lo + hi)

    def at(r: float) -> np.ndarray:
        q = centre.copy()
        q[0] = lo[0] + r
        return q

    # value, slope and curvature agree on both sides of r = m (to the FD resolution)
    for f in (cost.value, lambda q: cost.gradient(q)[0]):
        left, right = f(at(m * (1 - 1e-9))), f(at(m * (1 + 1e-9)))
        assert left == pytest.approx(right, rel=1e-8)
    h = 1e-3 * m
    curv = [
        (cost.gradient(at(r + h))[0] - cost.gradient(at(r - h))[0]) / (2 * h)
        for r in (m - 2 * h, m + 2 * h)
    ]
    assert curv[0] == pytest.approx(curv[1], rel=1e-2)
    # on and past the limit: finite, and descent (-grad) pushes the actuator back inside
    for r in (0.5 * m, 0.0, -1e-3):
        assert math.isfinite(cost.value(at(r)))
        assert cost.gradient(at(r))[0] < 0
    values = [cost.value(at(r)) for r in (2 * m, m, 0.5 * m, 0.0, -m)]
    assert values == sorted(values)
    # the continuation's value: d/16 (1/m - (r - m)/m^2 + (r - m)^2/m^3 + 1/(hi - q)) + 3/4
    r = float(at(0.25 * m)[0] - lo[0])  # the distance as the cost sees it
    d = hi[0] - lo[0]
    expected = d / 16 * (1 / m - (r - m) / m**2 + (r - m) ** 2 / m**3 + 1 / (d - r)) + 3 / 4
    assert cost.value(at(r)) == pytest.approx(expected, rel=1e-14)


@pytest.mark.parametrize("pname", list(PARAMS))
def test_fast_path_matches_numpy(pname):
    """gradient_list (pure floats) equals gradient (numpy) to round-off for every cost."""
    p = PARAMS[pname]
    for cost in all_costs(p):
        for q in draw_admissible(p, N_CONFIGS):
            fast = cost.gradient_list(q.tolist())
            assert isinstance(fast, list) and all(type(v) is float for v in fast)
            np.testing.assert_allclose(fast, cost.gradient(q), rtol=1e-14, atol=0)


def test_batches_match_single_configurations():
    """value and gradient on an (n, 4) batch equal the per-configuration results."""
    q = draw_admissible(TABLE1, 50)
    for cost in all_costs(TABLE1):
        hv = cost.value(q)
        gv = cost.gradient(q)
        assert hv.shape == (50,) and gv.shape == (50, 4)
        for i in range(50):
            h = cost.value(q[i])
            assert isinstance(h, float)
            assert hv[i] == pytest.approx(h, rel=1e-15)
            np.testing.assert_allclose(gv[i], cost.gradient(q[i]), rtol=1e-15, atol=0)


# --- values -------------------------------------------------------------------------------------


def eq15(q, p: Params, p1: float, p2: float) -> float:
    """Eq. 15 transcribed: h_a = 1/4 sum_i p1 ((rho_bi - a_b)/(max_b - a_b))^2 + p2 (...)^2."""
    ab = (p.rho_b_max + p.rho_b_min) / 2
    ac = (p.rho_c_max + p.rho_c_min) / 2
    rb1, rb2, rc1, rc2 = q
    return 0.25 * sum(
        p1 * ((rb - ab) / (p.rho_b_max - ab)) ** 2 + p2 * ((rc - ac) / (p.rho_c_max - ac)) ** 2
        for rb, rc in ((rb1, rc1), (rb2, rc2))
    )


@pytest.mark.parametrize("pname", list(PARAMS))
def test_joint_limit_cost_is_eq15(pname):
    """JointLimitCost equals Eq. 15 transcribed from the paper, for two weightings."""
    p = PARAMS[pname]
    for p1, p2 in ((1.0, 1.0), (0.3, 2.5)):
        cost = JointLimitCost(p, p1=p1, p2=p2)
        for q in draw_admissible(p, N_CONFIGS):
            assert cost.value(q) == pytest.approx(eq15(q, p, p1, p2), rel=1e-13)


def test_joint_limit_cost_landmarks():
    """h_a is 0 at the centre of the box and (p1 + p2)/2 at either corner; grad 0 at centre."""
    p = TABLE1
    cost = JointLimitCost(p, p1=0.7, p2=1.9)
    centre = 0.5 * (np.asarray(p.q_min) + np.asarray(p.q_max))
    assert cost.value(centre) == 0.0
    assert np.all(cost.gradient(centre) == 0.0)
    for corner in (p.q_min, p.q_max):
        assert cost.value(np.asarray(corner)) == pytest.approx((0.7 + 1.9) / 2, rel=1e-14)
    assert (cost.name, cost.unit) == ("joint_limits", "1")


def test_spring_energy_cost_is_statics():
    """SpringEnergyCost is U1 + U2 of statics (value [J] and gradient [N])."""
    p = TABLE1
    cost = SpringEnergyCost(p)
    q = draw_admissible(p, N_CONFIGS)
    np.testing.assert_array_equal(cost.value(q), statics.potential_energy(q, p))
    np.testing.assert_array_equal(cost.gradient(q), statics.potential_energy_gradient(q, p))
    # independent value: four bar-cross springs at s and two cable-cross springs at a
    s = 0.5 * np.hypot(q[:, 0], q[:, 1])
    a = np.sqrt(p.L**2 - q[:, 2] * q[:, 3])
    u = 0.5 * p.K * (4 * (s - p.l0b) ** 2 + 2 * (a - p.l0c) ** 2)
    np.testing.assert_allclose(cost.value(q), u, rtol=1e-13)
    assert (cost.name, cost.unit, cost.gradient_unit) == ("spring_energy", "J", "N")


def test_distance_to_limits_landmarks():
    """The barrier is 1 at the centre, grows towards a limit and stays finite past it."""
    p = TABLE1
    cost = DistanceToLimitsCost(p)
    lo, hi = np.asarray(p.q_min), np.asarray(p.q_max)
    centre = 0.5 * (lo + hi)
    assert cost.value(centre) == pytest.approx(1.0, rel=1e-15)
    np.testing.assert_allclose(cost.gradient(centre), 0.0, atol=1e-12)
    e0 = np.array([1.0, 0, 0, 0])
    values = [cost.value(centre - f * (centre[0] - lo[0]) * e0) for f in (0.0, 0.5, 0.9, 0.99)]
    assert values == sorted(values) and values[-1] > 10 * values[0] / 4
    near = centre.copy()
    near[0] = lo[0] + 0.01
    assert cost.gradient(near)[0] < 0  # descent (-grad) pushes away from the lower limit


def test_costs_are_frozen_values():
    """Cost objects are immutable and satisfy the Cost protocol."""
    for cost in all_costs(TABLE1):
        assert isinstance(cost, Cost)
        with pytest.raises(dataclasses.FrozenInstanceError):
            cost.params = ALT  # type: ignore[misc]


# --- registry -----------------------------------------------------------------------------------


def test_make_cost_builds_registered_costs():
    """make_cost returns the registered class with the given settings."""
    assert set(COSTS) >= {"joint_limits", "spring_energy"}
    c = make_cost("joint_limits", TABLE1, p1=2.0, p2=0.5)
    assert c == JointLimitCost(TABLE1, p1=2.0, p2=0.5)
    assert make_cost("spring_energy", TABLE1) == SpringEnergyCost(TABLE1)
    for name, cls in COSTS.items():
        assert cls.name == name


def test_make_cost_unknown_name_lists_valid_names():
    """An unknown cost name raises ConfigError listing every valid name."""
    with pytest.raises(ConfigError) as err:
        make_cost("manipulability", TABLE1)
    msg = str(err.value)
    assert "manipulability" in msg
    assert all(name in msg for name in COSTS)
    assert isinstance(err.value, TensegrityError)


def test_make_cost_unknown_setting_lists_valid_settings():
    """An unknown setting raises ConfigError naming it and listing p1, p2."""
    with pytest.raises(ConfigError, match=r"'p3'.*valid settings: p1, p2"):
        make_cost("joint_limits", TABLE1, p3=1.0)
    with pytest.raises(ConfigError, match=r"'p1'.*\(none\)"):
        make_cost("spring_energy", TABLE1, p1=1.0)


@pytest.mark.parametrize("bad", [-1.0, math.nan, math.inf, "1", True])
def test_bad_weights_are_rejected(bad):
    """Negative, non-finite or non-numeric weights raise ConfigError."""
    with pytest.raises(ConfigError, match="p1"):
        JointLimitCost(TABLE1, p1=bad)
