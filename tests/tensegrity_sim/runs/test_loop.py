"""The closed loop and `tensegrity-sim run`: files, determinism, failures, the paper's claims."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from controllers.model import kinematics
from tensegrity_sim.cli import main
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.runs.loop import COLUMNS, initial_configuration, simulate
from tensegrity_sim.runs.results import read_timeseries, write_run

SCEN = Path(__file__).resolve().parents[3] / "scenarios"
PAPER = SCEN / "paper_fig3.toml"
SHORT = {"sim.duration": 3.0}


@pytest.fixture(scope="module")
def paper_runs():
    """The full paper scenario, k = 0 (Eq. 13) and k = 1e6 (Eq. 14); ~7 s in all."""
    return {
        name: simulate(load_scenario(PAPER, v.set), progress=False)
        for name, v in ((v.name, v) for v in load_scenario(PAPER).variants)
    }


@pytest.mark.parametrize("path", sorted(SCEN.glob("*.toml")), ids=lambda p: p.name)
def test_every_scenario_loads_and_steps_without_warnings(path):
    """Each bundled scenario validates, and its first second runs cleanly (no warning, flip)."""
    log = simulate(load_scenario(path, {"sim.duration": 1.0}), progress=False)
    assert log.status == "ok", log.error
    assert np.isfinite(log.data).all()


def test_initial_configuration_is_the_h_a_optimum_at_A():
    """q0 reaches waypoint A exactly and is a stationary point of h_a along the self-motion."""
    s = load_scenario(PAPER)
    q0 = initial_configuration(s)
    np.testing.assert_allclose(kinematics.forward(q0, s.params), [0.0, 0.265, 0.0], atol=1e-12)
    assert kinematics.is_admissible(q0, s.params)


@pytest.mark.parametrize(
    "over",
    [{"controller.p1": 2.0}, {"rcm.point": [0.0, 0.51]}, {"robot.lp": 0.025},
     {"path.waypoint": [{"name": "A", "R0": 0.22, "phi": 0.1},
                        {"name": "B", "R0": 0.22, "phi": -0.1}]}],
    ids=["cost-setting", "rcm", "robot", "first-waypoint"],
)  # fmt: skip
def test_the_kept_q0_is_the_optimum_of_each_scenario(over):
    """q0 kept per process (a sweep's points share it) is what the IK gives for that very
    scenario, and a change of a cost setting, the RCM, the robot or the first waypoint is a
    new q0, not the kept one; a change of the law's gains keeps it."""
    from controllers.laws import ik
    from controllers.laws.registry import make_cost
    from tensegrity_sim.config.path import pose_from_rcm

    base = load_scenario(PAPER)
    q_base = initial_configuration(base)
    assert np.array_equal(initial_configuration(base.with_overrides({"controller.k": 5.0})),
                          q_base)  # fmt: skip
    s = base.with_overrides(over)
    w = s.path.waypoints[0]
    x0 = pose_from_rcm(w.R0, w.phi, s.path.rcm, s.path.convention)
    h = make_cost(s.initial.cost, s.params, **s.cost_settings(s.initial.cost).to_dict())
    q = initial_configuration(s)
    assert np.array_equal(q, ik.self_motion_optimum(x0, s.params, h))
    assert not np.array_equal(q, q_base)


def test_run_writes_the_documented_files(tmp_path):
    """run writes timeseries.csv (header, SI columns), states.npy, summary.json, scenario.toml."""
    out = tmp_path / "run"
    assert main(["run", str(PAPER), "--set", "sim.duration=2.0", "--out", str(out), "--quiet"]) == 0
    for f in ("timeseries.csv", "states.npy", "summary.json", "scenario.toml"):
        assert (out / f).exists()
    ts = read_timeseries(out / "timeseries.csv")
    required = ["t", "x", "y", "phi", "x_ref", "y_ref", "phi_ref", "rho_b1", "rho_b2", "rho_c1",
                "rho_c2", "cmd_b1", "cmd_b2", "cmd_c1", "cmd_c2", "tension_c1", "tension_c2",
                "h", "radius_error", "angle_error"]  # fmt: skip
    assert set(required) <= set(ts) and list(ts) == list(COLUMNS)
    assert len(ts["t"]) == 501 and np.allclose(np.diff(ts["t"]), 1 / 250)
    s = json.loads((out / "summary.json").read_text())
    for k in ("mean_radius_error_mm", "max_radius_error_mm", "mean_angle_error_deg",
              "max_angle_error_deg", "mean_axis_error_deg", "saturation_fraction",
              "min_cable_tension_N", "spring_range_violations", "sim_time_s", "wall_time_s",
              "real_time_factor", "scenario", "scenario_hash", "version"):  # fmt: skip
        assert k in s
    assert len(s["saturation_fraction"]) == 4 and s["status"] == "ok"
    states = np.load(out / "states.npy", allow_pickle=False)
    assert states.shape[0] == 501 and np.allclose(states[:, 0], ts["t"], rtol=1e-11, atol=0)


def test_summary_is_recomputed_independently_from_the_csv(tmp_path):
    """Metrics recomputed with plain numpy from timeseries.csv equal summary.json."""
    s = load_scenario(PAPER, {"sim.duration": 20.0, "controller.k": 0.0})
    summary = write_run(tmp_path, s, simulate(s, progress=False))
    ts = read_timeseries(tmp_path / "timeseries.csv")
    # paper convention: the tool from O_m to O_RCM is (sin phi, cos phi)
    dx, dy = 0.0 - ts["x"], 0.5 - ts["y"]
    r = np.hypot(dx, dy)
    radius = np.abs(r - ts["R0_ref"])
    angle = np.abs(ts["phi"] - ts["phi_ref"])
    axis = np.arccos(np.clip((np.sin(ts["phi"]) * dx + np.cos(ts["phi"]) * dy) / r, -1, 1))
    assert summary["mean_radius_error_mm"] == pytest.approx(radius.mean() * 1e3, rel=1e-9)
    assert summary["max_radius_error_mm"] == pytest.approx(radius.max() * 1e3, rel=1e-9)
    assert summary["mean_angle_error_deg"] == pytest.approx(np.degrees(angle.mean()), rel=1e-9)
    assert summary["max_angle_error_deg"] == pytest.approx(np.degrees(angle.max()), rel=1e-9)
    assert summary["mean_axis_error_deg"] == pytest.approx(np.degrees(axis.mean()), rel=1e-6)
    sat = [ts[f"sat_{a}"].mean() for a in ("b1", "b2", "c1", "c2")]
    assert summary["saturation_fraction"] == pytest.approx(sat, abs=1e-15)
    tmin = min(ts["tension_c1"].min(), ts["tension_c2"].min())
    assert summary["min_cable_tension_N"] == pytest.approx(tmin, rel=1e-9)
    # the x*, phi* columns are the path's reference (RCM convention 'paper')
    np.testing.assert_allclose(ts["x_ref"], -ts["R0_ref"] * np.sin(ts["phi_ref"]), atol=1e-12)


def test_run_of_the_resolved_scenario_reproduces_exactly(tmp_path):
    """`run DIR/scenario.toml` gives byte-identical timeseries and equal metrics."""
    a, b = tmp_path / "a", tmp_path / "b"
    args = ["--set", "sim.duration=2.0", "--set", "feedback.kind=pose",
            "--set", "feedback.noise_position=1e-5", "--quiet"]  # fmt: skip
    assert main(["run", str(PAPER), "--out", str(a), *args]) == 0
    assert main(["run", str(a / "scenario.toml"), "--out", str(b), "--quiet"]) == 0
    assert (a / "timeseries.csv").read_bytes() == (b / "timeseries.csv").read_bytes()
    sa, sb = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    for k in ("wall_time_s", "real_time_factor"):
        sa.pop(k), sb.pop(k)
    assert sa == sb


def test_pose_feedback_noise_is_seeded():
    """Noisy pose feedback is identical for one seed and different for another."""
    over = {**SHORT, "feedback.kind": "pose", "feedback.noise_position": 1e-4}
    a = simulate(load_scenario(PAPER, over), progress=False).data
    b = simulate(load_scenario(PAPER, over), progress=False).data
    c = simulate(load_scenario(PAPER, {**over, "seed": 1}), progress=False).data
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_divergence_stops_with_a_clear_message_and_keeps_the_log(tmp_path):
    """An unstable gain flips the mechanism: the run stops, keeps its rows, is marked failed."""
    out = tmp_path / "bad"
    unstable = ["controller.units=si", "controller.P=[1000.0, 1000.0, 1000.0]", "sim.duration=5.0"]
    sets = [a for s in unstable for a in ("--set", s)]
    code = main(["run", str(PAPER), "--out", str(out), "--quiet", *sets])
    assert code == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and "branch flip" in s["error"]
    ts = read_timeseries(out / "timeseries.csv")
    assert 0 < len(ts["t"]) < 1251 and s["rows"] == len(ts["t"])


def test_commands_are_clipped_and_counted_as_saturation(paper_runs):
    """Commands never leave the joint box; clipped ticks are exactly the ones at a limit."""
    p = load_scenario(PAPER).params
    col = {n: i for i, n in enumerate(COLUMNS)}
    for log in paper_runs.values():
        cmd = log.data[:, [col[f"cmd_{a}"] for a in ("b1", "b2", "c1", "c2")]]
        sat = log.data[:, [col[f"sat_{a}"] for a in ("b1", "b2", "c1", "c2")]] > 0
        assert np.all(cmd >= np.array(p.q_min)) and np.all(cmd <= np.array(p.q_max))
        at_limit = (cmd == np.array(p.q_min)) | (cmd == np.array(p.q_max))
        assert np.array_equal(sat, at_limit)


def _metrics(log, scenario):
    from tensegrity_sim.runs.metrics import summary_metrics

    c = {n: i for i, n in enumerate(COLUMNS)}
    D = log.data
    return summary_metrics(
        D[:, 1:4], D[:, c["R0_ref"]], D[:, c["phi_ref"]],
        D[:, [c[f"sat_{a}"] for a in ("b1", "b2", "c1", "c2")]],
        D[:, [c["tension_c1"], c["tension_c2"]]],
        D[:, [c[n] for n in COLUMNS if n.startswith("spring_")]],
        scenario.params, scenario.path.rcm, scenario.path.convention,
    )  # fmt: skip


def test_paper_reproduction_k_nonzero_avoids_saturation(paper_runs):
    """Eq. 14 (k = 1e6): no saturation, mean radius error <= 0.45 mm, angle <= 0.25 deg."""
    log = paper_runs["k1e6"]
    assert log.status == "ok"
    m = _metrics(log, load_scenario(PAPER))
    assert m["saturation_fraction"] == [0.0, 0.0, 0.0, 0.0]
    assert m["mean_radius_error_mm"] <= 0.45
    assert m["mean_angle_error_deg"] <= 0.25
    assert m["min_cable_tension_N"] > 0 and m["spring_range_violations"]["any_fraction"] == 0


def test_paper_reproduction_k_zero_saturates_the_bars(paper_runs):
    """Eq. 13 (k = 0): the bar actuators saturate and the radius error exceeds Eq. 14's."""
    s = load_scenario(PAPER)
    m0 = _metrics(paper_runs["k0"], s)
    m1 = _metrics(paper_runs["k1e6"], s)
    assert paper_runs["k0"].status == "ok"
    assert m0["saturation_fraction"][0] > 0 or m0["saturation_fraction"][1] > 0
    assert m0["mean_radius_error_mm"] > m1["mean_radius_error_mm"]


def test_sns_and_global_plan_runs_report_in_their_summary(tmp_path):
    """A hard-limit run reports its infeasible ticks, a planned run its plan, in summary.json."""
    for law in ("sns", "global_plan"):
        out = tmp_path / law
        args = ["--set", f"controller.law={law}", "--set", "sim.duration=2.0", "--quiet"]
        assert main(["run", str(PAPER), "--out", str(out), *args]) == 0
        s = json.loads((out / "summary.json").read_text())
        if law == "sns":
            assert s["controller_report"]["ticks"] == s["rows"]
            assert s["controller_report"]["infeasible_ticks"] == 0
        else:
            assert s["plan"]["cost"] == "joint_limits" and s["plan"]["min_joint_margin_mm"] > 0
        assert s["saturation_fraction"] == [0.0, 0.0, 0.0, 0.0]
