"""The independent small-motion model (controllers.model.dynamics) and the dynamic validation.

Every derivative the model takes (complex-step Jacobians, the Hessian, the damping matrix) is
checked against finite differences; the assembled matrices against their physical properties;
the mass table against what MuJoCo compiles; and the modes and step responses against MuJoCo's.
"""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import linear_sum_assignment
from support import ALT_A, ALT_B, SEED, draw_admissible

from controllers.errors import ConfigError, InadmissibleError
from controllers.model import coordinates, dynamics, kinematics, statics
from controllers.model.coordinates import COORDINATES, TENDONS
from controllers.model.dynamics import ServoGains
from controllers.model.inertia import BODY_ANCHORS, MassModel, mass_distribution
from controllers.model.params import Params
from tensegrity_sim.analyses.plant_dynamics import compare_spectra, mujoco_eigenvalues
from tensegrity_sim.analyses.validate_dynamics import BOUNDS, validate_dynamics
from tensegrity_sim.plant.mjcf import ModelOptions, robot_xml
from tensegrity_sim.plant.plant import Plant

Q_T1 = np.array([0.300, 0.260, 0.100, 0.070])  # the issue's configuration [m]


def _perturbed(q: np.ndarray, params: Params, rng: np.random.Generator) -> np.ndarray:
    """Coordinates a few mm away from the equilibrium of q (a generic, non-equilibrium z)."""
    z0, _ = dynamics.equilibrium(q, params)
    return z0 + rng.uniform(-3e-3, 3e-3, size=z0.shape)


def _com_and_axis(z: np.ndarray, params: Params) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every body's centre of mass and unit axis at z (real arithmetic)."""
    bodies = mass_distribution(params)
    out = {}
    for name, (p, u) in coordinates.body_frames(z, params).items():
        c = bodies[name].com
        n = np.array([-u[1], u[0]])
        out[name] = (p + c[0] * u + c[1] * n, u)
    return out


# --- the mass table is what MuJoCo compiles ------------------------------------------------


@pytest.mark.parametrize("p", [Params(), ALT_A], ids=["table1", "alt_a"])
def test_mujoco_bodies_carry_the_mass_table(p):
    """Mass, centre of mass and inertia tensor of every MJCF body equal mass_distribution."""
    m = mujoco.MjModel.from_xml_string(robot_xml(p))
    table = mass_distribution(p)
    assert set(table) == {m.body(i).name for i in range(1, m.nbody)} == set(BODY_ANCHORS)
    for name, b in table.items():
        body = m.body(name)
        assert body.mass[0] == pytest.approx(b.mass, rel=1e-12)
        R = np.zeros(9)
        mujoco.mju_quat2Mat(R, body.iquat)
        R = R.reshape(3, 3)
        tensor = R @ np.diag(body.inertia) @ R.T
        np.testing.assert_allclose(tensor, np.diag(b.inertia), rtol=1e-9, atol=1e-15)
    total = 4 * p.mb + 2 * p.mp + 6 * MassModel().node_mass
    assert float(m.body_mass.sum()) == pytest.approx(total)


def test_mujoco_centres_of_mass_are_the_models(any_params, sample_q):
    """After reset(q) MuJoCo's body centres of mass (xipos) are the model's at z0(q)."""
    plant = Plant(any_params)
    for q in sample_q(any_params, 5):
        plant.reset(q)
        z0, _ = dynamics.equilibrium(q, any_params)
        for name, (com, _) in _com_and_axis(z0, any_params).items():
            x = plant.data.body(name).xipos
            np.testing.assert_allclose([x[0], x[2]], com, atol=1e-9, err_msg=name)


def test_servo_gains_are_the_generators_defaults():
    """ModelOptions takes its servo gains from ServoGains: one statement of the defaults."""
    o, g = ModelOptions(), ServoGains()
    assert (o.kp_bar, o.kp_cable, o.kv_bar, o.kv_cable) == (
        g.kp_bar,
        g.kp_cable,
        g.kv_bar,
        g.kv_cable,
    )


