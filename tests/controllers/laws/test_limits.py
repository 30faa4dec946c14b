"""Limit-aware control: saturation in the null space with task scaling (controllers.laws.limits,
registered as "sns").

Checked against an independent numpy reference (numpy pinv and SVD null space, the scaled
task found by enumerating the vertices of the 2-variable feasible polygon) and scipy's
linprog, for the velocity bounds, the exactness of the task when it is feasible, the scaling
only when it is not, and in closed loops on the normal-tool path where Eq. 14 saturates.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.optimize import linprog
from support import si_settings

from controllers.errors import ConfigError
from controllers.laws.limits import DEFAULT_SPEED, SnsController, SnsSettings, solve_scaled_task
from controllers.laws.redundancy import CONTROLLERS, make_controller
from controllers.model import kinematics
from controllers.model.params import Params
from tensegrity_sim.analyses.workspace import path_clearance
from tensegrity_sim.config.reachability import joint_margin
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.runs.loop import initial_configuration

SEED = 31_2021  # every random draw in this module derives from this
P = Params()
NORMAL = "scenarios/fig3_normal_tool.toml"
LO, HI = np.asarray(P.q_min), np.asarray(P.q_max)


def random_case(rng: np.random.Generator):
    """A state near the limits (each joint within 0-8 mm of a stroke end with probability
    1/2) with a random task error of up to ~10 mm / 6 deg and feed-forward velocity."""
    while True:
        q = rng.uniform(LO + 0.005, HI - 0.005)
        near = rng.random(4) < 0.5
        side = rng.random(4) < 0.5
        d = rng.uniform(0.0, 0.008, 4)
        q = np.where(near, np.where(side, LO + d, HI - d), q)
        if kinematics.is_admissible(q, P):
            break
    x = kinematics.forward(q, P)
    xr = x + rng.normal(0, [4e-3, 4e-3, 0.05]) * rng.choice([0.1, 1.0, 3.0])
    xdr = rng.normal(0, [5e-3, 5e-3, 0.02])
    return q, x, xr, xdr


def rows_reference(ctl: SnsController, q, x, xr, xdr):
    """The constraint rows (alpha, beta, gamma) and p, n, s_h, computed with numpy."""
    J = kinematics.jacobian(q, P)
    v = -np.asarray(ctl.gains) * (x - xr) + (xdr if ctl.feedforward else 0.0)
    p = np.linalg.pinv(J) @ v
    n = np.linalg.svd(J)[2][-1]  # null vector (sign is irrelevant: s flips with it)
    s_h = -ctl.k * n @ ctl.cost.gradient(q)
    m, T, vmax = ctl.margin, ctl.horizon, np.asarray(ctl.speed_limit)
    hi = np.minimum((HI - m - q) / T, vmax)
    lo = np.minimum(np.maximum((LO + m - q) / T, -vmax), hi)
    A = [np.r_[p[i], n[i]] for i in range(4)] + [-np.r_[p[i], n[i]] for i in range(4)]
    b = list(hi) + list(-lo)
    # springs: gradients of s (bar side) and a (cable spring) by central differences
    ell = kinematics.spring_lengths(q, P)
    for idx, lmin, lmax in ((0, P.l0b, P.l0b + P.delta_eb), (4, P.l0c, P.l0c + P.delta_ec)):
        g = np.array([(kinematics.spring_lengths(q + e, P)[idx]
                       - kinematics.spring_lengths(q - e, P)[idx]) / 2e-7
                      for e in np.eye(4) * 1e-7])  # fmt: skip
        ms = ctl.spring_margin
        A += [np.r_[g @ p, g @ n], -np.r_[g @ p, g @ n]]
        b += [(lmax - ms - ell[idx]) / T, (ell[idx] - lmin - ms) / T]
    return np.array(A), np.array(b), p, n, s_h, lo, hi


def max_scale_by_vertices(A: np.ndarray, b: np.ndarray) -> float | None:
    """Largest lambda in [0, 1] with some s: A [lambda, s] <= b, by enumerating the vertices of
    the polygon (intersections of pairs of boundary lines, lambda = 0 and lambda = 1)."""
    lines = [*zip(A, b, strict=True), (np.array([1.0, 0.0]), 1.0), (np.array([-1.0, 0.0]), 0.0)]
    best = None
    for (a1, b1), (a2, b2) in itertools.combinations(lines, 2):
        M = np.array([a1, a2])
        if abs(np.linalg.det(M)) < 1e-14:
            continue
        z = np.linalg.solve(M, [b1, b2])
        if -1e-12 <= z[0] <= 1 + 1e-12 and np.all(A @ z <= b + 1e-9 * (1 + np.abs(b))):
            best = z[0] if best is None else max(best, z[0])
    return best


def reference_velocity(ctl: SnsController, q, x, xr, xdr):
    """The SNS law by the independent route: numpy rows, vertex enumeration for lambda, then
    s = clip(s_h) into the feasible interval at that lambda; relaxed rows if none."""
    A, b, p, n, s_h, _, _ = rows_reference(ctl, q, x, xr, xdr)
    lam = max_scale_by_vertices(A, b)
    if lam is None:
        b = np.maximum(b, 0.0)
        lam = max_scale_by_vertices(A, b)
    lam = min(lam, 1.0)
    r = b - A[:, 0] * lam
    up, low = A[:, 1] > 1e-12, A[:, 1] < -1e-12
    s_hi = np.min(r[up] / A[up, 1]) if up.any() else math.inf
    s_lo = np.max(r[low] / A[low, 1]) if low.any() else -math.inf
    s = 0.5 * (s_lo + s_hi) if s_lo > s_hi else min(max(s_h, s_lo), s_hi)
    return lam * p + s * n, lam


@pytest.mark.parametrize("ff", [False, True])
def test_velocity_list_matches_numpy_reference(ff):
    """On 300 random states near the limits, velocity_list and its task scale equal the numpy
    reference (vertex enumeration); both feasible and infeasible tasks occur."""
    rng = np.random.default_rng(SEED + int(ff))
    ctl = SnsController(P, si_settings("sns", k=1.0, feedforward=ff, margin=1e-3, horizon=0.02))
    scales = []
    for _ in range(300):
        q, x, xr, xdr = random_case(rng)
        got = ctl.velocity_list(q.tolist(), x.tolist(), xr.tolist(), xdr.tolist())
        want, lam = reference_velocity(ctl, q, x, xr, xdr)
        assert ctl.last_scale == pytest.approx(lam, abs=1e-9)
        np.testing.assert_allclose(got, want, atol=1e-9)
        scales.append(ctl.last_scale)
    scales = np.array(scales)
    assert (scales == 1.0).sum() > 50 and (scales < 1.0).sum() > 20


def test_scales_the_task_only_when_it_is_infeasible():
    """last_scale < 1 exactly when scipy's linprog finds no qdot with J qdot = v inside the
    bounds (the lambda = 1 problem), and the counters count those ticks."""
    rng = np.random.default_rng(SEED + 2)
    ctl = SnsController(P, si_settings("sns", k=1.0))
    n_inf = 0
    for _ in range(200):
        q, x, xr, xdr = random_case(rng)
        ctl.velocity_list(q.tolist(), x.tolist(), xr.tolist(), None)
        A, b, *_ = rows_reference(ctl, q, x, xr, xdr)
        res = linprog([0.0], A_ub=A[:, 1:], b_ub=b - A[:, 0], bounds=[(None, None)])
        feasible = res.status == 0
        if not feasible and ctl.relaxed_ticks == 0:
            assert ctl.last_scale < 1.0
        assert (ctl.last_scale == 1.0) == feasible or ctl.relaxed_ticks > 0
        n_inf += not feasible
    assert ctl.infeasible_ticks >= n_inf - ctl.relaxed_ticks > 0 and ctl.ticks == 200


def test_commands_respect_the_velocity_bounds_and_the_task_when_feasible():
    """qdot stays inside [lo, hi] (actuator limits over the horizon, speed limit); when the
    task is feasible J qdot = P (x - x*) + xdot* to 1e-9; far from every limit it is Eq. 14."""
    rng = np.random.default_rng(SEED + 3)
    ctl = SnsController(P, si_settings("sns", k=1.0, feedforward=True, speed_limit=0.03))
    for _ in range(300):
        q, x, xr, xdr = random_case(rng)
        qd = np.array(ctl.velocity_list(q.tolist(), x.tolist(), xr.tolist(), xdr.tolist()))
        lo, hi = ctl.bounds(q.tolist())
        if ctl.relaxed_ticks == 0:
            assert np.all(qd >= np.array(lo) - 1e-12) and np.all(qd <= np.array(hi) + 1e-12)
        if ctl.last_scale == 1.0:
            v = -np.asarray(ctl.gains) * (x - xr) + xdr
            np.testing.assert_allclose(kinematics.jacobian(q, P) @ qd, v, atol=1e-9)
        ctl.reset_stats()
    # no bound active (joints > 40 mm from their limits, |qdot| < the speed bound): Eq. 14
    sns = SnsController(P, si_settings("sns", k=0.01, feedforward=True))
    eq14 = make_controller("gradient_projection", P, si_settings("gradient_projection", k=0.01,
                                                                 feedforward=True))  # fmt: skip
    q = np.array([0.30, 0.32, 0.09, 0.10])
    x = kinematics.forward(q, P)
    xr, xdr = x + np.array([1e-3, -1e-3, 0.01]), np.array([2e-3, 1e-3, 0.0])
    want = eq14.velocity(q, x, xr, xdr)
    assert np.abs(want).max() < 0.9 * DEFAULT_SPEED
    np.testing.assert_allclose(sns.velocity(q, x, xr, xdr), want, rtol=1e-12, atol=1e-15)
    assert sns.last_scale == 1.0 and sns.last_active == ()


class Clock:
    """Gives a controller without ``set_time`` (Eqs. 13-14) the loop's optional hook."""

    def __init__(self, controller) -> None:
        self.controller = controller

    def set_time(self, t: float) -> None:
        """Nothing to do: the law does not depend on time."""

    def velocity_list(self, *args):
        """The wrapped controller's velocity_list."""
        return self.controller.velocity_list(*args)


