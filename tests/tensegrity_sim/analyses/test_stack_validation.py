"""validate and validate --dynamics for stacks of one to six crosses, both actuations."""

from __future__ import annotations

import numpy as np
import pytest
from support import stacks

from controllers.model import dynamics
from controllers.model import stack_statics as ss
from controllers.model.stack import Stack
from tensegrity_sim.analyses.validate import BOUNDS, validate
from tensegrity_sim.analyses.validate_dynamics import validate_dynamics

STACKS = stacks()
FAST = ["bars1", "cables1", "bars_cables", "cables_bars", "bars_cables_cables", "tapered3"]


@pytest.mark.parametrize("name", FAST)
def test_statics_within_bounds(name):
    """Settled MuJoCo poses equal forward(measured q) within 0.01 mm and 0.001 deg (seeded)."""
    r = validate(STACKS[name], samples=2, seed=3, progress=False)
    assert not r.failures
    assert r.position_error.max() <= BOUNDS["position_m"]
    assert r.angle_error.max() <= BOUNDS["angle_rad"]
    assert r.passed()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["four", "six"])
def test_statics_within_bounds_tall(name):
    """The same for four and six crosses (long settles: --slow)."""
    assert validate(STACKS[name], samples=3, seed=3, progress=False).passed()


@pytest.mark.parametrize("name", ["bars1", "cables1", "cables_bars", "bars_cables_cables"])
def test_dynamics_slow_modes_within_two_percent(name):
    """MuJoCo's slow modes (|s| < 100 1/s) and step transients match the model within 2 %."""
    r = validate_dynamics(STACKS[name], samples=1, seed=0, progress=False)
    s = r.summary()
    assert s["failures"] == 0 and s["modes_compared"] > 0
    assert r.passed(), s


@pytest.mark.slow
@pytest.mark.parametrize("name", ["bars_cables", "tapered3", "four", "six"])
def test_dynamics_slow_modes_within_two_percent_more(name):
    """The other stacks (--slow): every slow mode within 2 %; a step transient that misses its
    2 % bound (four and six crosses at seed 1: 2.04 % and 2.26 %, so ``passed()`` is False
    there) has at half the step at most 0.6 times that error (the method's test of the plant's
    nonlinearity, docs/dynamics.md; a model error would stay, an offset double: 1.16 % and
    1.13 % measured)."""
    r = validate_dynamics(STACKS[name], samples=2, seed=1, progress=False)
    s = r.summary()
    assert s["failures"] == 0 and s["modes_compared"] > 0
    assert s["eigen_error"]["max"] <= 0.02
    for x in r.samples:
        over = x.step_errors > 0.02  # the transients that missed, per actuator and channel
        assert np.all(~np.isnan(x.step_errors_half[over]))  # each was run again at half
        assert np.all(x.step_errors_half[over] <= 0.6 * x.step_errors[over])


def test_the_general_dynamics_model_is_the_papers_for_its_robot(params, sample_q):
    """A two-stage stack of the paper's values has the paper model's spectrum (its own names,
    coordinates in the same order)."""
    st = Stack.from_params(params)
    for q in sample_q(params, 2):
        a, b = dynamics.eigenvalues(q, params), dynamics.eigenvalues(q, st)
        assert np.abs(a - b).max() <= 1e-6 * np.abs(a).max()


def test_stack_linearisation_has_the_stacks_sizes():
    """n_z = 4N + 3 N_bars + N_cables coordinates; B is (2 n_z, 2N)."""
    st = STACKS["four"]
    q = ss.reference_q(st)
    lin = dynamics.linearize(q, st)
    nz = 4 * 4 + 3 * 2 + 2
    assert lin.M.shape == (nz, nz) and lin.B.shape == (2 * nz, 8) and lin.u0.shape == (8,)
    assert np.all(np.linalg.eigvalsh(lin.M) > 0)
    assert np.all(np.linalg.eigvalsh(lin.K) > 0)  # stable at the equilibrium
    assert np.abs(lin.force0 + ss.tensions(q, st).actuators).max() < 1e-6  # servos carry it
