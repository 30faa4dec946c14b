"""Gravity, payload and tool loads: the loaded equilibrium, its Jacobian, the plant against it."""

from __future__ import annotations

import contextlib
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from support import PARAM_SETS, SEED, draw_admissible, loaded_equilibria

from controllers.errors import ConfigError
from controllers.laws.gravity_aware import GravityAwareController
from controllers.laws.redundancy import GradientProjectionController
from controllers.model import dynamics, kinematics
from controllers.model.equilibrium import (
    NoEquilibriumError,
    equilibrium_loaded,
    forward_loaded,
    jacobian_from,
    jacobian_loaded,
)
from controllers.model.inertia import MassModel, mass_distribution
from controllers.model.loads import GRAVITY, Load, gravity_vector
from controllers.model.params import Params
from controllers.model.potential import loaded_potential
from tensegrity_sim.analyses.validate_gravity import tissue_anchor, validate_gravity
from tensegrity_sim.config.scenario import load_scenario, scenario_from_dict
from tensegrity_sim.plant.plant import Plant

ROOT = Path(__file__).resolve().parents[3]
G = Load(gravity=gravity_vector())
EVERYTHING = Load(gravity=gravity_vector(), force=(0.5, -1.0), torque=0.02, tissue_stiffness=300.0)


def _admissible_loaded(params, load, mass, n, seed=SEED):
    """Seeded configurations whose loaded equilibrium is admissible (first n found)."""
    out = loaded_equilibria(params, load, mass, n, seed)
    assert len(out) == n
    return out


@pytest.mark.parametrize("name", list(PARAM_SETS))
def test_no_load_is_the_papers_model(name):
    p = PARAM_SETS[name]
    for q in draw_admissible(p, 5):
        eq = equilibrium_loaded(q, p, Load())
        assert np.abs(eq.pose - kinematics.forward(q, p)).max() < 1e-12
        J = jacobian_from(eq, p)
        assert np.abs(J - kinematics.jacobian(q, p)).max() < 1e-8 * np.abs(J).max()


def test_no_load_tensions_are_the_statics():
    from controllers.model import statics

    p = Params()
    for q in draw_admissible(p, 5):
        eq = equilibrium_loaded(q, p, Load())
        assert np.allclose(eq.actuator_tensions, -statics.potential_energy_gradient(q, p),
                           atol=1e-6)  # fmt: skip


@pytest.mark.parametrize("payload", [0.0, 0.4])
def test_loaded_equilibrium_is_a_strict_minimum(payload):
    p, m = Params(), MassModel(payload=payload)
    for _, eq in _admissible_loaded(p, EVERYTHING, m, 3):
        assert eq.stable and eq.min_eigenvalue > 0
        # the passive gradient vanishes: central differences of the potential itself
        h = 1e-6
        for j in range(4, 12):
            e = np.zeros(12)
            e[j] = h
            d = (loaded_potential(eq.z + e, p, EVERYTHING, m)
                 - loaded_potential(eq.z - e, p, EVERYTHING, m)) / (2 * h)  # fmt: skip
            assert abs(d) < 1e-6
        # and every small move of the passive coordinates raises it
        rng = np.random.default_rng(SEED)
        V0 = loaded_potential(eq.z, p, EVERYTHING, m)
        for _ in range(5):
            dz = np.zeros(12)
            dz[4:] = rng.normal(size=8) * 1e-4
            assert loaded_potential(eq.z + dz, p, EVERYTHING, m) > V0


def test_gravity_potential_is_the_mass_table_weight():
    """The gravity term weighs the whole mass table, the payload included."""
    p, m = Params(), MassModel(payload=0.3)
    q = draw_admissible(p, 1)[0]
    z0, _ = dynamics.equilibrium(q, p)
    lift = Load(gravity=(0.0, -GRAVITY))
    total = sum(b.mass for b in mass_distribution(p, m).values())
    assert math.isclose(total, 4 * p.mb + 2 * p.mp + 6 * 0.01 + 0.3)
    # a shift of A1B1 along the base rail moves every body but the two base nodes sideways,
    # so with gravity along x the potential's derivative is -(moving mass) g
    side = Load(gravity=(GRAVITY, 0.0))
    h = 1e-6
    e = np.zeros(12)
    e[8] = h
    d_side = (loaded_potential(z0 + e, p, side, m) - loaded_potential(z0 - e, p, side, m)) / (2 * h)
    d_none = (loaded_potential(z0 + e, p, Load(), m)
              - loaded_potential(z0 - e, p, Load(), m)) / (2 * h)  # fmt: skip
    assert math.isclose(d_side - d_none, -total * GRAVITY, rel_tol=1e-6)
    assert lift.has_gravity and not Load().has_gravity


