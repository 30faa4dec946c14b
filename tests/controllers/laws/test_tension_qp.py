"""Law ``tension_qp``: against a solution built independently (one redundant degree of freedom),
against Eq. 14 and shape_lag where no limit is active, the least-violating task, the fallback,
the lazy solver, and the generic QP against a brute-force active-set enumeration."""

from __future__ import annotations

import itertools
import math
import sys

import numpy as np
import pytest
from support import si_settings

from controllers.errors import ConfigError
from controllers.laws import qp, registry
from controllers.laws.costs import JointLimitCost
from controllers.model import kinematics
from controllers.model.linalg import null_vector, pinv_3x4
from controllers.model.params import Params

P = Params()
DT = 0.004
SEED = 18_2021


def _pull(q: np.ndarray) -> np.ndarray:
    """The cable pulls from the cable cross's force densities (Eq. 2, Eq. 4), written here:
    spring tension K (a - l0c), c1 = that rho_c2 / a, c2 = that rho_c1 / a (complex-safe)."""
    a = np.sqrt(P.L * P.L - q[2] * q[3])
    t = P.K * (a - P.l0c)
    return np.array([t * q[3] / a, t * q[2] / a])


def _pull_jacobian(q: np.ndarray) -> np.ndarray:
    """d pulls / dq by complex step (exact to round-off), shape (2, 4)."""
    h = 1e-30
    return np.stack([np.imag(_pull(q + 1j * h * e)) / h for e in np.eye(4)], axis=-1)


def _rows(q, t_min, gain, margin, vmax):
    """The linearised limits at q, built from the paper's definitions: (lo, hi) bounds of
    qdot and rows G qdot <= h (springs, pulls)."""
    lo = gain * (np.asarray(P.q_min) + margin - q) / DT
    hi = gain * (np.asarray(P.q_max) - margin - q) / DT
    if vmax:
        lo, hi = np.maximum(lo, -vmax), np.minimum(hi, vmax)
    s = 0.5 * math.hypot(q[0], q[1])
    a = math.sqrt(P.L**2 - q[2] * q[3])
    gs = np.array([q[0] / (4 * s), q[1] / (4 * s), 0, 0])
    ga = np.array([0, 0, -q[3] / (2 * a), -q[2] / (2 * a)])
    c = gain / DT
    G = [gs, -gs, ga, -ga]
    h = [c * (P.l0b + P.delta_eb - margin - s), c * (s - P.l0b - margin),
         c * (P.l0c + P.delta_ec - margin - a), c * (a - P.l0c - margin)]  # fmt: skip
    T, dT = _pull(q), _pull_jacobian(q)
    G += [-dT[0], -dT[1]]
    h += [c * (T[0] - t_min), c * (T[1] - t_min)]
    return lo, hi, np.array(G), np.array(h)


def _independent(q, x, xr, xdr, t_min, gain, margin, vmax, k):
    """J^+ v plus the desired self-motion clipped to the interval of s that the rows allow
    (qdot = J^+ v + s n); None when the interval is empty (the task is infeasible)."""
    J = kinematics.jacobian(q, P)
    gains = np.array(si_settings("tension_qp").gains_si())
    v = -gains * (x - xr) + xdr
    p = pinv_3x4(J) @ v
    n = null_vector(J)
    s_d = float(n @ (-k * JointLimitCost(P).gradient(q)))
    lo, hi, G, h = _rows(q, t_min, gain, margin, vmax)
    G = np.vstack([G, np.eye(4), -np.eye(4)])
    h = np.concatenate([h, hi, -lo])
    s_lo, s_hi = -math.inf, math.inf
    for g, b in zip(G, h, strict=True):
        gn, r = float(g @ n), float(b - g @ p)
        if gn > 1e-14:
            s_hi = min(s_hi, r / gn)
        elif gn < -1e-14:
            s_lo = max(s_lo, r / gn)
        elif r < 0:
            return None, False
    if s_lo > s_hi:
        return None, False
    s = min(max(s_d, s_lo), s_hi)
    return p + s * n, s != s_d


def _states(n, seed):
    """n seeded states near limits and near T_min: q 1 mm to 20 mm from the strokes, a
    reference a few mm/deg off moving at a few mm/s, T_min up to just above a pull."""
    rng = np.random.default_rng(seed)
    for q in kinematics.sample_admissible(P, n, rng, margin=0.002):
        x = kinematics.forward(q, P)
        xr = x + rng.normal(0.0, [1e-3, 1e-3, 0.01])
        xdr = rng.normal(0.0, [5e-3, 5e-3, 0.03])
        t_min = float(rng.uniform(0.0, 1.02) * _pull(q).min())
        gain = float(rng.uniform(0.05, 1.0))
        vmax = float(rng.choice([0.0, 0.02, 0.05]))
        yield q, x, xr, xdr, t_min, gain, vmax


