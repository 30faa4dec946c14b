"""Global redundancy resolution (tensegrity_sim.preparation.global_plan) and the plan-tracking
controller (controllers.laws.planned, registered as "global_plan").

The DP is checked against brute force on a small problem, against the pointwise optimum of
``ik.self_motion_optimum`` (a lower bound of every path) and against the trajectories of Eqs.
13-14 in a kinematic closed loop; the controller against a numpy reference and in closed
loops with the MuJoCo plant.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from support import si_settings

from controllers.errors import ConfigError, InadmissibleError
from controllers.laws.costs import JointLimitCost
from controllers.laws.ik import self_motion_optimum
from controllers.laws.planned import PlannedController, PlanSettings
from controllers.laws.redundancy import CONTROLLERS, make_controller
from controllers.model import kinematics
from controllers.model.params import Params
from tensegrity_sim.config.path import RcmPath, Waypoint
from tensegrity_sim.config.reachability import joint_margin
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.preparation.global_plan import (
    cost_integral,
    plan_path,
    plan_scenario,
    planned_controller_settings,
)
from tensegrity_sim.runs.loop import initial_configuration

SEED = 29_2021  # every random draw in this module derives from this
P = Params()
PAPER = "scenarios/paper_fig3.toml"
NORMAL = "scenarios/fig3_normal_tool.toml"
DEG = math.pi / 180


@pytest.fixture(scope="module")
def paper_path() -> RcmPath:
    """The paper's path ABCDEA (convention 'paper')."""
    return load_scenario(PAPER).path


@pytest.fixture(scope="module")
def normal_path() -> RcmPath:
    """The same path with the tool along the platform normal."""
    return load_scenario(NORMAL).path


@pytest.fixture(scope="module")
def paper_plan(paper_path):
    """h_a-optimal plan of the paper path, 0.5 s samples."""
    return plan_path(paper_path, P, "joint_limits", dt=0.5)


def kinematic_loop(ctl, path: RcmPath, q0, dt: float, t_end: float):
    """The closed loop on the analytic model: x = forward(q), q += qdot dt clipped to the
    joint box (loop.simulate's integration without the plant). Returns t, q, clipped ticks."""
    q = [float(v) for v in q0]
    lo, hi = P.q_min, P.q_max
    ts, Q, clipped = [], [], 0
    set_time = getattr(ctl, "set_time", None)
    for k in range(round(t_end / dt) + 1):
        t = k * dt
        ref = path.reference(t)
        x = kinematics.forward_terms(*q, P.L, P.lp, math)
        if set_time is not None:
            set_time(t)
        qd = ctl.velocity_list(q, x, ref.x, ref.xdot)
        ts.append(t)
        Q.append(list(q))
        new = [min(max(a + b * dt, lo_), hi_) for a, b, lo_, hi_ in zip(q, qd, lo, hi,
               strict=True)]  # fmt: skip
        clipped += any(c != a + b * dt for a, b, c in zip(q, qd, new, strict=True))
        q = new
    return np.array(ts), np.array(Q), clipped


# --- the plan ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("scen", "margin"), [(PAPER, 0.0), (NORMAL, 2e-3)], ids=["paper", "normal-2mm"]
)
def test_plan_is_admissible_and_reaches_every_pose(scen, margin):
    """Every sample of the plan is admissible, keeps the required joint margin, and reaches
    the path's pose exactly: forward(q*(t_k)) = x*(t_k) to 1e-9."""
    path = load_scenario(scen).path
    plan = plan_path(path, P, "joint_limits", dt=0.5, margin=margin)
    assert kinematics.is_admissible(plan.q, P).all()
    assert joint_margin(plan.q, P).min() >= margin - 1e-15
    assert plan.min_margin == pytest.approx(joint_margin(plan.q, P).min())
    for tk, qk in zip(plan.t, plan.q, strict=True):
        np.testing.assert_allclose(kinematics.forward(qk, P), path.reference(tk).x, atol=1e-9)
    np.testing.assert_allclose(plan.qdot, np.gradient(plan.q, plan.t, axis=0), rtol=1e-12)


