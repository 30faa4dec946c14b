"""The plant's drive models: ``hold`` (today's numbers, today's file) and ``ramp`` (the
set-point moves on at the commanded rate every physics step), and the drive limits."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.plant.mjcf import ModelOptions, robot_xml
from tensegrity_sim.plant.plant import Plant
from tensegrity_sim.plant.tick import ClosedLoop

ROOT = Path(__file__).resolve().parents[3]
PAPER = ROOT / "scenarios" / "paper_fig3.toml"
Q0 = np.array([0.30, 0.26, 0.10, 0.07])


def test_hold_is_the_default_and_writes_todays_model():
    """The default drive is hold and the generated XML is models/tensegrity.xml's."""
    assert ModelOptions().drive == "hold"
    assert robot_xml() == (ROOT / "models" / "tensegrity.xml").read_text()
    assert load_scenario(PAPER).drive.model == "hold"


def test_ramp_at_rest_is_hold_to_the_last_bit():
    """With zero rates a ramp plant steps exactly as a hold plant (the same force law)."""
    a = Plant(options=ModelOptions(drive="hold"))
    b = Plant(options=ModelOptions(drive="ramp"))
    for p in (a, b):
        p.reset(Q0)
        p.command((Q0 + np.array([1e-3, -1e-3, 5e-4, 0.0])).tolist())  # the same step
        p.advance(400)
    assert np.array_equal(a.data.qpos, b.data.qpos)
    assert np.array_equal(a.data.actuator_force, b.data.actuator_force)


def test_ramp_moves_the_set_point_at_the_rate_every_physics_step():
    """Within a tick the set-point is cmd + qdot (t - t_k) at every physics step (MuJoCo's
    integrator activation), and the force of each step is the servo's at that set-point."""
    p = Plant(options=ModelOptions(drive="ramp"))
    p.reset(Q0)
    cmd, rate = p.commanded(), [0.01, -0.02, 0.005, -0.004]
    p.command(cmd, rate)
    h = p.timestep
    for n in range(1, 9):
        p.advance(1)
        want = np.asarray(cmd) + np.asarray(rate) * n * h
        assert np.allclose(p.commanded(), want, rtol=0, atol=1e-15)


def test_ramp_stops_at_the_stroke():
    """A rate pushing the set-point beyond the stroke stops it there (actrange)."""
    p = Plant(options=ModelOptions(drive="ramp"))
    p.reset(Q0)
    hi = p.params.q_max
    start = [hi[0] - 1e-5, *p.commanded()[1:]]
    p.command(start, [0.1, 0.0, 0.0, 0.0])
    p.advance(8)
    assert p.commanded()[0] == pytest.approx(hi[0], abs=1e-15)


def test_each_tick_starts_at_todays_clipped_set_point():
    """Under ramp the set-point at every tick is the one hold applies (clipping and saturation
    flags as today), for the same rates, and the run's rates take it on from there."""
    s = load_scenario(PAPER, {"sim.duration": 0.2})
    loops = {m: ClosedLoop(s.with_overrides({"drive.model": m})) for m in ("hold", "ramp")}
    for lp in loops.values():
        lp.reset(Q0)
    rng = np.random.default_rng(4)
    clipped = 0
    for i in range(40):  # the last ten push b1 into its upper stroke: clipped set-points
        qd = rng.normal(0.0, 0.02, 4).tolist() if i < 30 else [20.0, 0.0, 0.0, 0.0]
        recs = {m: lp.step(qd) for m, lp in loops.items()}
        assert recs["hold"].cmd == recs["ramp"].cmd and recs["hold"].sat == recs["ramp"].sat
        clipped += recs["ramp"].sat[0]
    assert clipped >= 5  # the stroke is reached within three ticks


def test_the_velocity_limit_clamps_the_rates_before_they_are_integrated():
    """drive.velocity_limit = v: the set-point moves at most v dt a tick, under both models."""
    for model in ("hold", "ramp"):
        s = load_scenario(PAPER, {"drive.model": model, "drive.velocity_limit": 0.01})
        lp = ClosedLoop(s)
        lp.reset(Q0)
        before = lp.cmd
        rec = lp.step([0.05, -0.05, 0.002, 0.0])
        step = np.asarray(rec.cmd) - np.asarray(before)
        assert np.allclose(step, np.array([0.01, -0.01, 0.002, 0.0]) * lp.dt, atol=1e-15)


def test_force_limits_reach_the_model_and_leave_the_default_file():
    """drive.bar_force_limit and cable_force_limit set the actuators' force ranges; unset,
    the resolved scenario and its hash are the paper's."""
    s = load_scenario(PAPER, {"drive.cable_force_limit": 50.0, "drive.bar_force_limit": 80.0})
    m = ClosedLoop(s).plant.model
    fr = m.actuator_forcerange
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"act_{a}") for a in
           ("b1", "c1")]  # fmt: skip
    assert fr[ids[0]].tolist() == [-80.0, 80.0] and fr[ids[1]].tolist() == [-50.0, 0.0]
    assert "drive" not in load_scenario(PAPER).to_dict()
    want = {"model": "hold", "bar_force_limit": 80.0, "cable_force_limit": 50.0}
    assert s.to_dict()["drive"] == want
