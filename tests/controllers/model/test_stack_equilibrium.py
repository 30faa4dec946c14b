"""The loaded equilibrium of any stack: the paper's robot as a stack, gravity off, Jacobians."""

from __future__ import annotations

import numpy as np
import pytest
from support import SEED, loaded_equilibria, stacks

from controllers.model import stack_kinematics as sk
from controllers.model import stack_statics as ss
from controllers.model.equilibrium import (
    NoEquilibriumError,
    equilibrium_loaded,
    forward_loaded,
    jacobian_from,
    passive,
)
from controllers.model.inertia import MassModel
from controllers.model.loads import Load, gravity_vector
from controllers.model.params import Params
from controllers.model.potential import loaded_potential
from controllers.model.stack import Stack
from controllers.model.stack_coordinates import layout

STACKS = stacks()
LOADS = Load(gravity=gravity_vector(), force=(0.2, -0.3), torque=0.01)
PAYLOAD = MassModel(payload=0.05)


def _equilibria(robot, load, mass, n, seed=SEED):
    """Up to n seeded (q, equilibrium) pairs with an admissible loaded equilibrium; at least
    one (else the test would assert nothing)."""
    out = loaded_equilibria(robot, load, mass, n, seed, margin=2e-3, draws=8)
    assert out, "no admissible loaded equilibrium among the draws"
    return out


def _load_for(stack: Stack) -> Load:
    """Full gravity where the stack holds itself up under it, else a fraction that it does
    (the tall test stacks' cables go slack under 9.81 m/s^2)."""
    q = ss.reference_q(stack)
    for g in (9.81, 3.0, 1.0):
        ld = Load(gravity=(0.0, -g), force=(0.05, -0.05), torque=0.002)
        try:
            if not equilibrium_loaded(q, stack, ld, PAYLOAD).problems:
                return ld
        except NoEquilibriumError:
            pass
    raise AssertionError(f"{stack.label()}: no loaded equilibrium at its reference q")


@pytest.fixture(params=list(STACKS), ids=list(STACKS))
def stack(request: pytest.FixtureRequest) -> Stack:
    """Every test stack type in turn (N = 1 to 6, bars and cables in both orders)."""
    return STACKS[request.param]


def test_papers_robot_as_a_stack_is_the_papers_loaded_equilibrium():
    """Params and the same robot as a Stack give the same loaded equilibrium (measured: equal
    to the last bit; asserted to 1e-12 m, rad, N)."""
    p = Params()
    st = Stack.from_params(p)
    for q, eq in _equilibria(p, LOADS, PAYLOAD, 5):
        es = equilibrium_loaded(q, st, LOADS, PAYLOAD)
        assert np.abs(es.pose - eq.pose).max() <= 1e-12
        assert np.abs(es.z - eq.z).max() <= 1e-12
        assert np.abs(es.actuator_tensions - eq.actuator_tensions).max() <= 1e-12
        assert np.abs(jacobian_from(es, st) - jacobian_from(eq, p)).max() <= 1e-12


def test_gravity_off_is_the_unloaded_stack_model(stack):
    """Without loads the equilibrium is Eqs. 1-2 cross by cross: the pose is the stack's
    forward kinematics (1e-12), J its Jacobian (1e-6 norm-wise: the Hessian is central
    differences), the pulls ``stack_statics.tensions`` (1e-8 N)."""
    for q in ss.sample_admissible(stack, 5, np.random.default_rng(SEED), margin=1e-3):
        eq = equilibrium_loaded(q, stack, Load())
        assert np.abs(eq.pose - sk.forward(q, stack)).max() < 1e-12
        J = sk.jacobian(q, stack)
        assert np.linalg.norm(jacobian_from(eq, stack) - J) <= 1e-6 * np.linalg.norm(J)
        assert np.abs(eq.actuator_tensions - ss.tensions(q, stack).actuators).max() < 1e-8


def test_loaded_jacobian_matches_finite_differences(stack):
    """J_loaded (implicit-function theorem) equals central differences of forward_loaded,
    norm-wise to 1e-6, under gravity, a payload and a tool force and torque."""
    ld = _load_for(stack)
    h = 1e-6
    for q, eq in _equilibria(stack, ld, PAYLOAD, 2):
        J = jacobian_from(eq, stack)
        fd = np.empty_like(J)
        for i in range(len(q)):
            e = np.zeros(len(q))
            e[i] = h
            fd[:, i] = (forward_loaded(q + e, stack, ld, PAYLOAD, eq.z)
                        - forward_loaded(q - e, stack, ld, PAYLOAD, eq.z)) / (2 * h)  # fmt: skip
        assert np.linalg.norm(J - fd) <= 1e-6 * np.linalg.norm(J)


def test_pulls_are_the_derivative_of_the_least_energy(stack):
    """Envelope theorem: d/dq min_z V(q, z) = -(actuator forces), by central differences of
    the minimum (1e-5 relative): the equilibrium found is the minimum, and its pulls hold it."""
    ld = _load_for(stack)
    h = 1e-6
    for q, eq in _equilibria(stack, ld, PAYLOAD, 1):
        grad = np.empty(len(q))
        for i in range(len(q)):
            e = np.zeros(len(q))
            e[i] = h
            vp = loaded_potential(equilibrium_loaded(q + e, stack, ld, PAYLOAD, eq.z).z,
                                  stack, ld, PAYLOAD)  # fmt: skip
            vm = loaded_potential(equilibrium_loaded(q - e, stack, ld, PAYLOAD, eq.z).z,
                                  stack, ld, PAYLOAD)  # fmt: skip
            grad[i] = (vp - vm) / (2 * h)
        T = eq.actuator_tensions
        assert np.abs(grad + T).max() <= 1e-5 * max(np.abs(T).max(), 1.0)


def _lower_block(stack: Stack, eq) -> np.ndarray:
    """d (stage 1's free sides) / d (the other stages' actuators), from -H_zz^-1 H_zq."""
    P, lay = passive(stack), layout(stack)
    dzdq = -np.linalg.solve(eq.hessian[P, P], eq.hessian[P, : P.start])
    rows = [i - P.start for i in lay.free[0]]
    return dzdq[np.ix_(rows, range(2, P.start))]


@pytest.mark.parametrize("name", ["bars_cables", "tapered3"])
def test_gravity_couples_the_stages(name):
    """Without gravity stage 1's shape does not depend on the actuators above it (the
    intermediate components decouple the crosses' statics); under gravity it does (at an
    asymmetric q: a symmetric cable cross does not turn its top, so a moment cannot bend it).
    Measured: free 1e-11; loaded 2e-2 m/m for a bar cross at the bottom, 1e-6 for a cable
    cross (its one free side a hardly yields to the weight above)."""
    st = STACKS[name]
    q = ss.reference_q(st) + np.tile([0.004, -0.004], st.n_stages)
    free = equilibrium_loaded(q, st, Load())
    loaded = equilibrium_loaded(q, st, Load(gravity=gravity_vector()), PAYLOAD)
    assert np.abs(_lower_block(st, free)).max() < 1e-9
    assert np.abs(_lower_block(st, loaded)).max() > 1e-7
