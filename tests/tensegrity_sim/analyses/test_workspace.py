"""Workspace map, self-motion range and path clearance (tensegrity_sim.analyses.workspace).

The map is checked against the single-pose ``reach`` and against ``ik.self_motion_optimum``
(an independent Newton/descent search on the manifold), for both RCM conventions; the
figure and the ``workspace`` sub-command are checked for their files.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest

from controllers.errors import InadmissibleError
from controllers.laws.costs import JointLimitCost
from controllers.laws.ik import self_motion_optimum
from controllers.model import kinematics
from controllers.model.params import Params
from tensegrity_sim.analyses.self_motion import manifold_stats
from tensegrity_sim.analyses.workspace import map_to_json, path_clearance, workspace_map
from tensegrity_sim.analyses.workspace_figures import plot_workspace
from tensegrity_sim.cli.workspace import add_parser as add_workspace_parser
from tensegrity_sim.config.path import CONVENTIONS, pose_from_rcm
from tensegrity_sim.config.reachability import joint_margin, reach, violation
from tensegrity_sim.config.scenario import load_scenario

SEED = 23_2021  # every random draw in this module derives from this
P = Params()
RCM = (0.0, 0.5)
SCEN = "scenarios/paper_fig3.toml"


def random_grid(seed: int, n: int = 9) -> tuple[np.ndarray, np.ndarray]:
    """Sorted random R0 in [40, 300] mm and phi in [-50, 50] deg (covers both sides of the
    boundary)."""
    rng = np.random.default_rng(seed)
    return np.sort(rng.uniform(0.04, 0.30, n)), np.sort(np.radians(rng.uniform(-50, 50, n)))


@pytest.mark.parametrize("convention", CONVENTIONS)
def test_map_agrees_with_reach_at_random_poses(convention):
    """Every cell's reachability and admissible a-range equal reach() on the same a grid."""
    R0, phi = random_grid(SEED)
    m = workspace_map(P, RCM, convention, R0, phi, n_a=801)
    assert m.reachable.any() and not m.reachable.all()  # both sides of the boundary sampled
    for i, r in enumerate(R0):
        for j, f in enumerate(phi):
            ref = reach(pose_from_rcm(r, f, RCM, convention), P, n_a=801)
            assert m.reachable[i, j] == ref.ok
            if ref.ok:
                assert (m.a_min[i, j], m.a_max[i, j]) == ref.a_range
            else:
                assert math.isnan(m.a_min[i, j]) and m.arc_length[i, j] == 0.0


@pytest.mark.parametrize("convention", CONVENTIONS)
def test_map_feasibility_agrees_with_self_motion_optimum(convention):
    """Reachable cells have an h_a-optimal admissible q at that pose; clearly unreachable ones
    (closest grid configuration > 1 mm outside the limits) make the IK raise."""
    R0, phi = random_grid(SEED + 1, n=8)
    m = workspace_map(P, RCM, convention, R0, phi)
    cost = JointLimitCost(P)
    cells = [(i, j) for i in range(len(R0)) for j in range(len(phi))]
    rng = np.random.default_rng(SEED + 3)
    rng.shuffle(cells)
    ok = [c for c in cells if m.reachable[c]][:6]
    out = [
        c
        for c in cells
        if not m.reachable[c]
        and violation(reach(pose_from_rcm(R0[c[0]], phi[c[1]], RCM, convention), P)
                      .q_closest[None], P)[0] > 1e-3
    ][:3]  # fmt: skip
    assert len(ok) == 6 and len(out) == 3
    for i, j in ok:
        x = pose_from_rcm(R0[i], phi[j], RCM, convention)
        q = self_motion_optimum(x, P, cost)
        assert kinematics.is_admissible(q, P)
        np.testing.assert_allclose(kinematics.forward(q, P), x, atol=1e-10)
    for i, j in out:
        with pytest.raises(InadmissibleError):
            self_motion_optimum(pose_from_rcm(R0[i], phi[j], RCM, convention), P, cost)


def test_self_motion_range_converges_and_bounds_the_chord():
    """The admissible arc length is an inner estimate that converges with the a grid (it
    misses at most one grid step at each end), exceeds the chord between its end
    configurations, and a_length = a_max - a_min on a single interval."""
    x = pose_from_rcm(np.array([0.235, 0.200]), np.radians([-20.0, 10.0]), RCM, "paper")
    coarse, fine = manifold_stats(x, P, 401), manifold_stats(x, P, 3201)
    assert coarse.reachable.all() and (coarse.components == 1).all()
    a = np.linspace(P.l0c, P.l0c + P.delta_ec, 401)
    for k in range(2):
        q = kinematics.inverse(x[k], a, P)
        step = np.nanmax(np.linalg.norm(np.diff(q, axis=0), axis=1))  # longest grid step [m]
        assert coarse.arc_length[k] <= fine.arc_length[k] + 1e-12
        assert fine.arc_length[k] - coarse.arc_length[k] <= 2 * step
    np.testing.assert_allclose(coarse.a_length, coarse.a_max - coarse.a_min, rtol=1e-12)
    for k in range(2):
        ends = kinematics.inverse(x[k], np.array([coarse.a_min[k], coarse.a_max[k]]), P)
        assert coarse.arc_length[k] >= np.linalg.norm(ends[1] - ends[0]) - 1e-12


