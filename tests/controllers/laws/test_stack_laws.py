"""Eqs. 13-14, the costs and the inverse kinematics for stacks of crosses."""

from __future__ import annotations

import numpy as np
import pytest
from support import si_settings, stacks

from controllers.errors import ConfigError, InadmissibleError
from controllers.laws import ik, registry, stack_ik
from controllers.laws.redundancy import StackGradientProjectionController
from controllers.model import stack_kinematics as sk
from controllers.model import stack_statics as ss
from controllers.model.params import Params
from controllers.model.stack import Stack

STACKS = {k: v for k, v in stacks().items() if sk.task_problem(v) is None}
COSTS = ("joint_limits", "spring_energy", "distance_to_limits")


@pytest.fixture(params=list(STACKS), ids=list(STACKS))
def stack(request: pytest.FixtureRequest) -> Stack:
    """Every test stack that spans the task."""
    return STACKS[request.param]


def _state(stack: Stack, seed: int = 0):
    rng = np.random.default_rng(seed)
    q = ss.sample_admissible(stack, 1, rng, margin=2e-3)[0]
    x = sk.forward(q, stack)
    return q, x, x + rng.normal(0.0, [1e-3, 1e-3, 1e-2])


def test_eq13_tracks_the_task_exactly(stack):
    """Eq. 13 on a stack: J qdot = P (x* - x) to round-off (the general pseudo-inverse)."""
    c = registry.make_controller("pinv", stack, si_settings("pinv"))
    q, x, xr = _state(stack)
    qd = np.array(c.velocity_list(q.tolist(), x.tolist(), xr.tolist()))
    gains = np.asarray(c.gains)
    assert np.abs(sk.jacobian(q, stack) @ qd - gains * (xr - x)).max() < 1e-12
    # the least-norm solution: numpy's pseudo-inverse gives the same qdot
    assert np.abs(qd - np.linalg.pinv(sk.jacobian(q, stack)) @ (gains * (xr - x))).max() < 1e-10


@pytest.mark.parametrize("cost", COSTS)
def test_eq14_moves_in_the_null_space_and_descends_h(stack, cost):
    """Eq. 14's secondary term leaves J qdot unchanged and does not increase h."""
    law = si_settings("gradient_projection", cost=cost)
    c = registry.make_controller("gradient_projection", stack, law)
    assert isinstance(c, StackGradientProjectionController)
    q, x, _ = _state(stack, 1)
    qd = np.array(c.velocity_list(q.tolist(), x.tolist(), x.tolist()))  # no task error
    assert np.abs(sk.jacobian(q, stack) @ qd).max() < 1e-9 * max(1.0, np.abs(qd).max())
    assert c.cost.gradient(q) @ qd <= 1e-12


def test_the_general_law_equals_the_papers_on_its_robot(params, sample_q):
    """For the paper's robot as a stack the general Eq. 14 equals the closed-form one."""
    law = si_settings("gradient_projection")
    paper = registry.make_controller("gradient_projection", params, law)
    general = registry.make_controller("gradient_projection", Stack.from_params(params), law)
    for q in sample_q(params, 20):
        x = sk.forward(q, Stack.from_params(params))
        xr = x + np.array([1e-3, -2e-3, 0.01])
        a = paper.velocity_list(q.tolist(), x.tolist(), xr.tolist())
        b = general.velocity_list(q.tolist(), x.tolist(), xr.tolist())
        assert np.abs(np.subtract(a, b)).max() <= 1e-9 * max(1.0, np.abs(a).max())


@pytest.mark.parametrize("cost", COSTS)
def test_costs_gradients_match_central_differences(stack, cost):
    """Every cost's gradient (and its list path) on a stack matches central differences."""
    h = registry.make_cost(cost, stack)
    q = _state(stack, 2)[0]
    fd = np.array([(h.value(q + e) - h.value(q - e)) / 2e-7 for e in 1e-7 * np.eye(len(q))])
    g = np.asarray(h.gradient(q))
    assert np.linalg.norm(g - fd) <= 1e-6 * max(1.0, np.linalg.norm(g))
    assert np.abs(np.asarray(h.gradient_list(q.tolist())) - g).max() <= 1e-12 * max(
        1.0, np.abs(g).max()
    )


