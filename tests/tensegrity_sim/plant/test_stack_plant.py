"""The plant of any stack: the generated model, its rest state, readings and checks."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from support import stacks

from controllers.errors import InadmissibleError
from controllers.model import stack_kinematics as sk
from controllers.model import stack_statics as ss
from controllers.model.equilibrium import equilibrium_loaded
from controllers.model.inertia import MassModel
from controllers.model.loads import Load, gravity_vector
from controllers.model.params import Params
from controllers.model.stack import Stack
from tensegrity_sim.plant.mjcf import reference_q, robot_xml
from tensegrity_sim.plant.stack_plant import StackPlant, make_plant

STACKS = stacks()


@pytest.fixture(params=list(STACKS), ids=list(STACKS))
def stack(request: pytest.FixtureRequest) -> Stack:
    """Every test stack type in turn."""
    return STACKS[request.param]


def test_model_assembles_closed_at_the_reference(stack):
    """The generated model's loop closures coincide at qpos0 and O_m is forward(q_ref)."""
    m = mujoco.MjModel.from_xml_string(robot_xml(stack))
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert m.nu == stack.n_actuators
    for k in range(1, stack.n_stages + 1):
        gap = d.site(f"stage{k}_a2").xpos - d.site(f"stage{k}_a2_tip").xpos
        assert np.linalg.norm(gap) < 1e-9
    x = sk.forward(reference_q(stack), stack)
    R = d.body("platform").xmat.reshape(3, 3)
    om = d.site("om").xpos
    assert np.abs([om[0] - x[0], om[2] - x[1], np.arctan2(R[2, 0], R[0, 0]) - x[2]]).max() < 1e-9


def test_names_are_indexed(stack):
    """Bodies, actuators and tendons carry the stage's index (stage3_cable_2, ...)."""
    m = mujoco.MjModel.from_xml_string(robot_xml(stack))
    acts = [m.actuator(i).name for i in range(m.nu)]
    assert acts == [f"act_{a}" for a in stack.actuator_names]
    tendons = {m.tendon(i).name for i in range(m.ntendon)}
    for k, st in enumerate(stack.stages, start=1):
        assert f"spring_stage{k}_bottom_left" in tendons
        assert (f"stage{k}_cable_1" in tendons) == st.is_cables
    assert m.body("platform").id > 0


def test_the_papers_names_stay_for_params():
    """The paper's robot keeps its own model (models/ byte-equal is test_mjcf's)."""
    assert "act_b1" in robot_xml(Params()) and "stage1" not in robot_xml(Params())


def test_reset_rests_at_the_analytic_equilibrium(stack, rng):
    """After a reset at q the plant reads q and forward(q), and stays there (1 s held)."""
    plant = make_plant(stack)
    assert isinstance(plant, StackPlant)
    q = ss.sample_admissible(stack, 1, rng, margin=1e-3)[0]
    plant.reset(q)
    assert np.abs(plant.measured_q() - q).max() < 1e-9
    assert np.abs(plant.pose() - sk.forward(q, stack)).max() < 1e-9
    plant.step(2000)
    e = plant.pose() - sk.forward(plant.measured_q(), stack)
    assert np.hypot(e[0], e[1]) < 1e-5 and abs(e[2]) < np.radians(1e-3)
    assert plant.branch_ok()
    t = plant.tensions()
    assert len(t.cables) == len(stack.cable_actuators) and len(t.bars) == len(stack.bar_actuators)
    if len(t.cables):
        assert t.cables.min() > 0.0
    expect = ss.tensions(plant.measured_q(), stack)
    assert np.abs(t.springs - expect.springs).max() < 0.05  # [N]: servo compliance only


def test_reading_and_command_have_2n_entries(stack):
    """read().q and commanded() have 2N entries, in the order of the actuators."""
    plant = make_plant(stack)
    r = plant.read()
    assert len(r.q) == stack.n_actuators and len(plant.commanded()) == stack.n_actuators
    plant.command(list(reference_q(stack)))
    assert plant.commanded() == pytest.approx(list(reference_q(stack)))
    assert plant.spring_lengths().shape == (len(stack.spring_names),)


def test_reset_refuses_inadmissible_q():
    """An inadmissible q names the stage's actuator."""
    st = STACKS["bars_cables_cables"]
    q = reference_q(st)
    q[3] = st.q_max[3] + 0.01
    with pytest.raises(InadmissibleError, match="stage2_cable_2"):
        make_plant(st).reset(q)


def test_a_loaded_stack_starts_at_rest_in_its_loaded_equilibrium():
    """Gravity, a payload and a tool force and torque on a stack: reset places it at the
    loaded equilibrium (1e-9 m, rad) with the servos carrying its pulls, so it stays there
    (drift over 2 s below 5 um; measured 1.7 um, the servos' and closures' compliance)."""
    st = STACKS["bars_cables_cables"]
    ld = Load(gravity=gravity_vector(), force=(0.1, -0.2), torque=0.01)
    mass = MassModel(payload=0.05)
    q = reference_q(st) + np.tile([0.004, -0.004], st.n_stages)
    eq = equilibrium_loaded(q, st, ld, mass)
    assert not eq.problems
    plant = make_plant(st, load=ld, mass=mass)
    plant.reset(q)
    assert np.abs(plant.pose() - eq.pose).max() < 1e-9
    plant.step(round(2.0 / plant.timestep))
    assert np.abs(plant.pose() - eq.pose).max() < 5e-6


def test_branch_flip_is_detected():
    """A bar cross's top turned over, or a cross's top below its rail, is a branch flip."""
    st = STACKS["cables_bars"]
    plant = make_plant(st)
    assert plant.branch_ok()
    plant.data.qpos[plant.ids.qpos["hinge_platform"]] += np.pi  # the top bar cross's top over
    mujoco.mj_forward(plant.model, plant.data)
    assert not plant.branch_ok()
    plant.reset(reference_q(st))
    z = plant.ids.qpos["hinge_stage1_bar_1"]
    plant.data.qpos[z] = -plant.data.qpos[z]  # bar 1 below the base rail
    mujoco.mj_forward(plant.model, plant.data)
    assert not plant.branch_ok()
    assert "branch flip" in plant.failure()