def test_equilibrium_rejects_inadmissible_q(params):
    with pytest.raises(InadmissibleError, match="joint limits"):
        dynamics.equilibrium(np.array([0.1, 0.3, 0.1, 0.07]), params)


def test_mass_model_rejects_non_physical_values():
    """Through the one set of validators: the figure's name, its value and what is allowed."""
    with pytest.raises(ConfigError, match=r"MassModel.node_mass = 0.0 is out of range: .* > 0 kg"):
        MassModel(node_mass=0.0)
    with pytest.raises(ConfigError, match=r"sleeve_share = 1.0 .* in \(0, 1\)"):
        MassModel(sleeve_share=1.0)
    with pytest.raises(ConfigError, match=r"MassModel\.payload = nan"):
        MassModel(payload=math.nan)
    with pytest.raises(ConfigError, match="expected a number"):
        MassModel(rod_radius="5 mm")
    assert MassModel(rail_margin=0, payload=0).payload == 0.0  # margins and payload may be 0
    with pytest.raises(ConfigError, match=r"ServoGains.kp_bar = -1.0 .* >= 0 N/m"):
        ServoGains(kp_bar=-1.0)


def test_capsule_and_box_inertia_by_quadrature():
    """The sleeve's (capsule) and the platform's (box) moments against a Monte Carlo integral."""
    p = Params()
    mm = MassModel()
    rng = np.random.default_rng(SEED)
    ell, r = mm.telescope_length(p), mm.sleeve_radius
    pts = rng.uniform([-r, -r, -r], [ell + r, r, r], size=(400_000, 3))
    inside = (np.hypot(pts[:, 1], pts[:, 2]) <= r) & (pts[:, 0] >= 0) & (pts[:, 0] <= ell)
    for end in (0.0, ell):
        inside |= np.linalg.norm(pts - [end, 0, 0], axis=1) <= r
    x = pts[inside] - [ell / 2, 0, 0]
    b = mass_distribution(p)["bar_b1_sleeve"]
    moments = b.mass * np.array(
        [np.mean(x[:, 1] ** 2 + x[:, 2] ** 2), np.mean(x[:, 0] ** 2 + x[:, 2] ** 2)]
    )
    np.testing.assert_allclose(moments, b.inertia[:2], rtol=0.02)
    plat = mass_distribution(p)["platform"]
    hx, hy, hz = mm.platform_half_width(p), mm.box_half_depth, mm.platform_half_thickness
    assert plat.inertia[1] == pytest.approx(p.mp * (hx**2 + hz**2) / 3)
    assert plat.inertia[0] == pytest.approx(p.mp * (hy**2 + hz**2) / 3)


# --- geometry ---------------------------------------------------------------------------------


def test_equilibrium_geometry_is_the_analytic_one(any_params, sample_q, build_nodes):
    """At z0(q): nodes = kinematics.nodes and an independent construction; lengths = Eqs. 1-2."""
    for q in sample_q(any_params, 10):
        z0, _ = dynamics.equilibrium(q, any_params)
        pts = coordinates.points(z0, any_params)
        ref = kinematics.nodes(q, any_params)._asdict()
        ind = build_nodes(q, any_params)
        for k in ("A1", "B1", "A2", "B2", "A3", "B3", "A4", "B4", "O0", "Ob", "Oc", "Om"):
            np.testing.assert_allclose(pts[k], ref[k], atol=1e-12, err_msg=k)
            np.testing.assert_allclose(pts[k], ind[k], atol=1e-12, err_msg=k)
        ell = coordinates.tendon_lengths(z0, any_params)
        s, a = kinematics.spring_lengths(q, any_params)[[0, 4]]
        halves = [i for i, (n, _, _) in enumerate(TENDONS) if "_bottom_" in n or "_top_" in n]
        b_half = [i for i in halves if TENDONS[i][0].startswith("spring_b")]
        c_half = [i for i in halves if TENDONS[i][0].startswith("spring_c")]
        np.testing.assert_allclose(ell[b_half], s / 2, atol=1e-12)
        np.testing.assert_allclose(ell[c_half], a / 2, atol=1e-12)
        np.testing.assert_allclose(ell[8:10], s, atol=1e-12)
        np.testing.assert_allclose(ell[10:12], q[2:], atol=1e-12)  # cables are coordinates
        np.testing.assert_allclose(
            [math.dist(pts["A1"], pts["B2"]), math.dist(pts["B1"], pts["A2"])], q[:2], atol=1e-12
        )