def kinematic_sns_loop(ctl, path, q0, dt: float, t_end: float):
    """loop.simulate's integration on the analytic model (x = forward(q), clip to the box)."""
    q = [float(v) for v in q0]
    Q, clipped = [], 0
    for k in range(round(t_end / dt) + 1):
        t = k * dt
        ref = path.reference(t)
        ctl.set_time(t)
        qd = ctl.velocity_list(q, kinematics.forward_terms(*q, P.L, P.lp, math), ref.x,
                               ref.xdot)  # fmt: skip
        new = [min(max(a + b * dt, lo), hi) for a, b, lo, hi in zip(q, qd, LO, HI, strict=True)]
        clipped += new != [a + b * dt for a, b in zip(q, qd, strict=True)]
        q = new
        Q.append(q)
    return np.array(Q), clipped


def test_kinematic_loop_on_the_normal_path_keeps_the_margin():
    """On the normal-tool path (where Eq. 14 drives the bars into their stops), the SNS loop
    never clips a command, keeps every joint >= 1 mm from its limits and the task feasible;
    Eq. 14 in the same loop clips."""
    s = load_scenario(NORMAL)
    q0 = initial_configuration(s)
    ctl = make_controller("sns", P, si_settings("sns", k=1.0, margin=1e-3))
    Q, clipped = kinematic_sns_loop(ctl, s.path, q0, 0.004, s.path.end_time)
    assert clipped == 0 and ctl.infeasible_ticks == 0 and ctl.relaxed_ticks == 0
    assert joint_margin(Q, P).min() >= 1e-3 - 1e-12
    assert joint_margin(Q, P).min() < 1.01e-3  # the margin is active: a bar rides on it
    _, clipped14 = kinematic_sns_loop(Clock(make_controller("gradient_projection", P)),
                                      s.path, q0, 0.004, s.path.end_time)  # fmt: skip
    assert clipped14 > 1000