def _law(t_min, gain, vmax, **keys):
    keys = {"feedforward": True, **keys}
    s = si_settings("tension_qp", barrier_gain=gain, speed_limit=vmax, **keys)
    return registry.make_controller("tension_qp", P, s, min_pull=t_min, control_period=DT)


def test_qp_equals_the_independent_solution_with_one_redundant_dof():
    """Damping 0: on 300 seeded states the law's qdot, and DAQP's solution of the same QP
    (``qp.solve_task_qp``), equal J^+ v plus the desired self-motion clipped to the interval the
    same linearised rows allow, to 1e-9 m/s; at least a third of the states have a limit
    active (the test is not vacuous)."""
    k = si_settings("tension_qp").k_si()
    gains = np.array(si_settings("tension_qp").gains_si())
    clipped = feasible = 0
    for q, x, xr, xdr, t_min, gain, vmax in _states(300, SEED):
        want, was_clipped = _independent(q, x, xr, xdr, t_min, gain, 1e-3, vmax, k)
        if want is None:
            continue
        feasible += 1
        clipped += was_clipped
        got = np.array(_law(t_min, gain, vmax).velocity(q, x, xr, xdr))
        assert np.abs(got - want).max() < 1e-9, (got, want)
        lo, hi, G, h = _rows(q, t_min, gain, 1e-3, vmax)
        v = -gains * (x - xr) + xdr
        qd = -k * JointLimitCost(P).gradient(q)
        res = qp.solve_task_qp(kinematics.jacobian(q, P), v, qd, 0.0, lo, hi, G, h, [True] * 6)
        assert res.stage == 1 and np.abs(res.qdot - want).max() < 1e-9, (res, want)
    assert feasible > 150 and clipped > feasible / 3, (feasible, clipped)


def test_with_no_limit_active_it_is_eq14():
    """T_min = 0 far from the limits: qdot is Eq. 14's (gradient_projection with the same
    keys) to 1e-15 m/s, and no QP is solved."""
    rng = np.random.default_rng(SEED + 1)
    eq14_keys = si_settings("gradient_projection", feedforward=True)
    eq14 = registry.make_controller("gradient_projection", P, eq14_keys)
    checked = 0
    for q in kinematics.sample_admissible(P, 50, rng, margin=0.02):
        x = kinematics.forward(q, P)
        xr, xdr = x + rng.normal(0, [1e-4, 1e-4, 1e-3]), rng.normal(0, [1e-3, 1e-3, 1e-2])
        law = _law(0.0, 0.5, 0.0)
        got = law.velocity(q, x, xr, xdr)
        if law.stats["qp_ticks"]:
            continue  # a limit is active here (rare this far in)
        assert np.abs(got - eq14.velocity(q, x, xr, xdr)).max() < 1e-15
        checked += 1
    assert checked >= 40, checked  # not vacuous


def test_an_infeasible_task_takes_the_least_violating_rates_and_is_counted():
    """A pull below T_min that must recover faster than the rate limit allows: the task gets
    a slack (stage 2), the pull row holds, the tick is counted with its time."""
    q = np.array([0.30, 0.26, 0.10, 0.07])
    x = kinematics.forward(q, P)
    xr = x + np.array([5e-3, 0.0, 0.05])
    law = _law(float(_pull(q).min()) + 1.0, 1.0, 0.005)
    law.set_time(1.25)
    qd = np.array(law.velocity(q, x, xr, np.zeros(3)))
    st = law.report()
    assert st["qp_ticks"] == 1 and st["infeasible_ticks"] == 1
    assert st["infeasible_intervals_s"] == [[1.25, 1.25]] and st["max_task_residual"] > 0
    assert np.all(np.abs(qd) <= 0.005 + 1e-12)


def test_a_solver_failure_falls_back_and_never_raises(monkeypatch):
    """DAQP failing on every stage: the tick returns qdot* within the rate bounds, counted."""
    monkeypatch.setattr(qp, "_solve", lambda *a: (None, -100))
    q = np.array([0.30, 0.26, 0.10, 0.07])
    x = kinematics.forward(q, P)
    law = _law(float(_pull(q).min()) + 0.5, 1.0, 0.01)
    qd = law.velocity(q, x, x + np.array([0.01, 0.0, 0.1]), np.zeros(3))
    assert law.report()["fallback_ticks"] == 1 and np.all(np.abs(qd) <= 0.01 + 1e-15)


