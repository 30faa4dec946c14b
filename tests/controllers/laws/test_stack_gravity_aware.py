"""Law ``gravity_aware`` on any stack: Eq. 14 on the stack's loaded pose and Jacobian."""

from __future__ import annotations

import numpy as np
import pytest
from support import SEED, si_settings, stacks

from controllers.laws import gravity_aware, registry
from controllers.laws.gravity_aware import StackGravityAwareController
from controllers.laws.redundancy import StackGradientProjectionController
from controllers.model import stack_kinematics as sk
from controllers.model import stack_statics as ss
from controllers.model.equilibrium import equilibrium_loaded, jacobian_from
from controllers.model.inertia import MassModel
from controllers.model.loads import Load, gravity_vector

STACKS = {k: v for k, v in stacks().items() if k in ("bars_cables", "cables_bars",
                                                     "bars_cables_cables")}  # fmt: skip
LOAD = Load(gravity=gravity_vector(), force=(0.1, -0.2), torque=0.01)
MASS = MassModel(payload=0.05)


@pytest.fixture(autouse=True)
def _registered():
    """gravity_aware registered for this module (a plug-in), and unregistered after."""
    was = "gravity_aware" in registry.law_names()
    gravity_aware.register()
    yield
    if not was:
        registry.unregister_law("gravity_aware")


def _state(stack, seed=SEED):
    q = ss.reference_q(stack) + np.tile([0.004, -0.004], stack.n_stages)
    rng = np.random.default_rng(seed)
    x = sk.forward(q, stack)
    return q, x, x + rng.normal(0.0, [1e-3, 1e-3, 1e-2])


@pytest.mark.parametrize("name", list(STACKS))
def test_without_loads_it_is_the_stacks_eq14(name):
    """With no gravity and no load the law is the stack's Eq. 14 (1e-6 relative: the loaded
    Jacobian's Hessian is central differences)."""
    st = STACKS[name]
    law = si_settings("gravity_aware")
    c = registry.make_controller("gravity_aware", st, law, load=Load(), mass=MassModel())
    assert isinstance(c, StackGravityAwareController)
    ref = StackGradientProjectionController(st, si_settings("gradient_projection"))
    q, x, xr = _state(st)
    qd = np.array(c.velocity_list(q.tolist(), x.tolist(), xr.tolist()))
    qr = np.array(ref.velocity_list(q.tolist(), x.tolist(), xr.tolist()))
    assert np.abs(qd - qr).max() <= 1e-6 * np.abs(qr).max()


@pytest.mark.parametrize("name", list(STACKS))
def test_under_load_it_tracks_the_task_on_the_loaded_model(name):
    """Under gravity, a payload and a tool load: J_loaded qdot = P (x* - forward_loaded(q))
    to round-off (the null-space term leaves the loaded task alone), and the report counts
    the ticks (none fell back)."""
    st = STACKS[name]
    c = registry.make_controller("gravity_aware", st, si_settings("gravity_aware"),
                                 load=LOAD, mass=MASS)  # fmt: skip
    q, x, xr = _state(st)
    eq = equilibrium_loaded(q, st, LOAD, MASS)
    assert not eq.problems
    qd = np.array(c.velocity_list(q.tolist(), x.tolist(), xr.tolist()))
    gains = np.asarray(c.gains)
    J = jacobian_from(eq, st)
    assert np.abs(J @ qd - gains * (xr - eq.pose)).max() < 1e-9
    assert c.report() == {"ticks": 1, "model_fallback_ticks": 0}


def test_gravity_aware_is_a_stack_law_once_registered():
    """The plug-in, registered, is among the laws a stack can run."""
    assert "gravity_aware" in registry.stack_laws()
