"""The integration study's grid, cases and report (tensegrity-sim physics-study)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from tensegrity_sim.analyses import physics_cases, physics_runs
from tensegrity_sim.analyses.physics_grid import (
    GRID,
    REFERENCE,
    STEPS,
    PhysicsPoint,
    named_point,
)
from tensegrity_sim.analyses.physics_report import write_report
from tensegrity_sim.analyses.physics_study import CASES, run_cases
from tensegrity_sim.config.physics import NAMED, STABLE_STEP
from tensegrity_sim.plant.tick import ClosedLoop


def test_the_steps_divide_the_control_period_from_4_to_0_125_ms():
    """Every step of the grid is 4 ms / n, from 4 ms down to 0.125 ms, for every integrator."""
    assert max(STEPS) == 4e-3 and min(STEPS) == 0.125e-3
    assert all(abs(4e-3 / dt - round(4e-3 / dt)) < 1e-9 for dt in STEPS)
    assert len(GRID) == 5 * len(STEPS) and REFERENCE.timestep < min(STEPS)


def test_a_point_runs_the_scenario_under_exactly_its_physics():
    """A setting's overrides are the step and every [physics] key; a named setting's are the
    named setting itself, and the scenario's plant gets them."""
    for name in NAMED:
        assert named_point(name).overrides() == NAMED[name]
    pt = PhysicsPoint("discrete", 1e-3, (("closure_timeconst", 2e-4),))
    sc = physics_runs.scenario_of(physics_runs.RUN_CASES["fig3"], "k0", pt, 0.1)
    plant = ClosedLoop(sc).plant
    assert plant.options == pt.options() and sc.controller.k == 0.0 and sc.duration == 0.1


def test_the_stability_case_finds_the_tables_boundary_for_rk4():
    """At a configuration of the paper's path RK4 is stable at its STABLE_STEP and not at
    4 ms / 3 (between them, 1 ms is stable at rest but not in the closed loop)."""
    q = np.array([0.3497, 0.2143, 0.1581, 0.0505])
    rows = physics_cases.stability_case(
        [PhysicsPoint("rk4", STABLE_STEP["rk4"]), PhysicsPoint("rk4", 4e-3 / 3)], q[None]
    )
    assert [r["stable"] for r in rows] == [True, False]


def test_a_run_case_compares_each_setting_with_the_reference_tick_by_tick(monkeypatch):
    """run_case runs the reference first, then each setting; the reference's own row has no
    deviation, a refused setting (beyond its stable step) is a row with the message."""
    monkeypatch.setitem(physics_runs.RUN_CASES, "tiny", physics_runs.RunCase(
        "scenarios/paper_fig3.toml", ("k1e6",), 0.2, "0.2 s of the paper's run"))  # fmt: skip
    ref = PhysicsPoint("implicitfast", 2.5e-4)
    rows = physics_runs.run_case("tiny", [PhysicsPoint("discrete", 1e-3),
                                          PhysicsPoint("euler", 4e-3)], reference=ref)  # fmt: skip
    assert [r["label"] for r in rows] == ["implicitfast 0.25 ms", "discrete 1 ms", "euler 4 ms"]
    assert rows[0]["deviation_max_mm"] == 0.0 and rows[1]["deviation_max_mm"] > 0.0
    assert rows[2]["status"] == "refused" and "stable" in rows[2]["failure"]


def test_the_report_is_written_from_the_case_files_alone(tmp_path):
    """physics.md holds a table per case file present and each error case gets a Pareto
    figure; run_cases refuses an unknown case before running anything."""
    pts = [PhysicsPoint("discrete", 1e-3), PhysicsPoint("implicitfast", 5e-4, name="legacy")]
    rows = physics_cases.modes_case(pts, samples=0)
    (tmp_path / "modes.json").write_text(json.dumps(rows))
    (tmp_path / "cost.json").write_text(json.dumps(physics_cases.cost_case(pts, rounds=2)))
    written = write_report(tmp_path)
    text = (tmp_path / "physics.md").read_text()
    assert "## modes" in text and "## cost" in text and "(**legacy**)" in text
    assert tmp_path / "pareto-modes.png" in written
    with pytest.raises(Exception, match="no such case"):
        run_cases(tmp_path, ["nope"])
    assert list(CASES)[:3] == ["modes", "stability", "cost"]