def test_plan_respects_the_joint_speed_bound_on_the_self_motion(normal_path):
    """With qdot_max = 1 mm/s, the self-motion between consecutive samples, recomputed from
    the closed-form manifold, moves no joint faster than 1 mm/s."""
    plan = plan_path(normal_path, P, "joint_limits", dt=0.5, qdot_max=1e-3)
    for k in range(1, len(plan.t)):
        q_prev_a = kinematics.inverse(plan.x[k], plan.a[k - 1], P)
        dt = plan.t[k] - plan.t[k - 1]
        assert np.max(np.abs(plan.q[k] - q_prev_a)) <= 1e-3 * dt * (1 + 1e-9)
    assert plan.max_self_motion_speed <= 1e-3 * (1 + 1e-9)


def test_uniform_a_rate_bound_is_respected(normal_path):
    """With a uniform bound adot_max, |a_k - a_(k-1)| <= adot_max dt at every sample."""
    plan = plan_path(normal_path, P, "joint_limits", dt=0.5, adot_max=1e-3)
    assert np.all(np.abs(np.diff(plan.a)) <= 1e-3 * np.diff(plan.t) * (1 + 1e-9))
    assert plan.max_adot <= 1e-3 * (1 + 1e-9) and math.isnan(plan.qdot_max)


def test_binding_rate_bound_costs_more_than_the_pointwise_optimum(normal_path):
    """A loose speed bound reaches the pointwise optimum; a tight one (1 mm/s) cannot follow
    it and pays more, while staying feasible (the DP trades cost for rate)."""
    loose = plan_path(normal_path, P, "joint_limits", dt=0.5, qdot_max=0.02)
    tight = plan_path(normal_path, P, "joint_limits", dt=0.5, qdot_max=1e-3)
    assert loose.cost_integral == pytest.approx(loose.pointwise_integral, rel=1e-12)
    assert tight.cost_integral > tight.pointwise_integral * 1.005
    assert loose.cost_integral < tight.cost_integral


@pytest.mark.parametrize("rule", ["qdot_max", "adot_max"])
def test_dp_equals_brute_force_on_a_small_problem(paper_path, rule):
    """On 5 samples x a 41-point grid, the DP (no refinement) returns the minimum over every
    admissible index sequence that respects the rate bound, found by enumeration."""
    kw = {"qdot_max": 0.05} if rule == "qdot_max" else {"adot_max": 5e-3}
    a = np.linspace(P.l0c, P.l0c + P.delta_ec, 41)
    plan = plan_path(paper_path, P, "joint_limits", dt=0.5, t_end=2.0, n_a=41, refine=0,
                     a_start=a[-2], **kw)  # fmt: skip
    h = JointLimitCost(P)
    t = plan.t
    Q = np.stack([kinematics.inverse(x, a, P) for x in plan.x])
    ok = kinematics.is_admissible(np.nan_to_num(Q.reshape(-1, 4), nan=-1.0), P).reshape(5, 41)
    cand = [np.flatnonzero(ok[k]) for k in range(5)]
    cand[0] = np.array([39])  # a_start
    w = np.array([0.25, 0.5, 0.5, 0.5, 0.25])
    best, best_seq, forbidden = math.inf, None, 0
    for seq in itertools.product(*cand):
        good = True
        for k in range(1, 5):
            i, j = seq[k - 1], seq[k]
            if rule == "qdot_max":
                good = np.max(np.abs(Q[k, j] - Q[k, i])) <= 0.05 * (t[k] - t[k - 1])
            else:
                good = abs(a[j] - a[i]) <= 5e-3 * (t[k] - t[k - 1]) * (1 + 1e-9)
            if not good:
                forbidden += 1
                break
        if good:
            c = sum(w[k] * h.value(Q[k, seq[k]]) for k in range(5))
            if c < best:
                best, best_seq = c, seq
    assert plan.cost_integral == pytest.approx(best, rel=1e-12)
    np.testing.assert_array_equal(plan.a, a[list(best_seq)])
    assert len(set(best_seq)) > 1 and forbidden > 0  # the optimum moves, the bound binds


def test_dp_cost_is_the_pointwise_ik_optimum_when_the_rate_is_free(paper_plan):
    """The pointwise h_a optimum (ik.self_motion_optimum, continuous) bounds every path from
    below; the DP plan attains it to 1e-6 relative where the rate bound does not bind."""
    h = JointLimitCost(P)
    q, qs = None, []
    for x in paper_plan.x:
        q = self_motion_optimum(x, P, h, q0=q)
        qs.append(q)
    ik_integral = cost_integral(paper_plan.t, np.array(qs), h)
    assert ik_integral <= paper_plan.cost_integral * (1 + 1e-9)
    assert paper_plan.cost_integral <= ik_integral * (1 + 1e-6)