def test_infeasible_task_is_reported_where_the_workspace_says():
    """With a 6 mm margin, which no configuration keeps for phi = -26..-33 deg on the normal
    path (workspace best margin 5.6 mm), the task is scaled and reported from there on (within
    1 s: the lagging pose of Eq. 13's P reaches the boundary a little earlier); with 5 mm it
    stays feasible."""
    s = load_scenario(NORMAL)
    q0 = initial_configuration(s)
    pc = path_clearance(s.path, P, step=1e-3)
    t_pts = s.path.start_time + pc.s / s.path.speed  # time the reference passes each point
    bad = t_pts[pc.stats.best_margin < 6e-3]
    assert len(bad) and bad.min() < 25.0  # the first stretch is on AB
    for margin, expect in ((6e-3, True), (5e-3, False)):
        ctl = make_controller("sns", P, si_settings("sns", k=1.0, margin=margin))
        kinematic_sns_loop(ctl, s.path, q0, 0.004, 40.0)
        rep = ctl.report()
        assert (rep["infeasible_ticks"] > 0) == expect
        if expect:
            t_first = rep["infeasible_intervals_s"][0][0]
            assert abs(t_first - bad.min()) <= 1.0
            assert rep["min_scale"] < 1.0 and ctl.last_scale <= 1.0


