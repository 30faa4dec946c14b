"""The Plant: assembly, measurements in the analytic frame, dynamics, checks."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from controllers.model import dynamics, kinematics, statics
from tensegrity_sim import InadmissibleError, Params, Plant, SimulationError
from tensegrity_sim.analyses.validate import ramp_and_settle, sample_admissible, validate
from tensegrity_sim.plant import placement
from tensegrity_sim.plant.mjcf import ModelOptions

SITE_NODE = {"a1": "A1", "b1": "B1", "a2": "A2", "a2_tip": "A2", "b2": "B2", "a3": "A3",
             "b3": "B3", "a4": "A4", "a4_tip": "A4", "b4": "B4", "om": "Om", "ob": "Ob",
             "oc": "Oc", "o0": "O0"}  # fmt: skip
ALT = Params(K=400.0, l0b=0.12, delta_eb=0.16, l0c=0.09, delta_ec=0.11)


@pytest.fixture(scope="module")
def plant():
    return Plant()


def test_reset_places_every_node_at_the_analytic_equilibrium(plant):
    """reset(q) puts all 14 sites where kinematics.nodes says, at 20 random q."""
    p = plant.params
    for q in sample_admissible(p, 20, np.random.default_rng(11)):
        plant.reset(q)
        n = kinematics.nodes(q, p)
        for site, node in SITE_NODE.items():
            xyz = plant.data.site(site).xpos
            assert xyz[1] == 0.0
            np.testing.assert_allclose(xyz[[0, 2]], getattr(n, node), atol=1e-11)
        np.testing.assert_allclose(plant.measured_q(), q, atol=1e-11)
        np.testing.assert_allclose(plant.pose(), kinematics.forward(q, p), atol=1e-11)
        np.testing.assert_allclose(plant.spring_lengths(), kinematics.spring_lengths(q, p),
                                   atol=1e-11)  # fmt: skip


def test_both_placements_agree_at_the_gravity_free_equilibrium(any_params, sample_q):
    """joints_at(q) (Eqs. 1-2) and joints_at_z(z0) (the dynamics coordinates) are the same."""
    p = any_params
    for q in sample_q(p, 10):
        z0, _ = dynamics.equilibrium(q, p)
        a, b = placement.joints_at(q, p), placement.joints_at_z(z0, p)
        assert a.keys() == b.keys()
        np.testing.assert_allclose([b[k] for k in a], [a[k] for k in a], atol=1e-12)


def test_reset_rejects_inadmissible_q(plant):
    """A q outside the joint limits is refused before anything moves, naming the limit."""
    with pytest.raises(InadmissibleError, match="rho_b1"):
        plant.reset([0.1, 0.3, 0.1, 0.1])


def test_pose_convention_phi_counter_clockwise(plant):
    """A longer cable c1 tilts the platform clockwise (phi < 0), exactly as forward() says."""
    q = np.array([0.3, 0.3, 0.12, 0.08])
    plant.reset(q)
    ramp_and_settle(plant, q, ramp_time=0.1, min_settle=2.0)
    phi = plant.pose()[2]
    assert phi < 0
    assert phi == pytest.approx(kinematics.forward(plant.measured_q(), plant.params)[2], abs=1e-6)


def test_settled_pose_matches_forward_of_measured_q():
    """validate(): settled pose within 0.01 mm and 0.001 deg of forward(measured q), cables taut."""
    r = validate(samples=8, seed=123, progress=False)
    assert r.passed(), r
    assert r.position_error.max() < 1e-5 and np.degrees(r.angle_error.max()) < 1e-3


def test_settled_pose_matches_forward_for_other_params():
    """The same bounds hold for a parameter set with other K and free lengths."""
    r = validate(ALT, samples=5, seed=7, progress=False)
    assert r.passed(), r


def test_settled_shape_independent_of_stiffness_and_free_length():
    """Two plants with different K, l0 settle to the same shape for the same q (paper s.2)."""
    q = np.array([0.32, 0.27, 0.11, 0.07])
    out = []
    for p in (Params(), ALT):
        plant = Plant(p)
        plant.reset(np.array([0.35, 0.35, 0.095, 0.095]))
        ramp_and_settle(plant, q)
        qm = plant.measured_q()
        # compare at the same measured q: shift by the analytic sensitivity J (qm - q)
        out.append(plant.pose() - kinematics.jacobian(q, p) @ (qm - q))
    np.testing.assert_allclose(out[0], out[1], atol=2e-6)


def test_cable_tensions_match_statics(plant):
    """Settled cable pulls equal the analytic self-stress T_c rho_cj / a (1e-4 relative)."""
    q = np.array([0.3, 0.35, 0.13, 0.06])
    plant.reset(np.array([0.35, 0.35, 0.095, 0.095]))
    ramp_and_settle(plant, q)
    expected = statics.tensions(plant.measured_q(), plant.params)
    np.testing.assert_allclose(plant.tensions().cables, expected.cables, rtol=1e-4)
    np.testing.assert_allclose(plant.tensions().springs, expected.springs, rtol=1e-4)
    np.testing.assert_allclose(plant.tensions().bars, expected.bars[:2], rtol=1e-3)


def _mechanical_energy(plant: Plant) -> float:
    m, d = plant.model, plant.data
    mujoco.mj_forward(m, d)  # after mj_step, lengths and qM still belong to the previous step
    stretch = d.actuator_length - d.ctrl
    stretch[2:] = np.maximum(stretch[2:], 0.0)  # a cable stores energy only while taut
    servo = 0.5 * np.sum(m.actuator_gainprm[:, 0] * stretch**2)
    return plant.kinetic_energy() + plant.spring_energy() + float(servo)


def _loop_consistent(plant: Plant, v: np.ndarray) -> np.ndarray:
    """Project joint velocities onto those that keep both connect closures shut."""
    m, d = plant.model, plant.data
    rows = []
    for a, b in (("a2_tip", "a2"), ("a4_tip", "a4")):
        ja, jb = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, ja, None, m.site(a).id)
        mujoco.mj_jacSite(m, d, jb, None, m.site(b).id)
        rows += [(ja - jb)[0], (ja - jb)[2]]
    C = np.array(rows)
    return v - np.linalg.pinv(C) @ (C @ v)


def _held_energy_trace(plant: Plant, rng, q, steps: int) -> np.ndarray:
    plant.reset(q)
    plant.data.qvel[:] = _loop_consistent(plant, rng.normal(scale=0.05, size=plant.model.nv))
    E = [_mechanical_energy(plant)]
    for _ in range(steps):
        plant.step()
        E.append(_mechanical_energy(plant))
    return np.array(E)


def test_energy_only_decreases_with_actuators_held():
    """With set-points held, kinetic + spring + servo energy never grows, step after step.

    At the default 0.5 ms step, semi-implicit Euler on the explicit servo stiffness lets the
    energy rise by up to ~0.3 % of what was dissipated over single steps (a discretisation
    effect, docs/paper-notes.md); at 0.25 ms the trace is monotone, which is what this checks.
    """
    plant = Plant(options=ModelOptions(timestep=2.5e-4))
    rng = np.random.default_rng(3)
    for q in sample_admissible(plant.params, 3, rng, margin=0.01):
        E = _held_energy_trace(plant, rng, q, 6000)
        dE = np.diff(E)
        assert E[0] - E[-1] > 0
        assert dE.max() <= 1e-9 * (E[0] - E[-1]), (dE.max(), int(np.argmax(dE)))


def test_step_of_setpoints_settles_without_flipping(plant):
    """20 mm set-point steps in random directions settle on the analytic branch (no flip)."""
    rng = np.random.default_rng(7)
    p = plant.params
    done = 0
    while done < 6:
        q0 = sample_admissible(p, 1, rng, margin=1e-3)[0]
        d = rng.normal(size=4)
        q1 = q0 + 0.02 * d / np.linalg.norm(d)
        if min(q0[2], q0[3]) < 0.05 or not kinematics.is_admissible(q1, p):
            continue
        plant.reset(q0)
        plant.command(q1)
        plant.step(round(5.0 / plant.timestep))  # raises SimulationError on a flip
        e = plant.pose() - kinematics.forward(plant.measured_q(), p)
        assert np.abs(e).max() < 1e-5
        done += 1


def test_branch_flip_is_reported(plant):
    """A mirrored cable cross (platform below its base) raises SimulationError, never silent."""
    q = np.array([0.3, 0.3, 0.1, 0.08])
    plant.reset(q)
    n = kinematics.nodes(q, plant.params)
    ang = lambda v: math.atan2(v[1], v[0])  # noqa: E731
    g1, g2, phi = ang(n.B4 - n.A3), ang(n.A4 - n.B3), ang(n.B4 - n.A4)
    qa = plant.ids.qpos
    plant.data.qpos[qa["hinge_bar_c1"]] = -g1
    plant.data.qpos[qa["hinge_bar_c2"]] = -g2
    plant.data.qpos[qa["hinge_platform"]] = -phi + g1
    mujoco.mj_forward(plant.model, plant.data)
    assert not plant.branch_ok()
    with pytest.raises(SimulationError, match="branch flip"):
        plant.step()


def test_mujoco_warning_is_raised(plant):
    """A non-finite control makes MuJoCo warn; step() turns the warning into an error."""
    plant.reset(np.array([0.3, 0.3, 0.1, 0.1]))
    plant.data.ctrl[0] = np.nan
    # which warning (today mjWARN_BADCTRL) is MuJoCo's detail; that one is raised is ours
    with pytest.raises(SimulationError, match=r"^MuJoCo warning at t = [\d.]+ s: mjWARN_\w+"):
        plant.step()


def test_state_round_trip_reproduces_the_trajectory(plant):
    """get_state/set_state restore the simulation exactly (bitwise identical continuation)."""
    plant.reset(np.array([0.3, 0.3, 0.1, 0.1]))
    plant.command([0.31, 0.29, 0.105, 0.095])
    plant.step(200)
    s = plant.get_state()
    plant.step(300)
    a = plant.pose()
    plant.set_state(s)
    plant.step(300)
    assert np.array_equal(a, plant.pose())


def test_gravity_plant_sags():
    """With gravity the platform settles lower than the gravity-free analytic pose."""
    q = np.array([0.3, 0.3, 0.1, 0.1])
    y = []
    for g in (False, True):
        plant = Plant(gravity=g)
        plant.reset(q)
        ramp_and_settle(plant, q, ramp_time=0.1, min_settle=3.0)
        y.append(plant.pose()[1])
    assert y[1] < y[0] - 1e-3


def test_reset_without_q_reassembles_at_the_measured_lengths():
    """reset() with no q re-assembles the mechanism at rest at the lengths it measures now."""
    plant = Plant()
    plant.reset(np.array([0.31, 0.27, 0.11, 0.08]))
    plant.command(np.array([0.32, 0.27, 0.11, 0.08]))
    plant.step(400)
    q = plant.measured_q()
    plant.reset()
    np.testing.assert_allclose(plant.measured_q(), q, atol=1e-9)
    assert plant.time == 0.0 and plant.kinetic_energy() == 0.0


@pytest.mark.parametrize("integrator", ["euler", "implicitfast", "implicit", "rk4", "discrete"])
def test_a_tick_integrates_as_mj_step_under_every_integrator(integrator):
    """read -> command -> advance(n) is mj_step n times bit for bit, RK4 included (whose
    mj_step2 would integrate with Euler), and advance returns the servo forces at t."""
    q = np.array([0.3, 0.26, 0.1, 0.07])
    a, b = (Plant(options=ModelOptions(integrator=integrator)) for _ in range(2))
    for plant in (a, b):
        plant.reset(q)
    for k in range(50):
        cmd = q + np.array([1e-4 * k, 0.0, -5e-5 * k, 0.0])
        a.read()
        a.command(cmd)
        force = a.advance(4)
        b.command(cmd)
        mujoco.mj_forward(b.model, b.data)
        expected = b.data.actuator_force.tolist()
        mujoco.mj_step(b.model, b.data, 4)
        assert force == expected
    assert np.array_equal(a.get_state(), b.get_state())