def test_h_a_per_stage_weights_bars_and_cables():
    """h_a on a stack: 1/(2N) sum of p (normalised distance)^2, p1 for bars, p2 for cables;
    0 at the box centre, p/(2N) per actuator at its limit."""
    st = STACKS["cables_bars"]
    h = registry.make_cost("joint_limits", st, p1=3.0, p2=1.0)
    centre = 0.5 * (np.asarray(st.q_min) + np.asarray(st.q_max))
    assert h.value(centre) == 0.0
    q = centre.copy()
    q[2] = st.q_max[2]  # a bar actuator (stage 2) at its upper limit
    assert h.value(q) == pytest.approx(3.0 / 4)
    q = centre.copy()
    q[0] = st.q_max[0]  # a cable (stage 1)
    assert h.value(q) == pytest.approx(1.0 / 4)


def test_ik_optimum_of_the_papers_robot_equals_the_closed_form(params):
    """The general inverse kinematics finds the paper's h_a optimum (1-D manifold) to 1e-9 m."""
    from tensegrity_sim.config.path import pose_from_rcm

    cost_p = registry.make_cost("joint_limits", params)
    st = Stack.from_params(params)
    cost_s = registry.make_cost("joint_limits", st)
    for R0, phi in ((0.235, 0.0), (0.235, -0.6), (0.2, 0.6)):
        x = pose_from_rcm(R0, phi, (0.0, 0.5), "paper")
        qa, qb = ik.self_motion_optimum(x, params, cost_p), stack_ik.optimum(x, st, cost_s)
        assert np.abs(qa - qb).max() < 1e-9
        assert cost_s.value(qb) <= cost_p.value(qa) + 1e-12


def test_ik_reaches_admissibly_and_refuses_the_unreachable(stack):
    """reach: an admissible q on the manifold; optimum: admissible, on the pose, h no worse
    than reach's; a pose far beyond the stack is refused with the violated limits."""
    _, x, _ = _state(stack, 3)
    ok, q = stack_ik.reach(x, stack)
    assert ok and ss.is_admissible(q, stack)
    assert np.abs(sk.forward(q, stack) - x).max() < 1e-11
    h = registry.make_cost("joint_limits", stack)
    qo = ik.self_motion_optimum(x, stack, h)
    assert ss.is_admissible(qo, stack) and np.abs(sk.forward(qo, stack) - x).max() < 1e-11
    assert h.value(qo) <= h.value(q) + 1e-12
    with pytest.raises(InadmissibleError, match="no admissible configuration"):
        stack_ik.optimum(np.array([0.0, 5.0, 0.0]), stack, h)


def test_laws_of_the_one_dimensional_null_space_refuse_stacks():
    """sns, global_plan and shape_lag name the laws a stack can run (gravity_aware, a
    plug-in, is one of them once registered)."""
    st = STACKS["tapered3"]
    laws = set(registry.stack_laws()) - {"gravity_aware"}
    assert laws == {"gradient_projection", "pinv", "tension_qp"}
    for law in ("sns", "global_plan", "shape_lag"):
        with pytest.raises(ConfigError, match="'gradient_projection', 'pinv'"):
            registry.make_controller(law, st)
    assert registry.make_controller("pinv", Params()).name == "pinv"


def test_ik_optimum_survives_a_singular_reduced_hessian():
    """A pose where h_d's reduced Hessian is singular (found by the design study's workspace
    map) still gives an admissible optimum on the pose, not a LinAlgError."""
    from pathlib import Path

    from controllers.model.robotfile import load_robot

    root = Path(__file__).resolve().parents[3]
    st = load_robot(root / "scenarios" / "robots" / "bars_cables_cables.toml")
    x = np.array([0.14554844419260582, 0.3778703541595575, -0.8726646259971648])
    q = stack_ik.optimum(x, st, registry.make_cost("distance_to_limits", st))
    assert ss.is_admissible(q, st) and np.abs(sk.forward(q, st) - x).max() < 1e-11
