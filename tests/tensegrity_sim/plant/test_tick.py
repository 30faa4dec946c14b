"""The control tick (Plant.read/command/advance, tick.ClosedLoop) and the named run log."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from controllers.errors import ConfigError, TensegrityError
from tensegrity_sim import Plant
from tensegrity_sim.analyses.validate import ramp_and_settle
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.plant.runlog import COLUMNS, DERIVED, GROUPS, LOGGED, column, group
from tensegrity_sim.plant.tick import ClosedLoop
from tensegrity_sim.runs.loop import build_controller, initial_configuration, simulate

PAPER = Path(__file__).resolve().parents[3] / "scenarios" / "paper_fig3.toml"
SHORT = {"sim.duration": 1.0}
Q = np.array([0.3, 0.3, 0.1, 0.1])


def _drive(loop: ClosedLoop, controller, ticks: int) -> list:
    """Ticks of a loop driven the way an environment would: observe, act, step."""
    records = []
    for _ in range(ticks):
        obs = loop.observe()
        r = obs.reading
        records.append(loop.step(controller.velocity_list(r.q, obs.feedback, *obs.ref[:2])))
    return records


# --- the run log's names -------------------------------------------------------------------
def test_groups_partition_the_columns_in_file_order():
    """LOGGED then DERIVED are the groups in order; they cover COLUMNS once, contiguously."""
    assert tuple(GROUPS) == LOGGED + DERIVED
    assert tuple(c for g in GROUPS.values() for c in g) == COLUMNS
    assert len(set(COLUMNS)) == len(COLUMNS)
    D = np.arange(3 * len(COLUMNS), dtype=float).reshape(3, len(COLUMNS))
    for name, cols in GROUPS.items():
        want = D[:, [COLUMNS.index(c) for c in cols]]
        assert np.array_equal(group(D, name), want)
        for c in cols:
            assert np.array_equal(column(D, c), D[:, COLUMNS.index(c)])


def test_logged_row_holds_the_records_named_fields():
    """Each logged row is its tick's record, field by field (the pose, q, cmd... groups)."""
    s = load_scenario(PAPER, SHORT)
    loop = ClosedLoop(s, log=True)
    loop.reset(initial_configuration(s))
    records = _drive(loop, build_controller(s), 20)
    D = loop.log.data()
    assert loop.log.rows == 20 and D.shape == (20, len(COLUMNS))
    for i, rec in enumerate(records):
        obs = rec.obs
        assert column(D, "t")[i] == obs.reading.t
        assert tuple(group(D, "pose")[i]) == obs.reading.pose
        assert tuple(group(D, "q")[i]) == obs.reading.q
        assert tuple(group(D, "ref")[i]) == obs.ref.x and column(D, "R0_ref")[i] == obs.ref.R0
        assert tuple(group(D, "feedback")[i]) == tuple(obs.feedback)
        assert list(group(D, "cmd")[i]) == rec.cmd and list(group(D, "qdot")[i]) == rec.qdot
        assert list(group(D, "sat")[i]) == rec.sat
        assert list(loop.log.actuator_force[i]) == rec.actuator_force


# --- one tick, one definition -----------------------------------------------------------------
def test_an_environment_driving_the_loop_reproduces_the_run():
    """Observe/step by hand with the scenario's controller gives the run's rows exactly."""
    s = load_scenario(PAPER, {"sim.duration": 0.5, "feedback.kind": "pose",
                              "feedback.noise_position": 1e-4})  # fmt: skip
    run = simulate(s, progress=False)
    loop = ClosedLoop(s)
    obs = loop.reset(initial_configuration(s))
    assert obs.reading.t == 0.0 and loop.ticks == len(run.data)
    records = _drive(loop, build_controller(s), loop.ticks)
    assert all(r.error is None for r in records)
    assert np.array_equal([r.obs.reading.pose for r in records], run.group("pose"))
    assert np.array_equal([r.obs.feedback for r in records], run.group("feedback"))
    assert np.array_equal([r.cmd for r in records], run.group("cmd"))
    assert np.array_equal([r.obs.reading.t for r in records], run.column("t"))


def test_logged_readings_are_the_plants_readings_of_the_replayed_state():
    """Putting states.npy row i into a Plant gives the logged pose, q and springs of row i."""
    s = load_scenario(PAPER, SHORT)
    run = simulate(s, progress=False)
    plant = Plant(s.params, ClosedLoop(s).plant.options)
    for i in range(0, len(run.states), 25):
        plant.data.time = run.states[i, 0]
        plant.data.qpos[:] = run.states[i, 1:]
        plant.forward()
        assert np.array_equal(plant.pose(), run.group("pose")[i])
        assert np.array_equal(plant.measured_q(), run.group("q")[i])
        assert np.array_equal(plant.spring_lengths(), run.group("spring")[i])
        r = plant.read()
        assert r.t == run.column("t")[i]
        assert r.pose == tuple(run.group("pose")[i]) and r.q == tuple(run.group("q")[i])


