"""The general model of a stack of crosses: forward kinematics, Jacobian, nodes, statics."""

from __future__ import annotations

import numpy as np
import pytest
from support import SEED, draw_admissible, independent_stack_pose, stacks

from controllers.errors import InadmissibleError
from controllers.model import kinematics, statics
from controllers.model import stack_kinematics as sk
from controllers.model import stack_statics as ss
from controllers.model.stack import Stack

STACKS = stacks()


@pytest.fixture(params=list(STACKS), ids=list(STACKS))
def stack(request: pytest.FixtureRequest) -> Stack:
    """Every test stack type in turn (N = 1 to 6, bars and cables in both orders)."""
    return STACKS[request.param]


def _draw(stack: Stack, n: int, seed: int = SEED) -> np.ndarray:
    return ss.sample_admissible(stack, n, np.random.default_rng(seed))


def _fd_jacobian(q: np.ndarray, stack: Stack, h: float = 1e-7) -> np.ndarray:
    J = np.empty((3, len(q)))
    for i in range(len(q)):
        e = np.zeros(len(q))
        e[i] = h
        J[:, i] = (sk.forward(q + e, stack) - sk.forward(q - e, stack)) / (2 * h)
    return J


def test_forward_matches_an_independent_construction(stack):
    """forward() equals a circle-intersection construction of every cross to 1e-12 m/rad."""
    for q in _draw(stack, 50):
        assert np.abs(sk.forward(q, stack) - independent_stack_pose(q, stack)).max() < 1e-12


def test_jacobian_matches_central_differences(stack):
    """The chain-rule Jacobian matches central differences norm-wise to 1e-7 (seeded)."""
    for q in _draw(stack, 40):
        J, Jfd = sk.jacobian(q, stack), _fd_jacobian(q, stack)
        assert np.linalg.norm(J - Jfd) / np.linalg.norm(J) < 1e-7


def test_jacobian_has_the_exact_zeros_of_bar_crosses(stack):
    """Bar crosses never turn the platform: their phi entries are exactly 0."""
    J = sk.jacobian(_draw(stack, 5), stack)
    assert np.all(J[:, 2, list(stack.bar_actuators)] == 0.0)
    if stack.cable_actuators:
        assert np.all(J[:, 2, list(stack.cable_actuators)] != 0.0)


def test_batch_equals_rows(stack):
    """The batch path (numpy) gives the rows' values (Python floats) to round-off."""
    qs = _draw(stack, 30)
    F, J = sk.forward(qs, stack), sk.jacobian(qs, stack)
    for i, q in enumerate(qs):
        assert np.abs(F[i] - sk.forward(q, stack)).max() < 1e-14
        assert np.abs(J[i] - sk.jacobian(q, stack)).max() < 1e-12


def test_paper_robot_equals_the_closed_form(any_params, sample_q):
    """For the paper's robot the general model equals Eqs. 5-12 (erratum E3): pose to 1e-10
    m/rad, J to 1e-8 norm-wise (measured: equal to the last bit)."""
    st = Stack.from_params(any_params)
    qs = sample_q(any_params, 300)
    assert np.abs(sk.forward(qs, st) - kinematics.forward(qs, any_params)).max() <= 1e-10
    Jg, Jc = sk.jacobian(qs, st), kinematics.jacobian(qs, any_params)
    assert (np.linalg.norm(Jg - Jc, axis=(1, 2)) / np.linalg.norm(Jc, axis=(1, 2))).max() <= 1e-8
    for q in qs[:20]:
        assert np.abs(sk.forward(q, st) - kinematics.forward(q, any_params)).max() <= 1e-10


def test_nodes_close_every_member(stack):
    """Each cross's nodes have its bars', cables' and springs' lengths, its top centre and
    rail angle chain to the next, and the last top is forward()'s pose."""
    for q in _draw(stack, 10):
        nodes = sk.nodes(q, stack)
        for k, (st, n) in enumerate(zip(stack.stages, nodes, strict=True)):
            r1, r2 = q[2 * k], q[2 * k + 1]
            bar = st.L if st.is_cables else None
            d = np.linalg.norm
            assert d(n.B_bot - n.A_bot) == pytest.approx(n.side, abs=1e-12)
            assert d(n.B_top - n.A_top) == pytest.approx(n.side, abs=1e-12)
            assert d(n.B_top - n.A_bot) == pytest.approx(bar or r1, abs=1e-12)
            assert d(n.A_top - n.B_bot) == pytest.approx(bar or r2, abs=1e-12)
            side_a, side_b = (r1, r2) if st.is_cables else (n.side, n.side)
            assert d(n.A_top - n.A_bot) == pytest.approx(side_a, abs=1e-12)
            assert d(n.B_top - n.B_bot) == pytest.approx(side_b, abs=1e-12)
            top = n.B_top - n.A_top
            assert np.arctan2(top[1], top[0]) == pytest.approx(n.theta_top, abs=1e-12)
            assert np.abs(0.5 * (n.A_top + n.B_top) - n.O_top).max() < 1e-12
        assert np.abs(nodes[-1].O_top - sk.forward(q, stack)[:2]).max() < 1e-12