def test_the_solver_is_imported_only_when_a_qp_is_solved(monkeypatch):
    """Without DAQP the law runs while the task is feasible (nothing active, or one redundant
    degree of freedom clipped in closed form), and the first tick that needs the QP's later
    stages raises a ConfigError naming the extra that brings it."""
    monkeypatch.setitem(sys.modules, "daqp", None)  # import daqp raises ImportError
    q = np.array([0.30, 0.26, 0.10, 0.07])
    x = kinematics.forward(q, P)
    _law(0.0, 0.5, 0.0).velocity(q, x, x, np.zeros(3))
    law = _law(float(_pull(q).min()) + 1.0, 1.0, 0.005)  # infeasible: stage 2
    with pytest.raises(ConfigError, match=r"tensegrity-sim\[qp\]"):
        law.velocity(q, x, x + np.array([5e-3, 0.0, 0.05]), np.zeros(3))


def test_the_shape_lag_task_without_active_limits_is_shape_lag():
    """task = "shape_lag": with no limit active the law's qdot is shape_lag's, tick by tick
    (the same model and filter), to 1e-12 m/s."""
    keys = {"feedforward": True, "compensation": [0.8, 1.0, 1.0], "relinearize": 0.1}
    sl = registry.make_controller("shape_lag", P, si_settings("shape_lag", **keys))
    law = _law(0.0, 0.5, 0.0, task="shape_lag", **keys)
    q = np.array([0.30, 0.26, 0.10, 0.07])
    x = kinematics.forward(q, P)
    for i in range(5):
        t = i * DT
        sl.set_time(t)
        law.set_time(t)
        qi = q + 1e-4 * i * np.array([1.0, -1.0, 0.5, 0.2])
        xr, xd = x + 1e-4 * i, np.array([0.01, 0.0, 0.02])
        a, b = sl.velocity(qi, x, xr, xd), law.velocity(qi, x, xr, xd)
        assert np.abs(np.asarray(a) - np.asarray(b)).max() < 1e-12
    assert law.stats["qp_ticks"] == 0


def _brute_force(J, v, qd, lo, hi, G, h):
    """The QP's solution by enumerating active sets: for every set of rows (and bounds) held
    as equalities, the equality-constrained minimiser of 1/2 |x - qd|^2; the feasible one with
    non-negative multipliers is the optimum (the problem is strictly convex)."""
    n = J.shape[1]
    A = np.vstack([G, np.eye(n), -np.eye(n)])
    b = np.concatenate([h, hi, -lo])
    for r in range(n - len(J) + 1):
        for act in itertools.combinations(range(len(A)), r):
            E = np.vstack([J, A[list(act)]])
            rhs = np.concatenate([v, b[list(act)]])
            K = np.block([[np.eye(n), E.T], [E, np.zeros((len(E), len(E)))]])
            try:
                sol = np.linalg.solve(K, np.concatenate([qd, rhs]))
            except np.linalg.LinAlgError:
                continue
            x, mu = sol[:n], sol[n + len(J) :]
            if np.all(A @ x <= b + 1e-10) and np.all(mu >= -1e-10):
                return x
    return None


@pytest.mark.parametrize("n", [5, 6])
def test_the_generic_qp_with_several_redundant_dofs_matches_an_active_set_enumeration(n):
    """3 task rows over n = 5 and 6 rates (2 and 3 redundant degrees of freedom, as a stack of
    crosses has), 4 random rows and box bounds: stage 1 equals the enumeration to 1e-9."""
    rng = np.random.default_rng(SEED + n)
    checked = 0
    for _ in range(40):
        J = rng.normal(size=(3, n))
        v, qd = rng.normal(size=3), rng.normal(size=n)
        G, h = rng.normal(size=(4, n)), rng.uniform(-0.5, 1.0, 4)
        lo, hi = -rng.uniform(0.5, 2.0, n), rng.uniform(0.5, 2.0, n)
        want = _brute_force(J, v, qd, lo, hi, G, h)
        res = qp.solve_task_qp(J, v, qd, 0.0, lo, hi, G, h, [True] * 4)
        if want is None:
            assert res.stage >= 2
            continue
        checked += 1
        assert res.stage == 1 and np.abs(res.qdot - want).max() < 1e-9
    assert checked >= 15