def test_observation_is_measured_once_per_tick():
    """observe() twice at one t is the same object (the noise is drawn once); step moves on."""
    s = load_scenario(PAPER, {**SHORT, "feedback.kind": "pose", "feedback.noise_angle": 1e-3})
    loop = ClosedLoop(s)
    a = loop.reset(initial_configuration(s))
    assert loop.observe() is a
    rec = loop.step([0.0, 0.0, 0.0, 0.0])
    assert rec.obs is a and rec.error is None
    b = loop.observe()
    assert b.reading.t == pytest.approx(loop.dt, rel=1e-12) and b.feedback != a.feedback
    assert loop.cmd == rec.cmd


def test_validate_settles_through_the_ticks_advance():
    """ramp_and_settle moves the physics only through Plant.advance (every step counted)."""
    plant = Plant()
    plant.reset(Q)
    steps = []
    advance = plant.advance

    def counted(n=1, **kw):
        steps.append(n)
        return advance(n, **kw)

    plant.advance = counted
    plant.step = None  # the old way of stepping is not used
    target = Q + np.array([0.01, -0.01, 0.005, 0.0])
    ramp_and_settle(plant, target, ramp_time=0.1, min_settle=0.5)
    assert sum(steps) == round(plant.time / plant.timestep) > 0
    np.testing.assert_array_equal(plant.pose(), np.array(plant.read().pose))


# --- the plant's tick primitives --------------------------------------------------------------
def test_advance_is_steps_integration_and_returns_the_forces_at_t():
    """read/command/advance(n) reach the state of command/step(n) bit for bit; the forces it
    returns are the servo forces of the state at t under the new command (mj_forward's)."""
    a, b = Plant(), Plant()
    cmd = [0.31, 0.29, 0.105, 0.095]
    for p in (a, b):
        p.reset(Q)
    r = a.read()
    assert r.q == tuple(b.measured_q()) and r.pose == tuple(b.pose())
    a.command(cmd)
    b.command(cmd)
    b.forward()
    force_at_t = b.data.actuator_force.tolist()
    assert a.advance(8) == force_at_t
    b.step(8)
    assert np.array_equal(a.get_state(), b.get_state())
    assert a.read().pose == tuple(b.pose())


def test_advance_needs_at_least_one_step():
    with pytest.raises(ConfigError, match="n = 0"):
        Plant().advance(0)


def test_record_copies_positions_and_tendon_lengths():
    """record() writes [qpos, ten_length] of the current state at the given byte offset."""
    p = Plant()
    p.reset(Q)
    p.read()
    m = p.model
    row = m.nq + m.ntendon
    buf = np.zeros((2, row))
    p.record(memoryview(buf).cast("B"), row * buf.itemsize)
    assert np.array_equal(buf[1], np.concatenate([p.data.qpos, p.data.ten_length]))
    assert not buf[0].any()


def test_a_logging_loop_refuses_more_ticks_than_its_log_holds():
    s = load_scenario(PAPER, {"sim.duration": 0.008})  # ticks at 0, 4 and 8 ms
    loop = ClosedLoop(s, log=True)
    loop.reset(initial_configuration(s))
    for _ in range(loop.ticks):
        loop.step([0.0, 0.0, 0.0, 0.0])
    with pytest.raises(TensegrityError, match="holds 3 ticks"):
        loop.step([0.0, 0.0, 0.0, 0.0])
    loop.reset(initial_configuration(s))
    assert loop.log.rows == 0 and loop.step([0.0] * 4).error is None


def test_non_finite_command_stops_the_tick_without_stepping():
    """A NaN qdot: the record says so, nothing is applied, the state stays at t."""
    s = load_scenario(PAPER, SHORT)
    loop = ClosedLoop(s, log=True)
    loop.reset(initial_configuration(s))
    rec = loop.step([math.nan, 0.0, 0.0, 0.0])
    assert rec.error.startswith("non-finite command at t = 0.0000 s")
    assert rec.actuator_force == [0.0] * 4 and loop.plant.time == 0.0
    assert loop.log.rows == 1 and math.isnan(group(loop.log.data(), "cmd")[0, 0])


def test_divergence_is_returned_in_the_record():
    """An unstable gain flips the mechanism: step() returns the error instead of raising, and
    the run's log ends on the same tick."""
    s = load_scenario(PAPER, {"controller.units": "si", "controller.P": [1000.0, 1000.0, 1000.0],
                              "sim.duration": 5.0})  # fmt: skip
    loop = ClosedLoop(s)
    loop.reset(initial_configuration(s))
    records = _drive(loop, build_controller(s), loop.ticks)
    failed = [i for i, r in enumerate(records) if r.error is not None]
    assert failed and "branch flip" in records[failed[0]].error
    run = simulate(s, progress=False)
    assert run.status == "failed" and run.error == records[failed[0]].error
    assert len(run.data) == failed[0] + 1