def test_coordinates_are_what_they_are_named(params, rng):
    """Away from equilibrium too: the cables, bars and free sides are the named coordinates."""
    q = draw_admissible(params, 1)[0]
    z = _perturbed(q, params, rng)
    pts = coordinates.points(z, params)
    named = {
        "rho_b1": math.dist(pts["A1"], pts["B2"]),
        "rho_b2": math.dist(pts["B1"], pts["A2"]),
        "rho_c1": math.dist(pts["A3"], pts["A4"]),
        "rho_c2": math.dist(pts["B3"], pts["B4"]),
        "L_A1B1": math.dist(pts["A1"], pts["B1"]),
        "L_A1A2": math.dist(pts["A1"], pts["A2"]),
        "L_B1B2": math.dist(pts["B1"], pts["B2"]),
        "L_A3B3": math.dist(pts["A3"], pts["B3"]),
        "shift_A1B1": 0.5 * (pts["A1"] + pts["B1"])[0],
    }
    for i, name in enumerate(COORDINATES[:9]):
        assert named[name] == pytest.approx(z[i], abs=1e-12), name
    assert math.dist(pts["A3"], pts["B4"]) == pytest.approx(params.L)  # fixed bars
    assert math.dist(pts["B3"], pts["A4"]) == pytest.approx(params.L)


# --- derivatives against finite differences ----------------------------------------------------


def _fd(fun, z, h=1e-7):
    """Central finite differences of fun (real) at z: (k, 12)."""
    cols = []
    for j in range(len(z)):
        e = np.zeros(len(z))
        e[j] = h
        cols.append((fun(z + e) - fun(z - e)) / (2 * h))
    return np.array(cols).T


def test_body_jacobians_match_finite_differences(any_params, rng):
    """Complex-step Jacobians of every centre of mass and body angle = central differences."""
    q = draw_admissible(any_params, 1)[0]
    z = _perturbed(q, any_params, rng)
    names = list(mass_distribution(any_params))

    def coms(zz):
        f = _com_and_axis(zz, any_params)
        return np.concatenate([f[n][0] for n in names])

    def coms_complex(Z):
        bodies = mass_distribution(any_params)
        fr = coordinates.body_frames(Z, any_params)
        out = []
        for n in names:
            p, u = fr[n]
            c = bodies[n].com
            out.append(p + c[0] * u + c[1] * np.stack([-u[..., 1], u[..., 0]], axis=-1))
        return np.concatenate(out, axis=-1)

    def angles(zz):
        f = _com_and_axis(zz, any_params)
        return np.array([math.atan2(f[n][1][1], f[n][1][0]) for n in names])

    J_cs = coordinates.cs_jacobian(coms_complex, z)
    np.testing.assert_allclose(J_cs, _fd(coms, z), atol=1e-7)
    fr = coordinates.body_frames(z, any_params)
    dU = coordinates.cs_jacobian(
        lambda Z: np.concatenate([coordinates.body_frames(Z, any_params)[n][1] for n in names], -1),
        z,
    )
    w = np.array(
        [coordinates.angle_jacobian(fr[n][1], dU[2 * i : 2 * i + 2]) for i, n in enumerate(names)]
    )
    np.testing.assert_allclose(w, _fd(angles, z), atol=1e-6)


