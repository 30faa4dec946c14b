"""The servo forces a ``discrete`` step applies, and the plant reporting them under ramp
drives (``readings.AppliedForces``; docs/integration.md, "Pulls under ramp drives")."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.plant.readings import AppliedForces
from tensegrity_sim.plant.runlog import COLUMNS
from tensegrity_sim.plant.tick import ClosedLoop
from tensegrity_sim.runs.loop import simulate

pytestmark = pytest.mark.skipif(not hasattr(mujoco.mjtIntegrator, "mjINT_DISCRETE"),
                                reason="MuJoCo without the discrete integrator")  # fmt: skip

PAPER = Path(__file__).resolve().parents[3] / "scenarios" / "paper_fig3.toml"
CABLES = ("tension_c1", "tension_c2")
_BODY = """<mujoco><option timestep="0.001" integrator="discrete" gravity="0 0 0"/>
<worldbody><site name="a" pos="-0.1 0 0"/><body><joint name="s" type="slide" axis="1 0 0"/>
<site name="b"/><geom type="sphere" size=".01" mass="0.5" contype="0" conaffinity="0"/>
</body></worldbody><tendon><spatial name="t"><site site="a"/><site site="b"/></spatial></tendon>
<actuator>{}</actuator></mujoco>"""
_SERVOS = {
    "position": '<position tendon="t" kp="1e5" kv="20" {}/>',
    "integrator": '<general tendon="t" dyntype="integrator" gainprm="1e5" biastype="affine" '
    'biasprm="0 -1e5 -20" {}/>',
    "actearly": '<general tendon="t" dyntype="integrator" actearly="true" gainprm="1e5" '
    'biastype="affine" biasprm="0 -1e5 -20" {}/>',
}


@pytest.mark.parametrize("servo", sorted(_SERVOS))
@pytest.mark.parametrize("offset", [-40e-6, -3e-6, 10e-6])  # set-point - length [m]
@pytest.mark.parametrize("v0", [-0.004, 0.004])  # tendon rate [m/s]
def test_applied_forces_is_what_the_discrete_step_applied(servo, offset, v0):
    """On one body moved by a pull-only tendon servo, AppliedForces gives m (v+ - v)/h,
    the only force, with and without activation dynamics, pulling, clamped (slack) or
    pushing past the clamp."""
    m = mujoco.MjModel.from_xml_string(
        _BODY.format(_SERVOS[servo].format('forcelimited="true" forcerange="-200 0"'))
    )
    d = mujoco.MjData(m)
    d.qvel[0] = v0
    mujoco.mj_step1(m, d)
    if m.na:
        d.act[0], d.ctrl[0] = d.actuator_length[0] + offset, 0.005
    else:
        d.ctrl[0] = d.actuator_length[0] + offset
    mujoco.mj_step2(m, d)
    applied = m.body_mass[1] * (d.qvel[0] - v0) / m.opt.timestep  # the tendon runs along x
    assert AppliedForces(m, d)()[0] == pytest.approx(applied, abs=1e-12)
    if d.actuator_force[0] < 0:  # pulling: the step's force is not the state's
        assert abs(applied - d.actuator_force[0]) > 0.05


def _pulls(over: dict, monkeypatch, applied: bool | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Tick times [s] and the logged cable pulls [N], shape (ticks, 2) (``simulate``); with
    ``applied`` set, that report whatever the physics and drives."""
    if applied is not None:
        monkeypatch.setattr(AppliedForces, "wanted", staticmethod(lambda m, drive: applied))
    data = simulate(load_scenario(PAPER, over), progress=False).data
    monkeypatch.undo()
    return data[:, COLUMNS.index("t")], data[:, [COLUMNS.index(c) for c in CABLES]]


RAMP = {"controller.law": "tension_qp", "tension.min_pull": 4.0, "drive.model": "ramp",
        "sim.duration": 3.0}  # fmt: skip
HOLD = {"controller.k": 0.0, "sim.duration": 3.0}
REFERENCE = {"physics.integrator": "rk4", "sim.timestep": 0.000125,
             "physics.closure_timeconst": 0.0005}  # fmt: skip


def test_ramp_pulls_under_standard_are_the_converged_references(monkeypatch):
    """Ramp drives, standard physics (discrete, 1 ms): every reported pull after 1 s is RK4 at
    0.125 ms's within 5e-4 N (measured 1.7e-4 N, seed-free run); the start-of-step servo force
    (the report before) is off by kp rho_dot h, more than 0.01 N."""
    assert ClosedLoop(load_scenario(PAPER, RAMP)).plant.report_applied
    t, ref = _pulls({**REFERENCE, **RAMP}, monkeypatch)
    late = t >= 1.0
    _, pulls = _pulls(RAMP, monkeypatch)
    assert np.abs(pulls[late] - ref[late]).max() < 5e-4
    _, before = _pulls(RAMP, monkeypatch, applied=False)
    assert np.abs(before[late] - ref[late]).max() > 0.01


def test_hold_pulls_under_standard_stay_the_servo_force_of_the_state(monkeypatch):
    """Hold drives, standard physics: the report is the start-of-step servo force, within
    0.02 N of RK4 at 0.125 ms (measured 0.0146 N); the discrete step's applied force (the
    end-of-step one, the other end of the held set-point's force ramp) is further off."""
    assert not ClosedLoop(load_scenario(PAPER, HOLD)).plant.report_applied
    t, ref = _pulls({**REFERENCE, **HOLD}, monkeypatch)
    late = t >= 1.0
    _, pulls = _pulls(HOLD, monkeypatch)
    _, applied = _pulls(HOLD, monkeypatch, applied=True)
    off = np.abs(pulls[late] - ref[late]).max()
    assert off < 0.02
    assert np.abs(applied[late] - ref[late]).max() > 2 * off  # measured: 0.688 N
