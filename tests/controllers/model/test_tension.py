"""Tensions as functions of q (free and loaded) with dT/dq, and the tension-feasible
self-motion: seeded finite differences, an independent dense scan, the loaded manifold."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.model import equilibrium, feasible, kinematics, statics, tension
from controllers.model.loads import Load, gravity_vector
from controllers.model.params import Params

FD = 1e-7  # [m] central differences of the free forces
TISSUE = Load(gravity_vector(), (0.0, 0.0), 0.0, 500.0, 5.0, (0.0, 0.5))


def _fd(f, q: np.ndarray, h: float) -> np.ndarray:
    """Central differences of f (array-valued) at q, stacked on a last axis of 4."""
    return np.stack([(f(q + h * e) - f(q - h * e)) / (2 * h) for e in np.eye(4)], axis=-1)


def test_pulls_are_statics_tensions_bit_for_bit(any_params, sample_q):
    """``pulls`` and ``statics.tensions``' cables are the same floats (one definition)."""
    q = sample_q(any_params, 200)
    assert np.array_equal(tension.pulls(q, any_params), statics.tensions(q, any_params).cables)


def test_tension_jacobian_matches_central_differences(any_params, sample_q):
    """dT/dq of springs, cables and bars equals central differences of statics.tensions at
    100 seeded configurations of each parameter set (relative 1e-6 of the largest entry)."""
    p = any_params
    for q in sample_q(p, 100):
        J = tension.tension_jacobian(q, p)
        for name in ("springs", "cables", "bars"):
            fd = _fd(lambda v, n=name: getattr(statics.tensions(v, p), n), q, FD)
            scale = max(np.abs(fd).max(), 1.0)
            assert np.abs(getattr(J, name) - fd).max() < 1e-6 * scale, name


def test_tension_jacobian_of_a_batch_equals_each(params, sample_q):
    """The batch form gives each configuration's Jacobian."""
    q = sample_q(params, 20)
    Jb = tension.tension_jacobian(q, params)
    for i in range(len(q)):
        Ji = tension.tension_jacobian(q[i], params)
        for name in ("springs", "cables", "bars"):
            assert np.allclose(getattr(Jb, name)[i], getattr(Ji, name), rtol=0, atol=1e-12)


def test_pull_terms_on_floats_equal_the_arrays(params, sample_q):
    """The control tick's float form gives the array form's numbers."""
    for q in sample_q(params, 30):
        f = tension.pull_terms(*q[2:], params.K, params.l0c, params.L)
        a = tension.pull_terms(q[2:3], q[3:4], params.K, params.l0c, params.L, np.sqrt)
        assert np.allclose(f, [v[0] for v in a], rtol=1e-14, atol=0)


@pytest.mark.parametrize("load", [Load(), TISSUE], ids=["no load", "gravity and tissue"])
def test_loaded_tension_jacobian_matches_central_differences(params, sample_q, load):
    """-(H_qq - H_qz H_zz^-1 H_zq) equals central differences of the loaded equilibrium's
    actuator forces at 4 seeded configurations (1e-5 of the largest entry; the Hessian is
    itself central differences of the exact gradient)."""
    for q in sample_q(params, 8)[:4]:
        eq = equilibrium.equilibrium_loaded(q, params, load)
        J = tension.loaded_tension_jacobian(eq.hessian)

        def forces(v, z=eq.z):
            return equilibrium.equilibrium_loaded(v, params, load, z_guess=z).actuator_tensions

        fd = _fd(forces, q, 1e-6)
        assert np.abs(J - fd).max() < 1e-5 * np.abs(fd).max()


def test_loaded_tension_jacobian_without_load_is_the_free_one(params, sample_q):
    """With no load the loaded forces' Jacobian is tension_jacobian's (bars b1, b2, cables)."""
    for q in sample_q(params, 5):
        eq = equilibrium.equilibrium_loaded(q, params, Load())
        free = tension.tension_jacobian(q, params)
        want = np.vstack([free.bars[:2], free.cables])
        assert np.abs(tension.loaded_tension_jacobian(eq.hessian) - want).max() < 1e-5


# --- the tension-feasible self-motion ----------------------------------------------------


def _poses(params: Params, n: int, seed: int) -> np.ndarray:
    """Poses of n seeded admissible configurations."""
    q = kinematics.sample_admissible(params, n, np.random.default_rng(seed))
    return kinematics.forward(q, params)