@pytest.mark.parametrize("name", ["table1", "alt_a"])
def test_jacobian_loaded_matches_finite_differences(name):
    p, m = PARAM_SETS[name], MassModel(payload=0.2)
    for q, eq in _admissible_loaded(p, EVERYTHING, m, 3):
        J = jacobian_from(eq, p)
        h = 1e-6
        Jf = np.zeros((3, 4))
        for j in range(4):
            d = np.zeros(4)
            d[j] = h
            Jf[:, j] = (forward_loaded(q + d, p, EVERYTHING, m, eq.z)
                        - forward_loaded(q - d, p, EVERYTHING, m, eq.z)) / (2 * h)  # fmt: skip
        assert np.abs(J - Jf).max() < 1e-6 * np.abs(J).max()
        assert np.allclose(jacobian_loaded(q, p, EVERYTHING, m), J, atol=1e-9)


def test_chord_steps_give_the_same_equilibrium():
    p, m = Params(), MassModel(payload=0.5)
    (q, eq), = _admissible_loaded(p, G, m, 1)  # fmt: skip
    q2 = q + 2e-4
    full = equilibrium_loaded(q2, p, G, m)
    chord = equilibrium_loaded(q2, p, G, m, eq.z, hessian=eq.hessian)
    assert np.abs(full.pose - chord.pose).max() < 1e-11


def test_gravity_makes_cables_slack_somewhere():
    """The admissible set shrinks: some configurations admissible without gravity are not,
    and with soft springs (alt_b, K = 100 N/m) none of those drawn is."""
    p, m = Params(), MassModel(payload=0.5)
    bad = 0
    for q in draw_admissible(p, 20):
        try:
            bad += bool(equilibrium_loaded(q, p, G, m).problems)
        except NoEquilibriumError:
            bad += 1
    assert 0 < bad < 20
    for q in draw_admissible(PARAM_SETS["alt_b"], 5):
        with contextlib.suppress(NoEquilibriumError):
            assert equilibrium_loaded(q, PARAM_SETS["alt_b"], G, m).problems


def test_load_values_are_checked():
    with pytest.raises(ConfigError, match="tissue_stiffness"):
        Load(tissue_stiffness=-1.0)
    with pytest.raises(ConfigError, match="force"):
        Load(force=(1.0,))
    with pytest.raises(ConfigError, match="payload"):
        MassModel(payload=-0.1)
    assert gravity_vector() == (0.0, -GRAVITY)


def test_plant_writes_payload_gravity_and_loads():
    p = Params()
    plain = Plant(p)
    assert "payload" not in plain.xml and "tissue" not in plain.xml
    ld = Load(gravity=gravity_vector(0.3), force=(1.0, 2.0), torque=0.1, tissue_stiffness=50.0)
    plant = Plant(p, mass=MassModel(payload=0.25), load=ld)
    m = plant.model
    b = m.body("payload").id
    assert math.isclose(m.body_mass[b], 0.25)
    assert np.allclose(m.opt.gravity, [GRAVITY * math.cos(0.3), 0, GRAVITY * math.sin(0.3)])
    assert np.allclose(plant.data.xfrc_applied[b], [1.0, 0, 2.0, 0, -0.1, 0])
    assert np.allclose(plant.data.xipos[b], plant.data.site_xpos[plant.ids.om])
    t = m.tendon("tissue").id
    assert m.tendon_stiffness[t] == 50.0 and m.tendon_lengthspring[t, 0] == 0.0


@pytest.mark.parametrize("name", ["table1", "alt_a"])  # alt_b (K = 100 N/m) sags to slack
def test_loaded_reset_is_at_rest(name):
    p, m = PARAM_SETS[name], MassModel(payload=0.3)
    (q, eq), = _admissible_loaded(p, G, m, 1)  # fmt: skip
    plant = Plant(p, mass=m, load=G)
    plant.reset(q)
    assert np.abs(plant.pose() - eq.pose).max() < 1e-9
    plant.step(400)
    assert np.abs(plant.pose() - eq.pose).max() < 1e-5


def test_plant_settles_on_forward_loaded():
    """A few configurations of validate --gravity (the >= 50 per set: the slow test)."""
    r = validate_gravity(Params(), samples=2, seed=SEED % 1000, payload=0.3, load=EVERYTHING,
                         progress=False)  # fmt: skip
    assert r.passed(), (r.position_error, r.angle_error, r.failures)
    assert (r.sag > 1e-3).all()  # the gravity-free model misses millimetres


def test_tissue_anchor_is_beside_the_tool_axis():
    p = Params()
    q = draw_admissible(p, 1)[0]
    x, y, phi = kinematics.forward(q, p)
    a = np.array(tissue_anchor(q, p)) - (x, y)
    n = np.array([-math.sin(phi), math.cos(phi)])
    assert math.isclose(a @ n, 0.2) and math.isclose(abs(n[0] * a[1] - n[1] * a[0]), 0.005)


def test_gravity_aware_law_without_load_is_eq14():
    p = Params()
    q = draw_admissible(p, 1)[0]
    x = kinematics.forward(q, p)
    ref = x + np.array([1e-3, -2e-3, 0.01])
    a = GravityAwareController(p).velocity_list(q.tolist(), x.tolist(), ref.tolist())
    b = GradientProjectionController(p).velocity_list(q.tolist(), x.tolist(), ref.tolist())
    assert np.allclose(a, b, rtol=1e-7, atol=1e-12)