def test_best_margin_is_the_best_admissible_configuration():
    """best_margin is at least the brute-force maximum over the grid samples that
    kinematics.admissibility (the list-of-violations check) accepts, at most the maximum on a
    100x finer grid, and attained by an admissible configuration at a_best."""
    rng = np.random.default_rng(SEED + 2)
    n_a = 61
    a = np.linspace(P.l0c, P.l0c + P.delta_ec, n_a)
    fine = np.linspace(P.l0c, P.l0c + P.delta_ec, 100 * (n_a - 1) + 1)
    lo, hi = np.asarray(P.q_min), np.asarray(P.q_max)
    seen = 0
    for _ in range(8):
        x = pose_from_rcm(rng.uniform(0.1, 0.25), math.radians(rng.uniform(-30, 30)), RCM,
                          "normal")  # fmt: skip
        st = manifold_stats(x, P, n_a)
        best = -math.inf
        for q in kinematics.inverse(x, a, P):
            if np.all(np.isfinite(q)) and not kinematics.admissibility(q, P):
                best = max(best, float(np.min(np.minimum(q - lo, hi - q))))
        if not st.reachable[0]:
            assert best == -math.inf
            continue
        qf = kinematics.inverse(x, fine, P)
        okf = kinematics.is_admissible(np.nan_to_num(qf, nan=-1.0), P)
        assert best - 1e-15 <= st.best_margin[0] <= joint_margin(qf[okf], P).max() + 1e-12
        q_best = kinematics.inverse(x, st.a_best[0], P)
        assert kinematics.is_admissible(q_best, P)
        assert joint_margin(q_best, P) == pytest.approx(st.best_margin[0], abs=1e-15)
        seen += 1
    assert seen >= 4


def test_conventions_are_mirror_symmetric_and_agree_at_zero_angle():
    """The robot is mirror symmetric, so each convention's map is symmetric in phi, and the
    two conventions coincide at phi = 0."""
    R0 = np.linspace(0.1, 0.28, 7)
    phi = np.radians(np.linspace(-40, 40, 9))
    maps = {c: workspace_map(P, RCM, c, R0, phi) for c in CONVENTIONS}
    for m in maps.values():
        np.testing.assert_array_equal(m.reachable, m.reachable[:, ::-1])
        np.testing.assert_allclose(m.arc_length, m.arc_length[:, ::-1], rtol=1e-9, atol=1e-12)
    a, b = maps["paper"], maps["normal"]
    np.testing.assert_array_equal(a.reachable[:, 4], b.reachable[:, 4])
    np.testing.assert_allclose(a.arc_length[:, 4], b.arc_length[:, 4], rtol=1e-12)
    assert not np.array_equal(a.reachable, b.reachable)  # they differ away from phi = 0


def test_path_clearance_locates_the_boundary():
    """Along the paper path every point is reachable, and R0 + clearance_out is the boundary:
    reachable 0.1 mm inside it, unreachable 0.1 mm beyond."""
    s = load_scenario(SCEN)
    pc = path_clearance(s.path, P, step=0.02)
    assert pc.stats.reachable.all()
    i = int(np.argmin(pc.clearance_out))
    c = pc.clearance_out[i]
    assert 0 < c < 0.06
    for d, ok in ((-1e-4, True), (1e-4, False)):
        x = pose_from_rcm(pc.R0[i] + c + d, pc.phi[i], s.path.rcm, s.path.convention)
        assert reach(x, P, n_a=401).ok == ok
    closest = pc.closest()
    assert closest["radial_clearance_out_mm"]["value"] == pytest.approx(c * 1e3)
    assert closest["self_motion_arc_mm"]["segment"] in pc.labels


def test_joint_margin_signs():
    """joint_margin is the distance to the nearest stroke end: positive inside, negative
    outside, -inf for a configuration that does not close."""
    q = np.array([[0.25, 0.30, 0.05, 0.10], [0.195, 0.3, 0.05, 0.1], [np.nan] * 4])
    np.testing.assert_allclose(joint_margin(q, P)[:2], [0.03, -0.005], atol=1e-15)
    assert joint_margin(q, P)[2] == -math.inf


def test_figure_json_and_subcommand_write_their_files(tmp_path, capsys):
    """plot_workspace writes PNG and SVG atomically; the workspace sub-command writes
    workspace.png/.svg/.json (grid data, no NaN) and prints the fraction reachable and where
    the path comes closest to the boundary."""
    m = workspace_map(P, RCM, "paper", np.linspace(0.05, 0.3, 12), np.radians(np.linspace(
        -45, 45, 13)))  # fmt: skip
    fig = plot_workspace(m, load_scenario(SCEN).path, [tmp_path / "a.png", tmp_path / "a.svg"])
    assert fig.axes and (tmp_path / "a.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "<svg" in (tmp_path / "a.svg").read_text()
    json.dumps(map_to_json(m), allow_nan=False)

    ap = argparse.ArgumentParser()
    add_workspace_parser(ap.add_subparsers(dest="command"))
    out = tmp_path / "ws"
    args = ap.parse_args(["workspace", SCEN, "--out", str(out), "--n-R0", "11", "--n-phi", "9",
                          "--n-a", "101"])  # fmt: skip
    assert args.func(args) == 0
    for f in ("workspace.png", "workspace.svg", "workspace.json"):
        assert (out / f).stat().st_size > 0
    data = json.loads((out / "workspace.json").read_text())
    assert [mp["convention"] for mp in data["maps"]] == ["paper", "normal"]
    assert np.array(data["maps"][0]["reachable"]).shape == (11, 9)
    text = capsys.readouterr().out
    assert "% reachable" in text and "least self-motion left" in text