def _dense(x, params, min_pull, n=200_001):
    """An independent scan: the predicate on a dense grid of a, from kinematics.inverse,
    kinematics.is_admissible and statics.tensions (not the module's model)."""
    a = np.linspace(params.l0c, params.l0c + params.delta_ec, n)
    q = kinematics.inverse(x, a, params)
    ok = np.asarray(kinematics.is_admissible(np.nan_to_num(q, nan=-1.0), params))
    with np.errstate(invalid="ignore"):
        T = statics.tensions(np.nan_to_num(q, nan=-1.0), params).cables
    return a, ok & (T.min(axis=1) >= min_pull), np.where(ok, T.min(axis=1), -np.inf)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_feasible_intervals_agree_with_a_dense_scan(params, seed):
    """At 5 seeded poses and T_min between 0 and the best, every point of a 200 001-point scan
    is inside an interval exactly where the scan says feasible (up to the scan's step at the
    ends), each interval's ends are where the predicate changes (1e-12 m on either side), and
    the best min pull is the scan's maximum to 1e-6 N (never below it by more)."""
    rng = np.random.default_rng(seed)
    for x in _poses(params, 5, seed):
        a, _, m = _dense(x, params, 0.0)
        t_min = float(rng.uniform(0.0, m.max()))
        r = feasible.feasible_self_motion(x, params, t_min)
        a, inside, m = _dense(x, params, t_min)
        step = a[1] - a[0]
        mine = np.zeros(len(a), bool)
        for lo, hi in r.intervals:
            mine |= (a >= lo) & (a <= hi)
            model = feasible.SelfMotionModel(params)
            for end, sign in ((lo, -1.0), (hi, 1.0)):
                near = np.array([[end - sign * 1e-12, end + sign * 1e-12]])
                if params.l0c < end < params.l0c + params.delta_ec:
                    _, T, ok = model.evaluate(x[None], near)
                    feas = ok & (T.min(axis=-1) >= t_min)
                    assert feas[0, 0] and not feas[0, 1], (end, t_min)
        differ = np.flatnonzero(mine != inside)
        for i in differ:  # only next to an end, within one scan step
            assert min(abs(a[i] - e) for iv in r.intervals for e in iv) <= step
        assert r.best_min_pull >= m.max() - 1e-9
        assert r.best_min_pull <= m.max() + 1e-6 + 200.0 * step


def test_no_feasible_self_motion_above_the_best_pull(params):
    """Just above the best min pull the feasible set is empty; just below it is not."""
    x = _poses(params, 1, 9)[0]
    best = feasible.feasible_self_motion(x, params).best_min_pull
    assert feasible.feasible_self_motion(x, params, best - 1e-6).feasible
    assert not feasible.feasible_self_motion(x, params, best + 1e-6).feasible


def test_the_paper_path_admits_at_most_4_48_N(params):
    """On the paper's path (every 5 mm) the largest T_min some self-motion holds everywhere is
    4.483 N, at R0 = 235 mm, phi = -27.7 deg (docs/tension-study.md)."""
    from tensegrity_sim.config.scenario import load_scenario
    from tensegrity_sim.config.tension import path_best_pulls

    pts, best = path_best_pulls(load_scenario("scenarios/paper_fig3.toml"))
    i = int(np.argmin(best))
    assert best[i] == pytest.approx(4.483, abs=1e-3)
    assert pts[i][1] == pytest.approx(0.235) and math.degrees(pts[i][2]) == pytest.approx(
        -27.7, abs=0.2
    )


def test_loaded_self_motion_points_reach_the_pose_with_the_given_a(params):
    """Each point of the loaded self-motion has forward_loaded(q) = x and Eq. 2's a(q) = a
    (1e-10), and its pulls are the loaded equilibrium's."""
    model = feasible.SelfMotionModel(params, TISSUE)
    q0 = np.array([0.32, 0.27, 0.10, 0.08])
    x = equilibrium.forward_loaded(q0, params, TISSUE)
    a0 = kinematics.cable_cross_spring(0.10, 0.08, params.L)
    A = np.array([[a0 - 2e-3, a0, a0 + 2e-3]])
    Q, T, ok = model.evaluate(x[None], A)
    assert ok.all()
    for q, t, a in zip(Q[0], T[0], A[0], strict=True):
        eq = equilibrium.equilibrium_loaded(q, params, TISSUE)
        assert np.abs(eq.pose - x).max() < 1e-10
        assert abs(kinematics.cable_cross_spring(q[2], q[3], params.L) - a) < 1e-10
        assert np.allclose(t, eq.actuator_tensions[2:], atol=1e-8)