def test_load_section_defaults_keep_the_papers_hash():
    s = load_scenario(ROOT / "scenarios" / "paper_fig3.toml")
    d = s.to_dict()
    assert "load" not in d and not s.has_load()
    d["load"] = {"payload": 0.0, "force": [0.0, 0.0]}
    assert scenario_from_dict(d, "x.toml").hash() == s.hash()
    d["load"] = {"payload": 0.5}
    s2 = scenario_from_dict(d, "x.toml")
    assert s2.hash() != s.hash() and s2.to_dict()["load"]["payload"] == 0.5
    d["load"] = {"payload": -1.0}
    with pytest.raises(ConfigError, match=r"load\.payload"):
        scenario_from_dict(d, "x.toml")
    d["load"] = {"tissue": 1.0}
    with pytest.raises(ConfigError, match=r"load\.tissue"):
        scenario_from_dict(d, "x.toml")


@pytest.fixture
def gravity_law():
    """The plug-in law registered for the test only (other tests see the built-in laws)."""
    from controllers.laws.gravity_aware import register
    from controllers.laws.registry import unregister_law

    register()
    yield
    unregister_law("gravity_aware")


def test_study_scenarios_load(gravity_law):
    for f in ("gravity_study", "gravity_payload_025", "gravity_payload_05", "gravity_tissue"):
        s = load_scenario(ROOT / "scenarios" / f"{f}.toml")
        assert s.has_load() and s.load().gravity == (0.0, -GRAVITY)
        tension = ["tension_qp", "tension_qp_hold"] if f == "gravity_tissue" else []
        assert [v.name for v in s.variants] == ["no_gravity", "free_model", "aware_model",
                                                "pose_feedback", *tension]  # fmt: skip


def test_cli_validate_gravity_exit_code():
    cmd = [sys.executable, "-m", "tensegrity_sim", "validate", "--gravity", "--samples", "1",
           "--payload", "0.1", "--quiet"]  # fmt: skip
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "PASS" in r.stdout and "position error" in r.stdout


@pytest.mark.slow
@pytest.mark.parametrize("robot", [None, "heavy_platform", "stiff_springs"])
@pytest.mark.parametrize("payload", [0.0, 0.5])
def test_validate_gravity_50_samples(robot, payload):
    from tensegrity_sim.cli.common import load_params_arg

    path = None if robot is None else str(ROOT / "scenarios" / "robots" / f"{robot}.toml")
    r = validate_gravity(load_params_arg(path), samples=50, payload=payload, progress=False)
    assert len(r.q) == 50 and r.passed(), (r.failures, r.position_error.max())


def test_compliance_is_the_loaded_models_response():
    """Rigid servos: C = d pose / d wrench of equilibrium_loaded (central differences)."""
    from controllers.model.equilibrium import compliance

    p, m = Params(), MassModel(payload=0.2)
    ((q, eq),) = _admissible_loaded(p, G, m, 1)
    C = compliance(eq, p, kp=np.full(4, np.inf)).compliance
    h = (1e-3, 1e-3, 1e-4)
    for k in range(3):
        w = np.zeros(3)
        w[k] = h[k]
        up = Load(gravity=G.gravity, force=(w[0], w[1]), torque=w[2])
        dn = Load(gravity=G.gravity, force=(-w[0], -w[1]), torque=-w[2])
        d = (forward_loaded(q, p, up, m, eq.z) - forward_loaded(q, p, dn, m, eq.z)) / (2 * h[k])
        assert np.allclose(d, C[:, k], rtol=1e-4, atol=1e-9 * np.abs(C).max())
    c_servo = compliance(eq, p)
    assert np.allclose(c_servo.stiffness @ c_servo.compliance, np.eye(3), atol=1e-8)
    assert (np.linalg.eigvalsh(c_servo.compliance) > 0).all()


def test_compliance_matches_the_plant():
    """1 N at O_m in the plant (settled at the unpushed set-points) moves O_m as C says (3 %)."""
    from controllers.model.equilibrium import compliance

    p, m = Params(), MassModel(payload=0.2)
    ((q, eq),) = _admissible_loaded(p, G, m, 1)
    C = compliance(eq, p).compliance
    base = Plant(p, mass=m, load=G)
    base.reset(q)
    ctrl, pose0 = base.data.ctrl.copy(), base.pose()
    plant = Plant(p, mass=m, load=Load(gravity=G.gravity, force=(1.0, 0.0)))
    plant.reset(q)  # near the pushed equilibrium; then the unpushed set-points
    plant.data.ctrl[:] = ctrl
    plant.step(16000)  # 8 s: the slowest mode decays by e^-27
    d = plant.pose() - pose0
    assert np.allclose(d, C[:, 0], rtol=0.03, atol=0.03 * np.abs(C[:, 0]).max())
