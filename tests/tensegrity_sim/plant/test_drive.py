"""The plant's drive models: ``hold`` (today's numbers, today's file) and ``ramp`` (the
set-point moves on at the commanded rate every physics step), and the drive limits, for the
paper's robot and for stacks of crosses (``StackPlant``, ``StackLoop``)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from controllers.model import stack_statics
from controllers.model.robotfile import load_robot
from controllers.model.stack import Stack
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.plant.mjcf import ModelOptions, robot_xml
from tensegrity_sim.plant.plant import Plant
from tensegrity_sim.plant.stack_plant import make_plant
from tensegrity_sim.plant.stack_tick import closed_loop

ROOT = Path(__file__).resolve().parents[3]
PAPER = ROOT / "scenarios" / "paper_fig3.toml"
Q0 = np.array([0.30, 0.26, 0.10, 0.07])
# the paper's robot, and stacks of both actuation orders and of three crosses (robot files)
ROBOTS = ("paper", "cables_bars", "bars_cables_cables")


@pytest.fixture(params=ROBOTS)
def robot(request: pytest.FixtureRequest) -> str:
    """The paper's robot and two stacks in turn (the name of a ``scenarios/robots`` file)."""
    return request.param


def _plant(robot: str, drive: str) -> tuple[Plant, np.ndarray]:
    """The plant of a robot with a drive model, and a configuration q0 [m] inside its limits."""
    if robot == "paper":
        return Plant(options=ModelOptions(drive=drive)), Q0
    st = load_robot(ROOT / "scenarios" / "robots" / f"{robot}.toml")
    return make_plant(st, ModelOptions(drive=drive)), stack_statics.reference_q(st)


def _scenario(robot: str, sets: dict | None = None):
    """The paper's scenario with the robot's file (``robot.file``) and ``sets``."""
    more = {} if robot == "paper" else {"robot.file": f"robots/{robot}.toml"}
    return load_scenario(PAPER, {**more, **(sets or {})})


def test_hold_is_the_default_and_writes_todays_model():
    """The default drive is hold and the generated XML is models/tensegrity.xml's."""
    assert ModelOptions().drive == "hold"
    assert robot_xml() == (ROOT / "models" / "tensegrity.xml").read_text()
    assert load_scenario(PAPER).drive.model == "hold"


def test_ramp_at_rest_is_hold_to_the_last_bit(robot):
    """With zero rates a ramp plant steps exactly as a hold plant (the same force law)."""
    (a, q0), (b, _) = _plant(robot, "hold"), _plant(robot, "ramp")
    step = np.resize([1e-3, -1e-3, 5e-4, 0.0], len(q0))  # the same step of every set-point
    for p in (a, b):
        p.reset(q0)
        p.command((q0 + step).tolist())
        p.advance(400)
    assert np.array_equal(a.data.qpos, b.data.qpos)
    assert np.array_equal(a.data.actuator_force, b.data.actuator_force)


def test_ramp_moves_the_set_point_at_the_rate_every_physics_step(robot):
    """Within a tick the set-point is cmd + qdot (t - t_k) at every physics step (MuJoCo's
    integrator activation), and the force of each step is the servo's at that set-point."""
    p, q0 = _plant(robot, "ramp")
    p.reset(q0)
    cmd, rate = p.commanded(), np.resize([0.01, -0.02, 0.005, -0.004], len(q0)).tolist()
    p.command(cmd, rate)
    h = p.timestep
    for n in range(1, 9):
        p.advance(1)
        want = np.asarray(cmd) + np.asarray(rate) * n * h
        assert np.allclose(p.commanded(), want, rtol=0, atol=1e-15)


def test_ramp_stops_at_the_stroke(robot):
    """A rate pushing the set-point beyond the stroke stops it there (actrange), for every
    actuator of the robot (one at a time)."""
    p, q0 = _plant(robot, "ramp")
    hi = p.params.q_max
    for j in range(len(q0)):
        p.reset(q0)
        start, rate = p.commanded(), [0.0] * len(q0)
        start[j], rate[j] = hi[j] - 1e-5, 0.1
        p.command(start, rate)
        p.advance(8)
        assert p.commanded()[j] == pytest.approx(hi[j], abs=1e-15)


