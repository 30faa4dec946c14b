"""Law tension_qp on stacks of crosses: Eq. 14 where no limit binds, the task exact and the
pull barriers held where they bind, the paper robot's options that a stack lacks refused."""

from __future__ import annotations

import numpy as np
import pytest
from support import si_settings, stacks

from controllers.errors import ConfigError
from controllers.laws import registry
from controllers.model import stack_kinematics as sk
from controllers.model import stack_statics as ss

pytest.importorskip("daqp")
STACKS = stacks()
DT = 0.004  # [s] the paper set-up's control period


def _law(stack, k: float | None = None, **inputs):
    keys = {} if k is None else {"k": k}
    return registry.make_controller("tension_qp", stack, si_settings("tension_qp", **keys),
                                    control_period=DT, **inputs)  # fmt: skip


def _state(stack, seed: int):
    """An admissible q (away from the strokes), its pose and a reference 1 mm, 0.5 deg off."""
    q = ss.sample_admissible(stack, 1, np.random.default_rng(seed), margin=0.01)[0]
    x = sk.forward(q, stack)
    return q, x, x + np.array([1e-3, -1e-3, np.radians(0.5)])


@pytest.mark.parametrize("name", ["bars_cables_cables", "tapered3", "four"])
def test_without_an_active_limit_it_is_eq14(name):
    """T_min = 0 and no limit active at Eq. 14's rates (k = 1e-3 m^2/s keeps the self-motion
    slow enough for the barriers): tension_qp gives Eq. 14's rates (1e-12 m/s)."""
    st = STACKS[name]
    eq14 = registry.make_controller("gradient_projection", st,
                                    si_settings("gradient_projection", k=1e-3))  # fmt: skip
    compared = 0
    for seed in range(8):
        law = _law(st, k=1e-3)
        q, x, xr = _state(st, seed)
        a = np.array(law.velocity_list(q.tolist(), x.tolist(), xr.tolist()))
        b = np.array(eq14.velocity_list(q.tolist(), x.tolist(), xr.tolist()))
        if law.stats["qp_ticks"] == 0:  # no limit active at Eq. 14's rates
            compared += 1
            assert np.abs(a - b).max() <= 1e-12 * max(1.0, np.abs(b).max())
    assert compared >= 4


@pytest.mark.parametrize("name", ["tapered3", "four"])
def test_a_binding_pull_barrier_is_held_with_the_task_exact(name):
    """T_min just below the least pull: the QP answers, J qdot = v to 1e-9 and every pull's
    barrier -(dT/dq) qdot <= gamma (T - T_min)/dt holds (first order, finite differences)."""
    st = STACKS[name]
    hit = 0
    for seed in range(10):
        q, x, xr = _state(st, seed)
        cables = list(st.cable_actuators)
        T = ss.tensions(q, st).actuators[cables]
        t_min = float(T.min()) - 1e-4
        law = _law(st, min_pull=t_min)
        qd = np.array(law.velocity_list(q.tolist(), x.tolist(), xr.tolist()))
        if not law.stats["qp_ticks"] or law.stats["infeasible_ticks"]:
            continue
        hit += 1
        v = np.array(law.task_velocity(x.tolist(), xr.tolist(), None))
        assert np.abs(sk.jacobian(q, st) @ qd - v).max() <= 1e-9
        h = 1e-7
        dT = (ss.tensions(q + h * qd, st).actuators[cables] - ss.tensions(q - h * qd, st)
              .actuators[cables]) / (2 * h)  # fmt: skip
        gamma = law._settings.barrier_gain
        assert np.all(-dT <= gamma * (T - t_min) / DT + 1e-6)
    assert hit >= 3  # the barrier did bind on most draws


def test_the_paper_robots_options_are_refused_on_a_stack():
    """model = 'loaded' and task = 'shape_lag' are the paper robot's: one clear error."""
    st = STACKS["tapered3"]
    for key in ({"model": "loaded"}, {"task": "shape_lag"}):
        with pytest.raises(ConfigError, match="on a stack takes model = 'free'"):
            registry.make_controller("tension_qp", st, si_settings("tension_qp", **key))
    assert "tension_qp" in registry.stack_laws()
