"""The step map's finite-difference linearisation (the integration study's slow modes)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from controllers.model import dynamics
from controllers.model.params import Params
from tensegrity_sim.analyses.physics_cases import Q_ISSUE
from tensegrity_sim.analyses.plant_dynamics import settle
from tensegrity_sim.analyses.step_map import slow_mode_error, step_matrix, step_spectrum
from tensegrity_sim.plant.mjcf import ModelOptions
from tensegrity_sim.plant.plant import Plant


@pytest.fixture(scope="module")
def settled():
    """Plants settled at q = Q_ISSUE under implicitfast 0.5 ms and RK4 0.25 ms."""
    out = {}
    for integ, dt in (("implicitfast", 5e-4), ("rk4", 2.5e-4)):
        plant = Plant(options=ModelOptions(integrator=integ, timestep=dt))
        plant.reset(np.array(Q_ISSUE))
        settle(plant)
        out[integ] = plant
    return out


def test_the_step_matrix_is_mujocos_own_linearisation_where_it_has_one(settled):
    """For implicitfast the step map's centred differences equal mjd_transitionFD's A (both
    differentiate one step from the same state) to the differences' precision."""
    plant = settled["implicitfast"]
    m, d = plant.model, plant.data
    A = np.zeros((2 * m.nv, 2 * m.nv))
    mujoco.mjd_transitionFD(m, d, 1e-6, True, A, None, None, None)
    np.testing.assert_allclose(step_matrix(plant), A, atol=1e-6 * np.abs(A).max())


def test_the_step_matrix_leaves_the_state_as_it_was(settled):
    """Linearising restores the state it started from (time, positions, warm start...)."""
    plant = settled["rk4"]
    before = plant.get_state()
    step_matrix(plant)
    assert np.array_equal(plant.get_state(), before)


def test_rk4_at_a_fine_step_has_the_small_motion_models_slow_modes(settled):
    """RK4 at 0.25 ms matches controllers.model.dynamics' slow modes to 0.01 % (the study's
    reference is converged) and none of its fast modes falls into the slow band."""
    sp = step_spectrum(settled["rk4"])
    s_ref = dynamics.linearize(np.array(Q_ISSUE), Params()).eigenvalues()
    me = slow_mode_error(s_ref, sp.s)
    assert me.error < 1e-4 and me.spurious == 0 and sp.radius < 1.0


def test_a_fast_mode_in_the_slow_band_is_counted_as_spurious():
    """A spectrum with an extra eigenvalue below 100 1/s has one spurious mode; the
    reference's own modes matched exactly give no error."""
    ref = np.array([-3 + 9j, -3 - 9j, -50.0, -1000.0])
    me = slow_mode_error(ref, np.array([-3 + 9j, -3 - 9j, -50.0, -20.0]))
    assert me == (0.0, 1)