def test_dp_cost_is_below_eq14_and_eq13_trajectories(paper_path, paper_plan):
    """On the paper path, h_a along the DP plan is <= h_a along Eq. 14's and Eq. 13's
    closed-loop trajectories (kinematic loop at 50 Hz with feed-forward, so that the poses
    are the path's; evaluated at the plan's samples)."""
    h = JointLimitCost(P)
    q0 = initial_configuration(load_scenario(PAPER))
    T = paper_path.end_time
    out = {}
    for k in (1.0, 0.0):
        ctl = make_controller("gradient_projection", P, si_settings("gradient_projection", k=k,
                                                                    feedforward=True))  # fmt: skip
        t, Q, _ = kinematic_loop(ctl, paper_path, q0, 0.02, T)
        Qs = np.stack([np.interp(paper_plan.t, t, Q[:, i]) for i in range(4)], axis=1)
        out[k] = cost_integral(paper_plan.t, Qs, h)
    assert paper_plan.cost_integral <= out[1.0] < out[0.0]


def test_infeasible_margin_raises_with_time_and_pose(normal_path):
    """A margin no configuration can keep on the normal path (6 mm > the 5.6 mm the workspace
    allows near phi = -30 deg) raises InadmissibleError naming the time and the pose."""
    with pytest.raises(InadmissibleError, match=r"t = .* s \(R0 = 235\.00 mm, phi = -2\d\.\d"):
        plan_path(normal_path, P, "joint_limits", dt=0.5, margin=6e-3)


def test_bad_settings_raise_config_errors(paper_path):
    """Non-positive dt or speed, a too small grid, a negative margin are ConfigErrors."""
    for kw in ({"dt": 0.0}, {"qdot_max": -1.0}, {"n_a": 2}, {"margin": -1e-3},
               {"adot_max": 0.0}, {"refine": -1}):  # fmt: skip
        with pytest.raises(ConfigError):
            plan_path(paper_path, P, **kw)


def test_plan_scenario_and_controller_settings_build_the_controller():
    """plan_scenario covers the whole run with the scenario's cost; its settings build a
    "global_plan" controller through make_controller (plan arrays passed as settings)."""
    s = load_scenario(PAPER, {"sim.duration": 10.0})
    plan = plan_scenario(s, dt=0.5)
    assert plan.t[-1] == pytest.approx(10.0) and plan.cost_name == "joint_limits"
    ctl = make_controller("global_plan", s.params, **planned_controller_settings(s, plan))
    assert CONTROLLERS["global_plan"] is PlannedController and isinstance(ctl, PlannedController)
    np.testing.assert_array_equal(ctl.plan_q, plan.q)
    assert ctl.gains == s.controller.gains_si() and ctl.k_q == 2.0


# --- the controller ------------------------------------------------------------------------


def random_plan(rng, n: int = 6):
    """A plan table: increasing times and admissible q near the middle of the box."""
    t = np.cumsum(rng.uniform(0.05, 0.3, n))
    q = np.array([0.26, 0.27, 0.08, 0.09]) + rng.uniform(-0.01, 0.01, (n, 4))
    qd = rng.normal(0, 0.003, (n, 4))
    return t, q, qd


def numpy_reference(ctl: PlannedController, q, x, xr, xdr, t, plan):
    """Independent evaluation: np.linalg.pinv, SVD null space, np.interp of the plan."""
    pt, pq, pqd = plan
    J = kinematics.jacobian(np.asarray(q), P)
    v = -np.asarray(ctl.gains) * (np.asarray(x) - np.asarray(xr))
    if ctl.feedforward:
        v = v + np.asarray(xdr)
    N = np.eye(4) - np.linalg.pinv(J) @ J
    q_star = np.array([np.interp(t, pt, pq[:, i]) for i in range(4)])
    qd_star = np.array([np.interp(t, pt, pqd[:, i]) for i in range(4)])
    if t <= pt[0] or t >= pt[-1]:
        qd_star = np.zeros(4)
    return np.linalg.pinv(J) @ v + N @ (ctl.k_q * (q_star - np.asarray(q)) + qd_star)