def test_mass_matrix_gives_the_kinetic_energy(any_params, rng):
    """1/2 zd^T M zd = sum 1/2 (m |v_com|^2 + I w^2), velocities by finite differences."""
    q = draw_admissible(any_params, 1)[0]
    z = _perturbed(q, any_params, rng)
    M = dynamics.mass_matrix(z, any_params)
    table = mass_distribution(any_params)
    for _ in range(3):
        zd = rng.normal(size=12) * 0.1
        h = 1e-7
        plus, minus = _com_and_axis(z + h * zd, any_params), _com_and_axis(z - h * zd, any_params)
        T = 0.0
        for name, b in table.items():
            v = (plus[name][0] - minus[name][0]) / (2 * h)
            ang = [math.atan2(f[name][1][1], f[name][1][0]) for f in (plus, minus)]
            w = (ang[0] - ang[1]) / (2 * h)
            T += 0.5 * (b.mass * v @ v + b.inertia[1] * w * w)
        assert 0.5 * zd @ M @ zd == pytest.approx(T, rel=1e-6)


def test_potential_is_eq4_plus_the_rail_shifts(any_params, rng):
    """Springs' energy = U1(q1, q_u1) + U2(q2, q_u2) + 2K (shifts^2), servos' kp/2 (rho - u)^2."""
    for q in draw_admissible(any_params, 5):
        z = _perturbed(q, any_params, rng)
        u = q + rng.uniform(-1e-3, 1e-3, 4)
        g = ServoGains()
        U1 = statics.energy_bar_cross(z[:2], z[4:7], any_params)
        U2 = statics.energy_cable_cross(z[2:4], z[7:8], any_params)
        rails = 2 * any_params.K * np.sum(z[8:] ** 2)
        servo = 0.5 * np.sum(g.kp * (z[:4] - u) ** 2)
        assert dynamics.potential(z, u, any_params) == pytest.approx(U1 + U2 + rails + servo)


def test_gradient_and_hessian_match_finite_differences(any_params, rng):
    """Complex-step gradient = FD of the energy; the Hessian = FD of that gradient."""
    q = draw_admissible(any_params, 1)[0]
    z = _perturbed(q, any_params, rng)
    u = dynamics.equilibrium(q, any_params)[1]
    g = ServoGains()
    grad = dynamics._gradient(z, u, any_params, g)
    fd = _fd(lambda zz: np.array([dynamics.potential(zz, u, any_params)]), z, h=1e-6)[0]
    np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-5)
    H = dynamics.stiffness_matrix(z, u, any_params)
    H_fd = _fd(lambda zz: dynamics._gradient(zz, u, any_params, g), z, h=1e-5)
    np.testing.assert_allclose(H, H_fd, rtol=1e-6, atol=1e-3)


def test_equilibrium_is_stationary(any_params, sample_q):
    """dV/dz vanishes at (z0, u0): the analytic shape with the servos' preload is at rest."""
    for q in sample_q(any_params, 10):
        z0, u0 = dynamics.equilibrium(q, any_params)
        scale = np.abs(statics.tensions(q, any_params).bars).max()
        grad = dynamics._gradient(z0, u0, any_params, ServoGains())
        assert np.abs(grad).max() < 1e-9 * scale


def test_damping_matrix_gives_the_dissipation(any_params, rng):
    """1/2 zd^T C zd = sum 1/2 c_i (dl_i/dt)^2 over the dampers (lengths' rates by FD)."""
    q = draw_admissible(any_params, 1)[0]
    z = _perturbed(q, any_params, rng)
    g = ServoGains()
    C = dynamics.damping_matrix(z, any_params, g)
    c = any_params.damping
    c_springs = [2 * c if ("_bottom_" in n or "_top_" in n) else c for n, _, _ in TENDONS]
    c_act = g.kv + np.array([c, c, 0.0, 0.0])
    for _ in range(3):
        zd = rng.normal(size=12) * 0.1
        h = 1e-7
        rates = (
            coordinates.tendon_lengths(z + h * zd, any_params)
            - coordinates.tendon_lengths(z - h * zd, any_params)
        ) / (2 * h)
        rho_dot = np.concatenate([zd[:2], rates[10:12]])  # bars: coordinates; cables: tendons
        R = 0.5 * np.sum(c_springs * rates[:10] ** 2) + 0.5 * np.sum(c_act * rho_dot**2)
        assert 0.5 * zd @ C @ zd == pytest.approx(R, rel=1e-6)