def test_paper_nodes_equal_the_closed_form(params, sample_q):
    """The paper robot's nodes from the general model are kinematics.nodes' (to 1e-15 m)."""
    st = Stack.from_params(params)
    for q in sample_q(params, 20):
        a, b = kinematics.nodes(q, params), sk.nodes(q, st)
        for x, y in ((a.A1, b[0].A_bot), (a.B1, b[0].B_bot), (a.A2, b[0].A_top),
                     (a.B2, b[0].B_top), (a.A3, b[1].A_bot), (a.B3, b[1].B_bot),
                     (a.A4, b[1].A_top), (a.B4, b[1].B_top), (a.Om, b[1].O_top)):  # fmt: skip
            assert np.abs(x - y).max() < 1e-15


def test_paper_statics_equal_the_closed_form(any_params, sample_q):
    """Spring lengths, ranges, tensions and dU/dq of the general statics are the paper's."""
    st = Stack.from_params(any_params)
    qs = sample_q(any_params, 200)
    assert np.array_equal(ss.spring_lengths(qs, st), kinematics.spring_lengths(qs, any_params))
    assert np.array_equal(ss.spring_ranges(st), kinematics.spring_ranges(any_params))
    a, b = statics.tensions(qs, any_params), ss.tensions(qs, st)
    assert np.array_equal(a.springs, b.springs)
    assert np.array_equal(a.cables, b.actuators[:, 2:])
    assert np.array_equal(a.bars, np.hstack([b.actuators[:, :2], b.fixed_bars]))
    g = statics.potential_energy_gradient(qs, any_params)
    assert np.abs(g - ss.potential_energy_gradient(qs, st)).max() < 1e-12 * np.abs(g).max()
    assert np.allclose(ss.potential_energy(qs, st), statics.potential_energy(qs, any_params),
                       rtol=1e-14, atol=0)  # fmt: skip
    assert np.array_equal(ss.is_admissible(qs, st), kinematics.is_admissible(qs, any_params))


def _node_forces(n: sk.StageNodes, st, t_springs, t_act, t_fixed) -> dict[str, np.ndarray]:
    """Net member force at each node of one cross (tension positive pulls the ends together)."""
    if st.is_cables:  # bottom, top springs; cables A-A, B-B; fixed bars A_bot-B_top, B_bot-A_top
        members = [("A_bot", "B_bot", t_springs[0]), ("A_top", "B_top", t_springs[1]),
                   ("A_bot", "A_top", t_act[0]), ("B_bot", "B_top", t_act[1]),
                   ("A_bot", "B_top", t_fixed[0]), ("B_bot", "A_top", t_fixed[1])]  # fmt: skip
    else:  # bottom, top, left, right springs; bars A_bot-B_top, B_bot-A_top
        members = [("A_bot", "B_bot", t_springs[0]), ("A_top", "B_top", t_springs[1]),
                   ("A_bot", "A_top", t_springs[2]), ("B_bot", "B_top", t_springs[3]),
                   ("A_bot", "B_top", t_act[0]), ("B_bot", "A_top", t_act[1])]  # fmt: skip
    net = {k: np.zeros(2) for k in ("A_bot", "B_bot", "A_top", "B_top")}
    for a, b, t in members:
        u = getattr(n, b) - getattr(n, a)
        u = u / np.linalg.norm(u)
        net[a] += t * u
        net[b] -= t * u
    return net