@pytest.mark.parametrize("ff", [False, True])
def test_planned_controller_matches_numpy_reference(ff):
    """velocity_list equals J^+ P (x - x*) (+ J^+ xdot*) + (I - J^+ J)(K_q (q* - q) + qdot*)
    computed with numpy, at random states and times (inside and outside the plan)."""
    rng = np.random.default_rng(SEED + int(ff))
    plan = random_plan(rng)
    ctl = PlannedController(P, PlanSettings(k_q=3.0, feedforward=ff), plan_t=plan[0],
                            plan_q=plan[1], plan_qdot=plan[2])  # fmt: skip
    for _ in range(40):
        q = np.array([0.25, 0.28, 0.07, 0.1]) + rng.uniform(-0.02, 0.02, 4)
        x = kinematics.forward(q, P)
        xr = x + rng.normal(0, [2e-3, 2e-3, 0.02])
        xdr = rng.normal(0, [5e-3, 5e-3, 0.02])
        t = rng.uniform(plan[0][0] - 0.2, plan[0][-1] + 0.2)
        ctl.set_time(t)
        got = ctl.velocity_list(q.tolist(), x.tolist(), xr.tolist(), xdr.tolist())
        want = numpy_reference(ctl, q, x, xr, xdr, t, plan)
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-12)


def test_planned_controller_keeps_the_task_velocity_of_eq13():
    """The null-space pull leaves J qdot = P (x - x*) to 1e-9: the task term is Eq. 13's."""
    rng = np.random.default_rng(SEED + 5)
    plan = random_plan(rng)
    ctl = make_controller("global_plan", P, {"k_q": 5.0}, plan_t=plan[0], plan_q=plan[1])
    eq13 = make_controller("pinv", P)
    for _ in range(20):
        q = np.array([0.25, 0.28, 0.07, 0.1]) + rng.uniform(-0.02, 0.02, 4)
        x = kinematics.forward(q, P)
        xr = x + rng.normal(0, [2e-3, 2e-3, 0.02])
        ctl.set_time(rng.uniform(plan[0][0], plan[0][-1]))
        qd = ctl.velocity(q, x, xr)
        J = kinematics.jacobian(q, P)
        np.testing.assert_allclose(J @ qd, J @ eq13.velocity(q, x, xr), atol=1e-9)
        assert np.linalg.norm(qd - eq13.velocity(q, x, xr)) > 0  # the pull acts


def test_set_time_interpolates_and_holds_the_ends():
    """set_time interpolates q*, qdot* linearly between samples; before and after the plan it
    holds the end configuration with qdot* = 0."""
    t = np.array([0.0, 1.0, 3.0])
    q = np.array([[0.25, 0.25, 0.06, 0.06], [0.26, 0.24, 0.07, 0.05], [0.30, 0.22, 0.07, 0.05]])
    qd = np.arange(12.0).reshape(3, 4) * 1e-3
    ctl = PlannedController(P, plan_t=t, plan_q=q, plan_qdot=qd)
    ctl.set_time(2.0)
    np.testing.assert_allclose(ctl.reference[0], 0.5 * (q[1] + q[2]), rtol=1e-15)
    np.testing.assert_allclose(ctl.reference[1], 0.5 * (qd[1] + qd[2]), rtol=1e-15)
    ctl.set_time(0.25)  # jumping back in time is fine
    np.testing.assert_allclose(ctl.reference[0], 0.75 * q[0] + 0.25 * q[1], rtol=1e-15)
    for tt, k in ((-1.0, 0), (5.0, 2)):
        ctl.set_time(tt)
        assert ctl.reference == (tuple(q[k]), (0.0, 0.0, 0.0, 0.0))


def test_planned_controller_rejects_bad_plans():
    """Non-increasing times, wrong shapes, non-finite values and a negative gain are
    ConfigErrors naming the setting."""
    t, q = np.array([0.0, 1.0]), np.full((2, 4), 0.1)
    with pytest.raises(ConfigError, match="plan_t"):
        PlannedController(P, plan_t=[1.0, 1.0], plan_q=q)
    with pytest.raises(ConfigError, match="plan_q"):
        PlannedController(P, plan_t=t, plan_q=q[:, :3])
    with pytest.raises(ConfigError, match="plan_qdot"):
        PlannedController(P, plan_t=t, plan_q=q, plan_qdot=np.full((2, 4), np.nan))
    with pytest.raises(ConfigError, match="k_q"):
        make_controller("global_plan", P, {"k_q": -1.0}, plan_t=t, plan_q=q)
    with pytest.raises(ConfigError, match="plan_t"):
        make_controller("global_plan", P, plan_t=[0.0], plan_q=q[:1])