def test_relaxes_bounds_inside_the_margin_band():
    """Starting inside the margin band with three joints near their stops, no qdot meets
    every bound (three joints must move inwards at full speed with two unknowns): the tick is
    counted as relaxed, and no joint moves further out."""
    ctl = SnsController(P, si_settings("sns", margin=5e-3, horizon=0.02))
    q = np.array([0.2010, 0.2030, 0.0210, 0.09])  # b1, b2, c1 1-3 mm from their stops
    assert kinematics.is_admissible(q, P)
    x = kinematics.forward(q, P)
    xr = x + np.array([0.0, -5e-3, 0.0])  # and the task asks to go down
    qd = np.array(ctl.velocity_list(q.tolist(), x.tolist(), xr.tolist()))
    assert ctl.relaxed_ticks == 1 and ctl.ticks == 1
    assert np.all(qd[:3] >= -1e-12)  # b1, b2 and c1 do not shorten


def test_solve_scaled_task_on_hand_made_problems():
    """The 2-variable solver: lambda = 1 with s clipped to its interval, a scaled task from
    two crossing bounds, and infeasibility when even lambda = 0 fails."""
    rows = [(0.0, 1.0, 2.0), (0.0, -1.0, 1.0)]  # -1 <= s <= 2
    assert solve_scaled_task(rows, 5.0) == (1.0, 2.0, True)
    rows = [(1.0, 1.0, 0.5), (1.0, -1.0, 0.5)]  # lam + |s| <= 0.5
    lam, s, ok = solve_scaled_task(rows, 3.0)
    assert ok and lam == pytest.approx(0.5) and s == pytest.approx(0.0)
    assert solve_scaled_task([(0.0, 0.0, -1.0)], 0.0)[2] is False


def test_make_controller_builds_sns_with_compatible_settings():
    """make_controller("sns") takes the keys of Eq. 14 (the cost by name with its keys) plus
    margin, horizon and spring_limits; bad values, and margins that leave nothing of a stroke
    or a spring range for this robot, are ConfigErrors; the default speed bound is finite."""
    ctl = make_controller("sns", P, {"units": "si", "P": [1.0, 1.0, 3.0], "k": 0.5,
                                     "cost": "joint_limits", "p1": 2.0, "feedforward": True,
                                     "margin": 2e-3, "horizon": 0.05})  # fmt: skip
    assert CONTROLLERS["sns"] is SnsController and ctl.cost.p1 == 2.0
    assert ctl.speed_limit == (DEFAULT_SPEED,) * 4 and ctl.margin == 2e-3
    for bad in ({"margin": -1.0}, {"margin": 0.1}, {"horizon": 0.0}, {"k": -1.0},
                {"spring_limits": 1}, {"spring_margin": 0.06}):  # fmt: skip
        with pytest.raises(ConfigError, match=next(iter(bad))):
            make_controller("sns", P, bad)
    narrow = P.replace(rho_c_min=0.06, rho_c_max=0.1)  # a 40 mm stroke: margin < 20 mm
    with pytest.raises(ConfigError, match=r"margin = 0\.03 .*\[0, 0\.02\) m \(half the shortest"):
        SnsController(narrow, SnsSettings(margin=0.03))
    s = load_scenario(NORMAL, {"controller.law": "sns", "controller.spring_limits": False})
    assert s.controller.spring_limits is False and make_controller("sns", P, s.controller)
    assert s.to_dict()["controller"]["spring_limits"] is False
    assert "spring_limits" not in load_scenario(NORMAL).to_dict()["controller"]


@pytest.mark.slow
def test_sns_closed_loop_with_the_plant_on_the_normal_path():
    """Through loop.simulate (controller.law = "sns"), SNS on the normal-tool path never
    saturates and keeps the errors of Eq. 14 on the paper path (mean radius < 0.31 mm, max
    < 2.6 mm), where Eq. 14 itself saturates the bars."""
    from tensegrity_sim.runs.loop import simulate
    from tensegrity_sim.runs.metrics import log_metrics

    s = load_scenario(NORMAL, {"controller.law": "sns", "controller.margin": 1e-3})
    log = simulate(s, progress=False)
    m = log_metrics(s, log)
    assert m["saturation_any_fraction"] == 0.0 and log.controller_report["infeasible_ticks"] == 0
    assert m["mean_radius_error_mm"] < 0.31 and m["max_radius_error_mm"] < 2.6
    s14 = load_scenario(NORMAL)  # Eq. 14, the scenario as written
    m14 = log_metrics(s14, simulate(s14, progress=False))
    assert m14["saturation_any_fraction"] > 0.1 and m14["max_radius_error_mm"] > 3.5
