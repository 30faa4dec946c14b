"""Tension in every report: per-cable pulls, time below T_min and margins in the summary (and
across chunks), no "-0" in summary.md, T_min on tensions.png, the environments' pull margin,
and the law's barrier holding in the plant."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from controllers.model.tension import pull_terms
from tensegrity_sim.config import physics
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.plant.tick import ClosedLoop
from tensegrity_sim.preparation.registry import prepare
from tensegrity_sim.runs import metrics
from tensegrity_sim.runs.loop import build_controller, initial_configuration
from tensegrity_sim.runs.tables import summary_markdown

ROOT = Path(__file__).resolve().parents[3]
PAPER = ROOT / "scenarios" / "paper_fig3.toml"


def _metrics(T, t, min_pull, t_start=None):
    n = len(t)
    x = np.tile([0.0, 0.265, 0.0], (n, 1))
    return metrics.summary_metrics(x, np.full(n, 0.235), np.zeros(n), np.zeros((n, 4)), T,
                                   np.full((n, 6), 0.15), load_scenario(PAPER).params,
                                   (0.0, 0.5), "paper", t=t, t_start=t_start,
                                   min_pull=min_pull)  # fmt: skip


def _trapezoid(f: np.ndarray, t: np.ndarray) -> float:
    # the rule written out (np.trapezoid is numpy >= 2 only; the floor is 1.26)
    f, t = np.asarray(f, dtype=float), np.asarray(t, dtype=float)
    return float(np.sum(np.diff(t) * (f[1:] + f[:-1]) / 2))


def test_pull_metrics_per_cable_and_their_combination_over_chunks():
    """Least pulls, time below T_min (trapezoid of the indicator), margins after 1 s, per
    cable; the metrics of two chunks combine into the whole run's (COMBINE's rules)."""
    t = np.arange(0.0, 3.0, 0.004)
    T = np.column_stack([3.0 + np.sin(4 * t), np.full(len(t), 5.0)])
    whole = _metrics(T, t, 2.5)
    below = (T[:, 0] < 2.5).astype(float)
    assert whole["cable_time_below_min_pull_s"]["c1"] == pytest.approx(_trapezoid(below, t))
    assert whole["cable_time_below_min_pull_s"]["c2"] == 0.0
    assert whole["cable_min_pull_N"] == {"c1": pytest.approx(2.0, abs=1e-5), "c2": 5.0}
    late = t >= 1.0
    assert whole["tension_margin_N"]["c1"] == pytest.approx(T[late, 0].min() - 2.5)
    k = 400
    parts = [(k, _metrics(T[:k], t[:k], 2.5)), (len(t) - k, _metrics(T[k:], t[k:], 2.5, 0.0))]
    seam = _metrics(T[k - 1 : k + 1], t[k - 1 : k + 1], 2.5, 0.0)
    comb = metrics.combine_metrics(parts, [seam])
    for key in ("cable_min_pull_N", "cable_min_pull_after_1s_N", "tension_margin_N"):
        assert comb[key] == whole[key], key
    for c in ("c1", "c2"):
        assert comb["cable_time_below_min_pull_s"][c] == pytest.approx(
            whole["cable_time_below_min_pull_s"][c], abs=1e-12
        )


def test_with_t_min_0_the_time_below_is_the_slack_time():
    """T_min = 0 counts the time a cable is slack (pull < SLACK_N), not pulls below 0."""
    t = np.arange(0.0, 2.0, 0.004)
    T = np.column_stack([np.where(t > 1.5, 0.0, 3.0), np.full(len(t), 4.0)])
    m = _metrics(T, t, 0.0)
    slack = (t > 1.5).astype(float)
    assert m["cable_time_below_min_pull_s"]["c1"] == pytest.approx(_trapezoid(slack, t))
    assert m["cable_time_below_min_pull_s"]["c2"] == 0.0


def test_summary_md_prints_a_slack_cable_as_0_never_minus_0():
    """A min pull of -0.0 (minus a servo force of 0) is printed as 0."""
    run = {"status": "ok", "min_cable_tension_N": -0.0, "min_cable_tension_after_1s_N": -0.0,
           "cable_min_pull_after_1s_N": {"c1": -0.0, "c2": 2.0}, "min_pull_setting_N": 0.0,
           "tension_margin_N": {"c1": -0.0, "c2": 2.0}}  # fmt: skip
    md = summary_markdown({"scenario": "s", "variants": ["a"], "runs": {"a": run}})
    assert "| -0 " not in md and "| -0 |" not in md
    assert "| min cable tension [N] | 0 |" in md


def test_summary_md_has_the_qp_rows_only_when_a_run_is_a_qp_laws():
    """The QP's infeasible / relaxed / fallback rows appear when some run reports them (a
    tension_qp run), with a dash for the other runs, and not at all otherwise."""
    eq14 = {"status": "ok", "min_pull_setting_N": 0.0}
    qp = {**eq14, "controller_report": {"qp_ticks": 5, "infeasible_ticks": 2,
                                        "pull_relaxed_ticks": 0, "fallback_ticks": 1}}  # fmt: skip
    md = summary_markdown({"scenario": "s", "variants": ["a"], "runs": {"a": eq14}})
    assert "tension_qp:" not in md and "| T_min (tension.min_pull) [N] | 0 |" in md
    md = summary_markdown({"scenario": "s", "variants": ["a", "b"], "runs": {"a": eq14, "b": qp}})
    assert "| tension_qp: task infeasible, least-violating [ticks] | — | 2 |" in md
    assert "| tension_qp: solver fallback [ticks] | — | 1 |" in md


def test_the_environment_reports_the_pull_margin_as_a_constraint_cost():
    """info["pull_margin"] = the smaller pull - T_min and info["constraint_cost"] =
    max(0, -margin) at every step."""
    from tensegrity_sim.envs.core import RcmTracking

    env = RcmTracking(load_scenario(PAPER, {"tension.min_pull": 2.0, "sim.duration": 0.1}))
    env.reset(0)
    for _ in range(5):
        r = env.step(np.zeros(4))
        f = r.info
        act = env.loop.plant.ids.actuator  # the servo forces of c1, c2: minus the pulls
        pulls = [-env.last_record.actuator_force[act[i]] for i in (2, 3)]
        assert f["pull_margin"] == pytest.approx(min(pulls) - 2.0)
        assert f["constraint_cost"] == max(0.0, -f["pull_margin"])


def test_barrier_holds_in_the_plant_up_to_the_servo_lag():
    """Ramp drives, T_min = 4 N (the path admits 4.48 N; Eq. 14 keeps only 2.38 N), the default
    gamma = 0.1, the first 25 s of the paper's path: after every tick the QP answered without
    relaxing, the model's pulls at the next measured lengths are >= T_min - 1e-3 N (the
    linearisation error; measured: >= T_min + 1.8e-5 N) and both plant pulls >= T_min - 0.05 N
    (measured: 0.021 N below at worst, the model-plant gap at most 0.030 N: the cable servos'
    damping on the cables' rates, which the static model does not hold; with hold drives the
    gap is 1.32 N, kp rho_dot dt; docs/tension-study.md). On the legacy physics, whose pulls
    under ramp drives are the converged reference's (RK4 at 0.125 ms: 3.979 N, legacy 3.979 N);
    the standard physics reports its discrete steps' applied force, 3.997 N (its start-of-step
    servo force was 3.603 N: docs/integration.md, "Pulls under ramp drives")."""
    over = {**physics.named("legacy"), "controller.law": "tension_qp", "tension.min_pull": 4.0,
            "drive.model": "ramp", "sim.duration": 25.0}  # fmt: skip
    s = load_scenario(PAPER, over)
    loop = ClosedLoop(s)
    plan = prepare(s)
    loop.reset(initial_configuration(s, plan))
    c = build_controller(s, plan)
    act = loop.plant.ids.actuator
    p = s.params
    worst, worst_model, active = np.inf, np.inf, 0
    for _ in range(loop.ticks):
        obs = loop.observe()
        r, ref = obs.reading, obs.ref
        c.set_time(r.t)
        before = dict(c.stats)
        rec = loop.step(c.velocity_list(r.q, obs.feedback, ref.x, ref.xdot))
        assert rec.error is None
        relaxed = sum(c.stats[k] - before[k] for k in ("fallback_ticks", "relaxed_ticks",
                                                         "pull_relaxed_ticks"))  # fmt: skip
        if relaxed == 0 and r.t >= 1.0:
            worst = min(worst, -rec.actuator_force[act[2]], -rec.actuator_force[act[3]])
            q = loop.observe().reading.q  # the lengths the next tick measures
            worst_model = min(worst_model, *pull_terms(q[2], q[3], p.K, p.l0c, p.L)[:2])
        active += c.stats["qp_ticks"] - before["qp_ticks"]
    assert active > 1000  # the barrier was active on the arc (measured: 2155 of 6251 ticks)
    assert worst_model >= 4.0 - 1e-3
    assert worst >= 4.0 - 0.05


def test_the_fast_paths_goal_variant_meets_the_goal():
    """tension_fast's shape_lag_blend_ramp meets the 50 mm/s goal: <= 0.1 mm, <= 0.05 deg, no
    saturation, every cable >= T_min = 1 N after the first second (docs/tension-study.md)."""
    from tensegrity_sim.runs.loop import simulate

    base = load_scenario(ROOT / "scenarios" / "tension_fast.toml")
    (variant,) = [v for v in base.variants if v.name == "shape_lag_blend_ramp"]
    s = load_scenario(ROOT / "scenarios" / "tension_fast.toml", dict(variant.set))
    assert s.path.speed == 0.05 and s.sim.control_rate == 250 and s.tension.min_pull == 1.0
    m = metrics.log_metrics(s, simulate(s, progress=False))
    assert m["mean_radius_error_mm"] <= 0.1 and m["mean_angle_error_deg"] <= 0.05
    assert m["saturation_any_fraction"] == 0.0
    assert m["min_cable_tension_after_1s_N"] >= 1.0