def mujoco_driver(ctl, path: RcmPath, q0, t_end: float, rate: float = 250.0):
    """loop.simulate's core with the real plant: measure q, x = forward(q), set_time, qdot,
    commands integrated and clipped (a clipped tick is saturation), step."""
    from tensegrity_sim.plant.mjcf import ModelOptions
    from tensegrity_sim.plant.plant import Plant

    plant = Plant(P, ModelOptions(timestep=5e-4))
    plant.reset(q0)
    nsub = round(1.0 / (rate * plant.timestep))
    dtc = nsub * plant.timestep
    cmd = plant.data.ctrl.copy()
    lo, hi = np.asarray(P.q_min), np.asarray(P.q_max)
    rows = []
    for _ in range(round(t_end / dtc) + 1):
        t = plant.time
        q = plant.measured_q()
        ref = path.reference(t)
        ctl.set_time(t)
        qd = np.asarray(ctl.velocity_list(q.tolist(), kinematics.forward(q, P).tolist(),
                                          ref.x, ref.xdot))  # fmt: skip
        raw = cmd + qd * dtc
        cmd = np.clip(raw, lo, hi)
        pose = plant.pose()
        r = np.hypot(*(np.asarray(path.rcm) - pose[:2]))
        rows.append([t, abs(r - ref.R0), *q, float(np.any(cmd != raw))])
        plant.command(cmd)
        plant.step(nsub)
    return np.array(rows)


def test_planned_controller_closed_loop_with_the_plant_where_eq14_saturates():
    """On the part of the normal-tool arc where Eq. 14 drives a bar into its stop (phi from
    -15 to -30 deg), the plan (h_a with a 2 mm margin) tracked by "global_plan" through the
    MuJoCo plant never saturates and keeps the radius error below 0.1 mm; Eq. 14 saturates."""
    path = RcmPath((Waypoint(0.235, -15 * DEG, "P"), Waypoint(0.235, -30 * DEG, "Q")), 0.005,
                   (0.0, 0.5), "normal")  # fmt: skip
    plan = plan_path(path, P, "joint_limits", dt=0.1, margin=2e-3)
    ctl = make_controller("global_plan", P, plan_t=plan.t, plan_q=plan.q, plan_qdot=plan.qdot)
    log = mujoco_driver(ctl, path, plan.q[0], path.end_time)
    assert log[:, -1].sum() == 0
    assert log[:, 1].max() < 1e-4
    assert joint_margin(log[:, 2:6], P).min() > 1e-3

    class WithClock:  # Eq. 14 has no set_time; give it one for the driver
        def __init__(self, c):
            self.c = c

        def set_time(self, t):
            pass

        def velocity_list(self, *a):
            return self.c.velocity_list(*a)

    eq14 = WithClock(make_controller("gradient_projection", P))
    log14 = mujoco_driver(eq14, path, plan.q[0], path.end_time)
    assert log14[:, -1].sum() > 100  # ticks with a clipped command


@pytest.mark.slow
def test_global_plan_full_normal_path_in_loop_simulate():
    """The whole normal-tool scenario through loop.simulate (controller.law = "global_plan",
    2 mm plan margin): no saturation, min joint margin > 0.5 mm, and the RCM errors of Eq. 14
    on the paper path (mean radius error < 0.31 mm, max < 2.6 mm)."""
    from tensegrity_sim.runs.loop import simulate
    from tensegrity_sim.runs.metrics import log_metrics

    s = load_scenario(NORMAL, {"controller.law": "global_plan", "controller.margin": 2e-3})
    log = simulate(s, progress=False)
    m = log_metrics(s, log)
    assert log.status == "ok" and m["saturation_any_fraction"] == 0.0
    assert m["min_joint_margin_mm"] > 0.5
    assert m["mean_radius_error_mm"] < 0.31 and m["max_radius_error_mm"] < 2.6
