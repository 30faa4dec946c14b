"""Self-motion optimum: the admissible q reaching a pose with the smallest secondary cost.

Checked as a constrained minimum (stationary along the manifold, lower than its re-projected
neighbours), against scipy's SLSQP with the same constraints, at active limits, and against
the gradient projection flow of Eq. 14, which must settle on the same configuration.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import support
from scipy.optimize import minimize
from support import ALT_A

from controllers.errors import InadmissibleError
from controllers.laws.costs import DistanceToLimitsCost, JointLimitCost, SpringEnergyCost
from controllers.laws.ik import project_to_pose, self_motion_optimum
from controllers.laws.redundancy import GradientProjectionController, null_vector
from controllers.model import kinematics
from controllers.model.kinematics import forward, jacobian
from controllers.model.params import Params

SEED = 17_2021  # every random draw in this module derives from this
P = Params()
ALT = ALT_A
O_RCM = (0.0, 0.500)  # [m], Table 1's O_p


def draw_admissible(params: Params, n: int, seed: int = SEED) -> np.ndarray:
    """n seeded admissible configurations [m] (this module's seed)."""
    return support.draw_admissible(params, n, seed)


def rcm_pose(R0: float, phi_deg: float, convention: str = "paper") -> np.ndarray:
    """Pose on the RCM arc (tensegrity_sim.config.path): O_m = O_RCM - R0 (+-sin phi, cos phi)."""
    phi = math.radians(phi_deg)
    sx = math.sin(phi) if convention == "paper" else -math.sin(phi)
    return np.array([O_RCM[0] - R0 * sx, O_RCM[1] - R0 * math.cos(phi), phi])


PATH_POSES = [rcm_pose(R0, d) for R0 in (0.235, 0.200) for d in (-35, -20, 0, 20, 35)]


def random_poses(params: Params, n: int) -> list[np.ndarray]:
    """Poses of random admissible configurations (reachable by construction)."""
    return list(forward(draw_admissible(params, n, SEED + 1), params))


def projected_slope(q: np.ndarray, params: Params, cost) -> tuple[float, np.ndarray]:
    """n . grad h at q and the null vector n."""
    n = null_vector(jacobian(q, params))
    return float(n @ cost.gradient(q)), n


def assert_on_manifold(q: np.ndarray, x_target: np.ndarray, params: Params) -> None:
    """forward(q) = x* to 1e-12 and q admissible."""
    assert np.max(np.abs(forward(q, params) - x_target)) < 1e-12
    assert kinematics.is_admissible(q, params), kinematics.admissibility(q, params)


INTERIOR_CASES = [(x, JointLimitCost(P)) for x in PATH_POSES] + [
    (x, DistanceToLimitsCost(P)) for x in PATH_POSES
]


@pytest.mark.parametrize(("x_target", "cost"), INTERIOR_CASES)
def test_optimum_is_on_the_manifold_and_stationary(x_target, cost):
    """On the paper's path: forward(q) = x*, q admissible and n . grad h = 0 (interior)."""
    q = self_motion_optimum(x_target, P, cost)
    assert_on_manifold(q, x_target, P)
    s, _ = projected_slope(q, P, cost)
    assert abs(s) <= 1e-9 * np.linalg.norm(cost.gradient(q))
    assert not kinematics.admissibility(q, P, tol=-1e-6)  # >= 1 um from every limit


@pytest.mark.parametrize("params", [P, ALT], ids=["table1", "alt"])
def test_random_reachable_poses(params):
    """For 30 poses of random admissible q: an admissible stationary optimum no worse than q."""
    cost = JointLimitCost(params)
    for x_target, q_seed in zip(
        random_poses(params, 30), draw_admissible(params, 30, SEED + 1), strict=True
    ):
        q = self_motion_optimum(x_target, params, cost)
        assert_on_manifold(q, x_target, params)
        assert cost.value(q) <= cost.value(q_seed) + 1e-15
        s, _ = projected_slope(q, params, cost)
        on_limit = bool(kinematics.admissibility(q, params, tol=-1e-9))
        assert on_limit or abs(s) <= 1e-9 * np.linalg.norm(cost.gradient(q))


def near_corner_configurations(params: Params, n: int) -> np.ndarray:
    """n admissible q with 1 to 3 actuators within 0.1 um of a limit (tiny admissible arcs)."""
    rng = np.random.default_rng(SEED + 4)
    lo, hi = np.asarray(params.q_min), np.asarray(params.q_max)
    q = lo + (hi - lo) * rng.random((20 * n, 4))
    for row in q:
        for j in rng.choice(4, size=rng.integers(1, 4), replace=False):
            row[j] = lo[j] + 1e-7 if rng.random() < 0.5 else hi[j] - 1e-7
    q = q[kinematics.is_admissible(q, params)]
    assert len(q) >= n
    return q[:n]


@pytest.mark.parametrize("params", [P, ALT], ids=["table1", "alt"])
def test_poses_with_actuators_on_their_limits(params):
    """Poses of q with several actuators at a limit are solved (phase 1), never worse than q."""
    cost = JointLimitCost(params)
    for q_seed in near_corner_configurations(params, 100):
        x_target = forward(q_seed, params)
        q = self_motion_optimum(x_target, params, cost)
        assert_on_manifold(q, x_target, params)
        assert cost.value(q) <= cost.value(q_seed) + 1e-15


@pytest.mark.parametrize(("x_target", "cost"), INTERIOR_CASES[::2])
def test_optimum_beats_its_neighbours_on_the_manifold(x_target, cost):
    """h at points displaced along the manifold by 10 um .. 10 mm and re-projected is larger."""
    q = self_motion_optimum(x_target, P, cost)
    h = cost.value(q)
    _, n = projected_slope(q, P, cost)
    compared = 0
    for delta in (1e-5, 1e-4, 1e-3, 1e-2):
        for sign in (1.0, -1.0):
            qn = project_to_pose(q + sign * delta * n, x_target, P)
            assert qn is not None
            assert np.max(np.abs(forward(qn, P) - x_target)) < 1e-12
            if kinematics.is_admissible(qn, P):
                assert cost.value(qn) > h
                compared += 1
    assert compared >= 6


def scipy_optimum(x_target: np.ndarray, params: Params, cost) -> np.ndarray:
    """SLSQP: min h s.t. forward(q) = x*, joint bounds and spring ranges, from the box centre."""
    lo, hi = np.asarray(params.q_min), np.asarray(params.q_max)

    def springs(q):
        s = 0.5 * math.hypot(q[0], q[1])
        a = math.sqrt(params.L**2 - q[2] * q[3])
        return np.array(
            [
                s - params.l0b,
                params.l0b + params.delta_eb - s,
                a - params.l0c,
                params.l0c + params.delta_ec - a,
            ]
        )

    r = minimize(
        cost.value,
        0.5 * (lo + hi),
        jac=cost.gradient,
        method="SLSQP",
        bounds=list(zip(lo, hi, strict=True)),
        constraints=[
            {
                "type": "eq",
                "fun": lambda q: forward(q, params) - x_target,
                "jac": lambda q: jacobian(q, params),
            },
            {"type": "ineq", "fun": springs},
        ],
        options={"ftol": 1e-14, "maxiter": 500},
    )
    assert r.success, r.message
    return r.x


@pytest.mark.parametrize("cost_cls", [JointLimitCost, SpringEnergyCost])
@pytest.mark.parametrize("x_target", PATH_POSES)
def test_matches_scipy_constrained_minimum(x_target, cost_cls):
    """Same q as scipy's SLSQP with the equality constraint (to 1e-8 m), and h no larger."""
    cost = cost_cls(P)
    q = self_motion_optimum(x_target, P, cost)
    qs = scipy_optimum(x_target, P, cost)
    # SLSQP stops at ftol = 1e-14 on h, i.e. |dq| ~ sqrt(ftol / h'') ~ 1e-8 m at worst
    np.testing.assert_allclose(q, qs, rtol=0, atol=1e-8)
    assert cost.value(q) <= cost.value(qs) + 1e-12 * max(1.0, abs(cost.value(qs)))


@pytest.mark.parametrize("x_target", PATH_POSES)
def test_optimum_on_an_active_limit(x_target):
    """Spring energy wants short bars: the optimum sits on a limit, and descent leaves the set."""
    cost = SpringEnergyCost(P)
    q = self_motion_optimum(x_target, P, cost)
    assert_on_manifold(q, x_target, P)
    assert kinematics.admissibility(q, P, tol=-1e-9)  # within 1 nm of a limit
    s, n = projected_slope(q, P, cost)
    assert abs(s) > 1e-3 * np.linalg.norm(cost.gradient(q))  # not a stationary point
    downhill = project_to_pose(q - math.copysign(1e-6, s) * n, x_target, P)
    uphill = project_to_pose(q + math.copysign(1e-6, s) * n, x_target, P)
    assert not kinematics.is_admissible(downhill, P)
    assert kinematics.is_admissible(uphill, P) and cost.value(uphill) > cost.value(q)


@pytest.mark.parametrize("phi_deg", [-20.0, 20.0])
def test_normal_convention_needs_a_bar_at_its_limit(phi_deg):
    """'normal' tool axis, R0 235 mm, phi +-20 deg: the h_a optimum has a bar at 200 mm."""
    x_target = rcm_pose(0.235, phi_deg, convention="normal")
    q = self_motion_optimum(x_target, P, JointLimitCost(P))
    assert_on_manifold(q, x_target, P)
    assert min(q[0], q[1]) == pytest.approx(P.rho_b_min, abs=1e-9)


def test_gradient_projection_flow_settles_on_the_optimum():
    """Integrating Eq. 14 with x* fixed from another point of the manifold ends at the optimum."""
    x_target = PATH_POSES[1]
    cost = JointLimitCost(P)
    q_opt = self_motion_optimum(x_target, P, cost)
    _, n = projected_slope(q_opt, P, cost)
    q = project_to_pose(q_opt + 0.01 * n, x_target, P)  # 10 mm away along the manifold
    assert kinematics.is_admissible(q, P) and cost.value(q) > cost.value(q_opt)
    c = GradientProjectionController(P)  # k = 1 m^2/s on h_a, the paper's
    dt = 1e-3
    for _ in range(3000):  # 3 s, explicit Euler on the analytic model
        q = q + dt * c.velocity(q, forward(q, P), x_target)
    np.testing.assert_allclose(q, q_opt, rtol=0, atol=1e-9)


def test_seeds_fall_back_when_the_first_fails():
    """A seed outside the model's domain (cable cross cannot close) falls back to other seeds."""
    x_target = PATH_POSES[3]
    cost = JointLimitCost(P)
    q_ref = self_motion_optimum(x_target, P, cost)
    q_bad = self_motion_optimum(x_target, P, cost, q0=np.array([0.3, 0.3, 0.3, 0.3]))
    np.testing.assert_allclose(q_bad, q_ref, rtol=0, atol=1e-10)
    q_near = self_motion_optimum(x_target, P, cost, q0=q_ref + 1e-3)
    np.testing.assert_allclose(q_near, q_ref, rtol=0, atol=1e-10)


def test_out_of_reach_pose_raises_with_pose_and_limit():
    """An unreachable pose raises InadmissibleError naming x* in mm/deg and the limit violated."""
    with pytest.raises(InadmissibleError) as err:
        self_motion_optimum(np.array([0.0, 0.35, math.radians(80.0)]), P, JointLimitCost(P))
    msg = str(err.value)
    assert "(0.000 mm, 350.000 mm, 80.000 deg)" in msg
    assert "rho_c2" in msg and "joint limits" in msg
    with pytest.raises(InadmissibleError, match=r"2000\.000 mm.*rho_b1 .* outside joint limits"):
        self_motion_optimum(np.array([0.0, 2.0, 0.0]), P, JointLimitCost(P))


def test_bad_target_shape_raises():
    """x_target must be 3 finite numbers and q0 4 finite lengths."""
    with pytest.raises(ValueError, match="x_target"):
        self_motion_optimum(np.zeros(4), P, JointLimitCost(P))
    with pytest.raises(ValueError, match="x_target"):
        self_motion_optimum(np.array([0.0, math.nan, 0.0]), P, JointLimitCost(P))
    with pytest.raises(ValueError, match="q0"):
        self_motion_optimum(PATH_POSES[0], P, JointLimitCost(P), q0=np.zeros(3))


def test_project_to_pose_reaches_the_manifold():
    """The Newton projection from a nearby q lands on forward(q) = x* to 1e-12 and moves little."""
    rng = np.random.default_rng(SEED + 2)
    for q in draw_admissible(P, 100, SEED + 3):
        x_target = forward(q, P)
        start = q + rng.normal(size=4) * 2e-3
        qp = project_to_pose(start, x_target, P)
        assert np.max(np.abs(forward(qp, P) - x_target)) < 1e-12
        assert np.linalg.norm(qp - start) <= 2.0 * np.linalg.norm(q - start)