def test_each_tick_starts_at_todays_clipped_set_point(robot):
    """Under ramp the set-point at every tick is the one hold applies (clipping and saturation
    flags as today), for the same rates, and the run's rates take it on from there."""
    s = _scenario(robot, {"sim.duration": 0.2})
    loops = {m: closed_loop(s.with_overrides({"drive.model": m})) for m in ("hold", "ramp")}
    q0 = _plant(robot, "hold")[1]
    n = len(q0)
    for lp in loops.values():
        lp.reset(q0)
    rng = np.random.default_rng(4)
    clipped = 0
    for i in range(40):  # the last ten push the first actuator into its upper stroke
        qd = rng.normal(0.0, 0.02, n).tolist() if i < 30 else [20.0] + [0.0] * (n - 1)
        recs = {m: lp.step(qd) for m, lp in loops.items()}
        assert recs["hold"].cmd == recs["ramp"].cmd and recs["hold"].sat == recs["ramp"].sat
        assert recs["hold"].error is None and recs["ramp"].error is None
        clipped += recs["ramp"].sat[0]
    assert clipped >= 5  # the stroke is reached within three ticks


def test_a_stacks_ramp_loop_moves_its_set_points_within_the_tick():
    """A stack's loop under ramp passes the tick's rates to its plant: after a tick of
    ``substeps`` physics steps the set-points in force are cmd + qdot dt (hold: cmd)."""
    for model in ("hold", "ramp"):
        lp = closed_loop(_scenario("bars_cables_cables", {"drive.model": model}))
        assert isinstance(lp.plant.params, Stack)
        lp.reset(_plant("bars_cables_cables", model)[1])
        qd = [0.003, -0.002, 0.001, -0.001, 0.002, 0.0]
        rec = lp.step(qd)
        want = np.asarray(rec.cmd) + (np.asarray(qd) * lp.dt if model == "ramp" else 0.0)
        assert np.allclose(lp.plant.commanded(), want, rtol=0, atol=1e-15)


def test_the_velocity_limit_clamps_the_rates_before_they_are_integrated(robot):
    """drive.velocity_limit = v: the set-point moves at most v dt a tick, under both models."""
    q0 = _plant(robot, "hold")[1]
    qd, want = (np.resize(v, len(q0)) for v in ([0.05, -0.05, 0.002, 0.0],
                                                 [0.01, -0.01, 0.002, 0.0]))  # fmt: skip
    for model in ("hold", "ramp"):
        lp = closed_loop(_scenario(robot, {"drive.model": model, "drive.velocity_limit": 0.01}))
        lp.reset(q0)
        before = lp.cmd
        rec = lp.step(qd.tolist())
        step = np.asarray(rec.cmd) - np.asarray(before)
        assert np.allclose(step, want * lp.dt, atol=1e-15)
        if model == "ramp":  # the plant's rate is the clamped one too
            assert np.allclose(lp.plant.data.ctrl, want, rtol=0, atol=0)


def test_force_limits_reach_the_model_and_leave_the_default_file():
    """drive.bar_force_limit and cable_force_limit set the actuators' force ranges (the
    paper's robot, and every actuator of a stack under both drive models); unset, the
    resolved scenario and its hash are the paper's."""
    s = load_scenario(PAPER, {"drive.cable_force_limit": 50.0, "drive.bar_force_limit": 80.0})
    m = closed_loop(s).plant.model
    fr = m.actuator_forcerange
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"act_{a}") for a in
           ("b1", "c1")]  # fmt: skip
    assert fr[ids[0]].tolist() == [-80.0, 80.0] and fr[ids[1]].tolist() == [-50.0, 0.0]
    for model in ("hold", "ramp"):
        sets = {"drive.cable_force_limit": 50.0, "drive.bar_force_limit": 80.0,
                "drive.model": model}  # fmt: skip
        lp = closed_loop(_scenario("bars_cables_cables", sets))
        st = lp.plant.params
        want = [[-50.0, 0.0] if st.stages[k // 2].is_cables else [-80.0, 80.0]
                for k in range(st.n_actuators)]  # fmt: skip
        assert lp.plant.model.actuator_forcerange.tolist() == want
    assert "drive" not in load_scenario(PAPER).to_dict()
    want = {"model": "hold", "bar_force_limit": 80.0, "cable_force_limit": 50.0}
    assert s.to_dict()["drive"] == want