def test_nodes_in_equilibrium_without_rail_forces(stack):
    """The member forces of ``tensions`` alone balance at every node of every cross."""
    for q in _draw(stack, 20):
        t = ss.tensions(q, stack)
        i_spring = i_fixed = 0
        for k, (st, n) in enumerate(zip(stack.stages, sk.nodes(q, stack), strict=True)):
            ns = 2 if st.is_cables else 4
            fixed = t.fixed_bars[i_fixed : i_fixed + 2] if st.is_cables else None
            net = _node_forces(n, st, t.springs[i_spring : i_spring + ns],
                               t.actuators[2 * k : 2 * k + 2], fixed)  # fmt: skip
            i_spring += ns
            i_fixed += 2 if st.is_cables else 0
            assert max(np.abs(v).max() for v in net.values()) < 1e-9


def test_tensions_have_tensegrity_signs(stack):
    """Springs >= 0, cables > 0, bars < 0 wherever q is admissible."""
    t = ss.tensions(_draw(stack, 300), stack)
    assert np.all(t.springs >= 0)
    assert np.all(t.actuators[:, list(stack.cable_actuators)] > 0)
    assert np.all(t.actuators[:, list(stack.bar_actuators)] < 0)
    assert np.all(t.fixed_bars < 0)


def test_energy_gradient_matches_finite_differences(stack):
    """dU/dq of the stack's springs matches central differences of U (seeded)."""
    for q in _draw(stack, 10):
        g = ss.potential_energy_gradient(q, stack)
        fd = np.array([(ss.potential_energy(q + e, stack) - ss.potential_energy(q - e, stack))
                       / 2e-7 for e in 1e-7 * np.eye(len(q))])  # fmt: skip
        assert np.linalg.norm(g - fd) <= 1e-6 * max(np.linalg.norm(g), 1.0)


def test_sampler_is_seeded_and_admissible(stack):
    """Seeded draws repeat exactly and are admissible; the margin is kept."""
    a, b = _draw(stack, 50), _draw(stack, 50)
    assert np.array_equal(a, b)
    assert ss.is_admissible(a, stack).all()
    m = ss.sample_admissible(stack, 50, np.random.default_rng(1), margin=2e-3)
    assert ss.is_admissible(m, stack, tol=-2e-3).all()
    assert all(not ss.admissibility(q, stack) for q in a[:10])


def test_admissibility_names_the_stage_and_actuator(stack):
    """A stroke violation names the actuator (stage<k>_bar_<i> / stage<k>_cable_<i>)."""
    q = _draw(stack, 1)[0]
    q[-1] = stack.q_max[-1] + 0.01
    msgs = ss.admissibility(q, stack)
    assert any(m.startswith(stack.actuator_names[-1]) for m in msgs)
    assert not ss.is_admissible(q, stack)


def test_cable_cross_that_cannot_close_is_refused():
    """forward() raises and admissibility names the stage where a cable cross cannot close."""
    st = STACKS["cables_bars"]
    q = _draw(st, 1)[0]
    q[0] = q[1] = st.stages[0].L * 1.01
    with pytest.raises(InadmissibleError):
        sk.forward(q, st)
    assert any("stage 1" in m and "cannot close" in m for m in ss.admissibility(q, st))


def test_self_motion_dimension_and_task_problem(stack):
    """dim = 2N - rank J; stacks with fewer than 3 actuators or no cable cross cannot span
    (x, y, phi), and the reason says which."""
    q = _draw(stack, 1)[0]
    rank = sk.task_rank(stack, q)
    assert sk.self_motion_dimension(stack, q) == stack.n_actuators - rank
    problem = sk.task_problem(stack)
    assert (problem is None) == (rank == 3)
    if stack.n_actuators < 3:
        assert "fewer than three actuators" in problem
    elif not stack.cable_actuators:
        assert "no cable cross" in problem


def test_bar_stacks_cannot_hold_phi():
    """A stack of bar crosses alone has rank 2 (phi row zero) whatever N."""
    st = Stack(STACKS["four"].stages[:1] * 3, STACKS["four"].intermediates[:2],
               STACKS["four"].platform)  # fmt: skip
    q = _draw(st, 1)[0]
    assert sk.task_rank(st, q) == 2
    assert "no cable cross" in sk.task_problem(st)


def test_shapes_are_checked(stack):
    """q of the wrong length is refused with the expected shape."""
    with pytest.raises(ValueError, match=f"\\({stack.n_actuators},\\)"):
        sk.forward(np.zeros(stack.n_actuators + 1), stack)


def test_paper_draws_are_admissible_for_the_stack(params):
    """The paper's sampler and the stack's agree on what is admissible."""
    q = draw_admissible(params, 100)
    assert ss.is_admissible(q, Stack.from_params(params)).all()
