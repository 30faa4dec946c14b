"""Fixtures of the command-line tests."""

from __future__ import annotations

import pytest

from tensegrity_sim.analyses import physics_study


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if anything starts simulating (a run, a batch, a validation, a map, a
    study's case or the plant's physics)."""

    def reached(*_a, **_k):
        raise AssertionError("simulated although the input is bad")

    monkeypatch.setattr("tensegrity_sim.runs.loop.simulate", reached)
    monkeypatch.setattr("tensegrity_sim.runs.batch.run_points", reached)
    monkeypatch.setattr("tensegrity_sim.plant.plant.Plant.advance", reached)
    monkeypatch.setattr("tensegrity_sim.analyses.validate.validate", reached)
    monkeypatch.setattr("tensegrity_sim.analyses.validate_dynamics.validate_dynamics", reached)
    monkeypatch.setattr("tensegrity_sim.analyses.validate_gravity.validate_gravity", reached)
    monkeypatch.setattr("tensegrity_sim.analyses.compliance.compliance_map", reached)
    for name in physics_study.CASES:
        monkeypatch.setitem(physics_study.CASES, name, reached)
