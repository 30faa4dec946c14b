"""The sampled tension-feasible self-motion of a stack (``controllers.laws.stack_feasible``):
against the exact one-dimensional answer, on the manifold, seeded and deterministic."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from controllers.laws import stack_feasible as sf
from controllers.laws import stack_ik
from controllers.model import stack_kinematics as sk
from controllers.model import stack_statics as ss
from controllers.model.feasible import best_min_pulls
from controllers.model.params import Params
from controllers.model.robotfile import load_robot
from controllers.model.stack import Stack
from tensegrity_sim.config.path import pose_from_rcm

ROBOTS = Path(__file__).resolve().parents[3] / "scenarios" / "robots"
RCM = (0.0, 0.5)
# the paper path's corners A to E and a point between (R0 [m], phi [deg])
POSES = [(0.235, 0.0), (0.235, -35.0), (0.2, -35.0), (0.2, 35.0), (0.235, 35.0), (0.22, 10.0)]
GAP = 1e-3  # [N]: the sampled best within this of the exact one (measured: at most 3.2e-4 N)


def _x(R0: float, phi_deg: float) -> np.ndarray:
    return pose_from_rcm(R0, np.radians(phi_deg), RCM, "paper")


def test_the_paper_robot_as_a_stack_approaches_the_exact_best_from_below():
    """For the paper's robot written as a stack (d = 1) the sampled best least pull is at most
    the exact one (``feasible.best_min_pulls``) and within GAP of it at every test pose."""
    p = Params()
    st = Stack.from_params(p)
    gaps = []
    for R0, phi in POSES:
        x = _x(R0, phi)
        exact = best_min_pulls(x[None], p).pull[0]
        got = sf.sample_self_motion(x, st, 3.0)
        assert got.dimension == 1
        assert got.best_min_pull <= exact + 1e-9
        gaps.append(exact - got.best_min_pull)
    assert max(gaps) < GAP, gaps


def test_the_local_search_only_improves_on_the_region():
    """More rounds of the local search never lower the best found (the same region's draws)."""
    st = load_robot(ROBOTS / "bars_cables_cables.toml")
    x = _x(0.235, -35.0)
    bests = [sf.sample_self_motion(x, st, 3.0, rounds=r).best_min_pull for r in (0, 4, 12)]
    assert bests[0] <= bests[1] <= bests[2]


@pytest.mark.parametrize("name", ["bars_cables_cables", "four_stage"])
def test_the_best_is_an_admissible_point_of_the_self_motion(name):
    """q_best reaches the pose (1e-10), is admissible and its least cable pull is the best;
    the counts are consistent and d = 2N - 3."""
    st = load_robot(ROBOTS / f"{name}.toml")
    x = _x(0.2, -35.0)
    r = sf.sample_self_motion(x, st, 3.0)
    assert r.dimension == st.n_actuators - 3
    assert np.abs(sk.forward(r.q_best, st) - x).max() < 1e-10
    assert ss.is_admissible(r.q_best, st)
    assert sf.least_pulls(r.q_best[None], st)[0][0] == r.best_min_pull
    assert 0 <= r.feasible <= r.admissible <= r.samples and r.admissible > 0


def test_same_seed_same_numbers_and_seeds_differ():
    """The same seed gives identical results; another seed another sample (a valid one)."""
    st = load_robot(ROBOTS / "tapered3.toml")
    x = _x(0.235, 0.0)
    a, b = sf.sample_self_motion(x, st, 3.0, seed=3), sf.sample_self_motion(x, st, 3.0, seed=3)
    assert a.best_min_pull == b.best_min_pull and np.array_equal(a.q_best, b.q_best)
    assert (a.admissible, a.feasible) == (b.admissible, b.feasible)
    c = sf.sample_self_motion(x, st, 3.0, seed=4)
    assert not np.array_equal(a.q_best, c.q_best) and np.isfinite(c.best_min_pull)


def test_the_feasible_share_falls_as_t_min_rises():
    """share(T_min) is non-increasing in T_min on the same draws, 1 at T_min = 0 (every
    admissible gravity-free configuration has taut cables), 0 above the best found."""
    st = load_robot(ROBOTS / "tapered3.toml")
    x = _x(0.2, 35.0)
    shares = [sf.sample_self_motion(x, st, t, rounds=0).fraction_feasible for t in (0, 2, 4, 6)]
    assert shares[0] == 1.0 and all(a >= b for a, b in itertools.pairwise(shares))
    best = sf.sample_self_motion(x, st, 0.0, rounds=0).best_min_pull
    assert sf.sample_self_motion(x, st, best + 1e-6, rounds=0).feasible == 0


def test_max_pull_counts_only_configurations_below_it():
    """T_max below every sampled largest pull leaves nothing feasible."""
    st = load_robot(ROBOTS / "tapered3.toml")
    r = sf.sample_self_motion(_x(0.2, 35.0), st, 0.0, max_pull=1e-3, rounds=0)
    assert r.admissible > 0 and r.feasible == 0


def test_an_unreachable_pose_has_no_self_motion():
    """A pose beyond the stack's reach: dimension 0, best -inf, nothing admissible."""
    st = load_robot(ROBOTS / "tapered3.toml")
    r = sf.sample_self_motion(np.array([0.0, 2.0, 0.0]), st, 1.0)
    assert r.dimension == 0 and r.best_min_pull == -np.inf and r.admissible == 0
    assert r.fraction_feasible == 0.0 and np.isnan(r.q_best).all()


def test_project_many_lands_on_the_manifold_as_project_does(rng):
    """Batched Newton: every converged row reaches the pose to 1e-10, and where the scalar
    ``stack_ik.project`` converges from the same start the two agree to 1e-9 m."""
    st = load_robot(ROBOTS / "four_stage.toml")
    x = _x(0.22, 10.0)
    ok, q0 = stack_ik.reach(x, st)
    assert ok
    starts = q0 + rng.normal(0.0, 5e-3, (40, st.n_actuators))
    Q = sf.project_many(starts, x, st)
    done = np.isfinite(Q).all(axis=1)
    assert done.sum() >= 30
    assert np.abs(sk.forward(Q[done], st) - x).max() < 1e-10
    for s, q in zip(starts[done][:10], Q[done][:10], strict=True):
        ref = stack_ik.project(s, x, st)
        if ref is not None:
            assert np.abs(ref - q).max() < 1e-9