# --- properties of the assembled model ----------------------------------------------------------


def test_matrices_symmetric_and_definite(any_params, sample_q):
    """M and K symmetric positive definite at every equilibrium, C symmetric PSD, A stable."""
    for q in sample_q(any_params, 15):
        lin = dynamics.linearize(q, any_params)
        for X in (lin.M, lin.K, lin.C_damping):
            np.testing.assert_allclose(X, X.T, atol=1e-9 * np.abs(X).max())
        assert np.linalg.eigvalsh(lin.M).min() > 0
        assert np.linalg.eigvalsh(lin.K).min() > 0
        ev = np.linalg.eigvalsh(lin.C_damping)
        assert ev.min() > -1e-9 * ev.max()
        assert lin.eigenvalues().real.max() < 0


def test_static_gain_follows_the_kinematic_jacobian(any_params, sample_q):
    """At steady state the pose moves by J(q) d rho (Eqs. 8-12) and the output is forward's."""
    for q in sample_q(any_params, 5):
        lin = dynamics.linearize(q, any_params)
        np.testing.assert_allclose(lin.pose0, kinematics.forward(q, any_params), atol=1e-12)
        for i in range(4):
            du = np.zeros(4)
            du[i] = 1e-3
            z_ss = np.linalg.solve(lin.K, lin.B_force @ du)
            pose = lin.C[:, :12] @ z_ss
            J = kinematics.jacobian(q, any_params)
            np.testing.assert_allclose(pose, J @ z_ss[:4], atol=1e-9)
            # and the servo deflects by the change of its load only
            assert abs(z_ss[i] - 1e-3) < 0.05e-3


