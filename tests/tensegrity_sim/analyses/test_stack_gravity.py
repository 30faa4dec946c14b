"""Stacks under gravity, a payload and tool loads: the plant against the loaded model, runs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from support import SEED, stacks

from controllers.model.equilibrium import equilibrium_loaded
from controllers.model.loads import Load, gravity_vector
from tensegrity_sim.analyses.validate_gravity import validate_gravity
from tensegrity_sim.config.path import pose_from_rcm
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.runs.loop import initial_configuration, simulate

ROOT = Path(__file__).resolve().parents[3]
STACKS = stacks()
EVERYTHING = Load(gravity=gravity_vector(), force=(0.1, -0.2), torque=0.01, tissue_stiffness=100.0)


@pytest.mark.parametrize("name", ["cables1", "bars_cables", "cables_bars"])
def test_a_stack_settles_on_its_loaded_equilibrium(name):
    """validate --gravity on a stack (two seeded configurations each; the bundled files' 50:
    docs/design-study.md): the settled plant within 0.01 mm and 0.001 deg of forward_loaded,
    the gravity-free model off by 0.1 mm or more (measured 0.7 to 20 mm)."""
    r = validate_gravity(STACKS[name], samples=2, seed=SEED % 1000, payload=0.05,
                         load=EVERYTHING, progress=False)  # fmt: skip
    assert len(r.q) == 2 and r.passed(), (r.position_error, r.angle_error, r.failures)
    assert (r.sag > 1e-4).all()


def test_a_loaded_stack_starts_at_rest_at_A_and_runs():
    """A stack's scenario with gravity and a payload: the initial q is on the loaded
    self-motion manifold of A (its loaded pose is A to 1e-9), and a short run of
    gravity_aware finishes with its model on every tick."""
    sc = load_scenario(ROOT / "scenarios" / "design_gravity.toml",
                       {"robot.file": "robots/tapered3_stiff.toml",
                        "controller.law": "gravity_aware", "sim.duration": 0.5})  # fmt: skip
    assert sc.has_load()
    q0 = initial_configuration(sc)
    w = sc.path.waypoints[0]
    x0 = pose_from_rcm(w.R0, w.phi, sc.path.rcm, sc.path.convention)
    eq = equilibrium_loaded(q0, sc.params, sc.load(), sc.mass_model())
    assert not eq.problems and np.abs(eq.pose - x0).max() < 1e-9
    log = simulate(sc, progress=False)
    assert log.status == "ok", log.error
    assert log.controller_report["model_fallback_ticks"] == 0


def test_cli_validate_gravity_takes_a_robot_file():
    """tensegrity-sim validate --gravity --params ROBOT.toml runs on a stack (exit 0, PASS)."""
    f = ROOT / "scenarios" / "robots" / "cables_bars.toml"
    r = subprocess.run([sys.executable, "-m", "tensegrity_sim", "validate", "--gravity",
                        "--params", str(f), "--samples", "2", "--quiet"],
                       capture_output=True, text=True, timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "PASS" in r.stdout and "compared 2" in r.stdout
