"""The [physics] section: MuJoCo's integrator and solver as scenario keys, the named settings,
the stable-step table."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from controllers.errors import ConfigError
from tensegrity_sim.config import physics
from tensegrity_sim.config.physics import NAMED, STABLE_STEP, PhysicsSettings
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.plant.mjcf import ModelOptions
from tensegrity_sim.plant.tick import ClosedLoop

ROOT = Path(__file__).resolve().parents[3]
SETUP = ROOT / "scenarios" / "fig3_setup.toml"
MJ = {"integrator": mujoco.mjtIntegrator, "solver": mujoco.mjtSolver,
      "jacobian": mujoco.mjtJacobian}  # fmt: skip
PREFIX = {"integrator": "mjINT_", "solver": "mjSOL_", "jacobian": "mjJAC_"}


def test_the_defaults_are_the_plant_before_the_section():
    """PhysicsSettings() is ModelOptions()'s physics and MuJoCo's own solver defaults."""
    d, o = PhysicsSettings(), ModelOptions()
    assert d.values() == {k: getattr(o, k) for k in d.values()}
    m = mujoco.MjModel.from_xml_string("<mujoco/>")
    assert (d.iterations, d.tolerance) == (m.opt.iterations, m.opt.tolerance)
    assert o.integrator == "implicitfast" and o.closure_solref == 2 * o.timestep


def test_a_scenario_without_the_section_keeps_its_file_and_hash():
    """Left at its defaults the section is not written (omit_default), so the resolved file and
    the hash are those of the scenario before the section existed."""
    s = load_scenario(SETUP)
    assert "physics" not in s.to_dict()
    t = s.with_overrides({"physics.integrator": "discrete", "sim.timestep": 1e-3})
    assert t.to_dict()["physics"] == {"integrator": "discrete"} and t.hash() != s.hash()


@pytest.mark.parametrize("key", ["integrator", "solver", "jacobian"])
def test_every_choice_reaches_the_compiled_model(key):
    """Each name of a choice key sets MuJoCo's option of the same name in the plant's model."""
    for name in PhysicsSettings.specs()[key].names():
        sc = load_scenario(SETUP, {f"physics.{key}": name, "sim.timestep": 2.5e-4,
                                   "sim.duration": 0.004})  # fmt: skip
        m = ClosedLoop(sc).plant.model
        assert getattr(m.opt, key) == getattr(MJ[key], PREFIX[key] + name.upper())


def test_numbers_and_the_closures_reach_the_compiled_model():
    """iterations, tolerance and the closures' time constant (or 2 steps) reach the model."""
    sc = load_scenario(SETUP, {"physics.iterations": 7, "physics.tolerance": 1e-10,
                               "physics.closure_timeconst": 3e-4})  # fmt: skip
    m = ClosedLoop(sc).plant.model
    assert (m.opt.iterations, m.opt.tolerance) == (7, 1e-10)
    assert np.all(m.eq_solref[:, 0] == 3e-4)
    m = ClosedLoop(load_scenario(SETUP, {"sim.timestep": 2.5e-4})).plant.model
    assert np.all(m.eq_solref[:, 0] == 5e-4)


@pytest.mark.parametrize(
    ("sets", "words"),
    [
        ({"physics.integrator": "rk5"}, ["physics.integrator = 'rk5'", "'discrete'"]),
        ({"physics.solver": "lu"}, ["physics.solver = 'lu'", "'newton'"]),
        ({"physics.jacobian": "banded"}, ["physics.jacobian", "'sparse'"]),
        ({"physics.iterations": 0}, ["physics.iterations = 0", "[1, 10000]"]),
        ({"physics.closure_timeconst": -1e-3}, ["physics.closure_timeconst", "[0, 0.1] s"]),
        (
            {"physics.integrator": "rk4", "sim.timestep": 2e-3},
            ["sim.timestep = 0.002", "<= 0.0008 s", "'rk4'"],
        ),
        (
            {"physics.integrator": "euler", "sim.timestep": 1e-3},
            ["sim.timestep = 0.001", "<= 0.0005 s", "'euler'"],
        ),
    ],
)
def test_bad_physics_is_one_message_naming_file_key_value_and_range(sets, words):
    """Unknown names, numbers out of range and a step beyond the integrator's stable range
    are refused when the scenario is read, with the file, the key and what is allowed."""
    with pytest.raises(ConfigError) as e:
        load_scenario(SETUP, sets)
    msg = str(e.value)
    assert "fig3_setup.toml" in msg and "\n" not in msg
    for w in words:
        assert w in msg, (w, msg)


def test_every_integrators_largest_stable_step_is_accepted_and_no_longer_one():
    """STABLE_STEP's steps are accepted; the next step of the study's grid (4 ms / n) is not."""
    for integ, dt in STABLE_STEP.items():
        load_scenario(SETUP, {"physics.integrator": integ, "sim.timestep": dt})
        n = round(4e-3 / dt)
        if n > 1:
            with pytest.raises(ConfigError, match="stable"):
                load_scenario(SETUP, {"physics.integrator": integ, "sim.timestep": 4e-3 / (n - 1)})


def test_named_settings_are_valid_scenario_overrides_and_options():
    """Every named setting loads as overrides and gives the same options as ModelOptions.named."""
    for name in NAMED:
        sc = load_scenario(SETUP, physics.named(name))
        assert ModelOptions.of(sc.sim, sc.physics) == ModelOptions.named(name)
    with pytest.raises(ConfigError, match=r"--physics = 'fastest'.*'standard'"):
        physics.named("fastest")
