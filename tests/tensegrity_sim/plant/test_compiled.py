"""The per-process cache of compiled models: each plant its own model, the same numbers."""

from __future__ import annotations

import mujoco
import numpy as np

from controllers.model.params import Params
from tensegrity_sim.plant.compiled import compiled_model
from tensegrity_sim.plant.mjcf import robot_xml
from tensegrity_sim.plant.plant import Plant


def _stepped(model: mujoco.MjModel, steps: int = 200) -> np.ndarray:
    data = mujoco.MjData(model)
    data.ctrl[:] = 0.25
    mujoco.mj_step(model, data, steps)
    out = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_getState(model, data, out, mujoco.mjtState.mjSTATE_INTEGRATION)
    return out


def test_a_cached_model_steps_as_a_fresh_compile_bit_for_bit():
    """The copy handed out integrates exactly as the XML compiled anew."""
    xml = robot_xml()
    fresh = mujoco.MjModel.from_xml_string(xml)
    assert np.array_equal(_stepped(compiled_model(xml)), _stepped(fresh))
    assert np.array_equal(_stepped(compiled_model(xml)), _stepped(fresh))  # (from the cache)


def test_each_caller_gets_its_own_model():
    """Changing one plant's model (as the analyses do: time step, gravity) leaves the next
    plant's as compiled."""
    a = Plant()
    a.model.opt.timestep = 0.123
    a.model.opt.gravity[:] = (1.0, 2.0, 3.0)
    b = Plant()
    assert b.model is not a.model
    assert b.model.opt.timestep == mujoco.MjModel.from_xml_string(b.xml).opt.timestep
    assert np.array_equal(b.model.opt.gravity, mujoco.MjModel.from_xml_string(b.xml).opt.gravity)


def test_a_plant_key_gives_another_model():
    """The key is the whole MJCF: another spring stiffness is another model, not the cached one."""
    soft, stiff = Plant(Params(K=200.0)), Plant(Params(K=300.0))
    assert not np.array_equal(soft.model.tendon_stiffness, stiff.model.tendon_stiffness)