def test_step_response_is_the_exact_solution(params):
    """LinearModel.step = the matrix-exponential solution (scipy) at sample times."""
    lin = dynamics.linearize(Q_T1, params)
    du = np.array([1e-3, -5e-4, -2e-4, 1e-4])
    r = lin.step(du, 0.3, 1e-3)
    for k in (1, 7, 50, 300):
        t = r.t[k]
        aug = np.zeros((25, 25))
        aug[:24, :24] = lin.A * t
        aug[:24, 24] = lin.B @ du * t
        x = expm(aug)[:24, 24]
        np.testing.assert_allclose(r.pose[k], lin.C @ x, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(r.force[0], lin.force0 + lin.kp * du)  # the servos' jump


def test_greedy_matching_is_optimal_on_separated_spectra(rng):
    """match_modes gives the same pairs as the Hungarian assignment (scipy)."""
    for _ in range(20):
        ref = -rng.uniform(1, 100, 10) + 1j * rng.uniform(-10, 10, 10)
        cand = np.concatenate([ref * (1 + 0.01 * rng.normal(size=10)), -rng.uniform(200, 900, 6)])
        rng.shuffle(cand)
        idx, err = dynamics.match_modes(ref, cand)
        cost = np.abs(cand[None] - ref[:, None]) / np.abs(ref)[:, None]
        rows, cols = linear_sum_assignment(cost)
        np.testing.assert_array_equal(idx[rows], cols)
        np.testing.assert_allclose(err, cost[np.arange(10), idx])


# --- against MuJoCo -------------------------------------------------------------------------


def _mujoco_at_rest(params: Params, q: np.ndarray) -> Plant:
    plant = Plant(params)
    plant.reset(q)
    plant.step(round(3.0 / plant.timestep))
    assert np.abs(plant.data.qvel).max() < 1e-6  # at rest
    return plant


def test_issue_figures_at_the_models_step(params):
    """MuJoCo at 0.5 ms, Table 1, q = (300, 260, 100, 70) mm: the issue's slow modes."""
    plant = _mujoco_at_rest(params, Q_T1)
    s = mujoco_eigenvalues(plant)
    slow = s[np.abs(s) < 100]
    issue = [-3.43 - 9.66j, -3.43 + 9.66j, -10.6, -12.7, -12.9, -13.3, -14.9, -17.2, -20.0, -50.8]
    np.testing.assert_allclose(np.sort_complex(slow), np.sort_complex(issue), atol=0.06)


@pytest.mark.parametrize(
    ("p", "n"), [(Params(), 2), (ALT_A, 1), (ALT_B, 1), (Params(mp=1.0), 1), (Params(K=1000.0), 1)]
)
def test_modes_agree_with_mujoco(p, n):
    """Every mode with |s| < 100 1/s within 2 %, Hungarian matching, MuJoCo at 0.05 ms."""
    qs = np.vstack([Q_T1, draw_admissible(p, n)]) if p == Params() else draw_admissible(p, n)
    for q in qs:
        lin = dynamics.linearize(q, p)
        if np.any(np.abs(lin.force0) >= 200.0):
            continue  # a saturated servo is no spring (validate_dynamics skips these too)
        plant = _mujoco_at_rest(p, q)
        s_mj = mujoco_eigenvalues(plant, plant.timestep / 10)
        s_mod = lin.eigenvalues()
        slow = s_mj[np.abs(s_mj) < BOUNDS["s_max"]]
        cost = np.abs(s_mod[None] - slow[:, None]) / np.abs(slow)[:, None]
        rows, cols = linear_sum_assignment(cost)
        assert cost[rows, cols].max() < BOUNDS["eigenvalue_rel"], (q, slow, s_mod[cols])
        assert (np.abs(s_mod) < 0.9 * BOUNDS["s_max"]).sum() <= len(slow)  # no extra slow mode
        err = compare_spectra(s_mod, s_mj)[2]
        assert err.max() < BOUNDS["eigenvalue_rel"]


def test_validation_command_writes_a_passing_report(tmp_path):
    """`validate --dynamics` on one configuration: exit 0 and the JSON fields."""
    from tensegrity_sim.cli import main

    out = tmp_path / "report.json"
    rc = main(["validate", "--dynamics", "--samples", "1", "--seed", "3", "--quiet",
               "--out", str(out)])  # fmt: skip
    data = json.loads(out.read_text())
    assert rc == 0 and data["passed"]
    (c,) = data["configurations"]
    assert len(c["q"]) == 4 and kinematics.is_admissible(np.array(c["q"]), Params())
    assert len(c["eigenvalues_model"]) == len(c["eigenvalues_mujoco"]) >= 8
    assert all(len(v) == 2 for v in c["eigenvalues_mujoco"])
    assert np.array(c["step_errors"]).shape == (4, 3)
    assert max(c["eigen_errors"]) <= 0.02 and np.max(c["step_errors"]) <= 0.02


def test_validate_out_needs_dynamics(tmp_path, capsys):
    from tensegrity_sim.cli import main

    assert main(["validate", "--out", str(tmp_path / "r.json")]) == 2
    assert "--dynamics" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.parametrize(
    "p", [Params(), Params(mp=1.0), Params(K=1000.0)], ids=["table1", "mp_1kg", "K_1000"]
)
def test_dynamic_validation_30_configurations(p):
    """The full validation, 30 seeded configurations per parameter set.

    Every mode within 2 %. Every step transient within 2 %, or (K = 1000 N/m: one cable step's
    smallest channel) missing it by an error that halves with the step: the plant's own
    nonlinearity, reported as a miss (the command exits non-zero), not a model error.
    """
    r = validate_dynamics(p, samples=30, seed=0, progress=False)
    assert len(r.samples) == 30
    assert not any(s.failure for s in r.samples)
    assert max(s.eigen_errors.max() for s in r.samples) <= BOUNDS["eigenvalue_rel"]
    for s in r.samples:
        missed = s.step_errors > BOUNDS["step_rel"]
        assert np.array_equal(np.any(missed, axis=1), ~np.isnan(s.step_errors_half[:, 0]))
        if missed.any():
            ratio = s.step_errors_half[missed] / s.step_errors[missed]
            assert np.all((ratio > 0.4) & (ratio < 0.6)), (s.q, s.step_errors, ratio)
    assert r.passed() == (r.summary()["step_bound_missed"] == 0)
