"""The redundancy study: its cases are scenario files run by the batch runner, and its tables
come from the run folders (the figures of metrics.summary_metrics)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from tensegrity_sim import ConfigError
from tensegrity_sim.analyses import study
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.runs.results import read_summary

SCEN = Path(__file__).resolve().parents[3] / "scenarios"


def test_the_study_cases_are_the_variants_of_two_scenario_files():
    """38 cases, 19 per RCM convention, the same controllers on both paths (only the SNS
    margins around each path's workspace bound differ); each varies only the controller."""
    cases = study.study_points()
    assert list(cases) == ["paper", "normal"]
    (paper, pp), (normal, pn) = cases["paper"], cases["normal"]
    assert paper.path.convention == "paper" and normal.path.convention == "normal"
    assert len(pp) == len(pn) == 19
    assert paper.hash() == load_scenario(SCEN / "fig3_setup.toml").hash()  # (legacy physics)
    assert normal.hash() == load_scenario(SCEN / "fig3_normal_tool.toml").hash()
    differ = {(a.name, b.name) for a, b in zip(pp, pn, strict=True) if a.name != b.name}
    assert differ == {
        ("sns_h_a_margin9", "sns_h_a_margin5"),
        ("sns_h_a_margin10", "sns_h_a_margin6"),
        ("sns_h_a_margin10_ff", "sns_h_a_margin6_ff"),
    }
    for p in pp + pn:
        assert all(k.startswith("controller.") for k in p.overrides)
    sns10 = next(p for p in pp if p.name == "sns_h_a_margin10").scenario.controller
    assert (sns10.law, sns10.margin) == ("sns", 0.01)
    assert study.study_points(["normal/eq13"])["normal"][1][0].scenario.controller.k == 0.0
    with pytest.raises(ConfigError, match="paper/nope: no such case; cases: paper/eq13"):
        study.study_points(["paper/nope"])


def _short_study(tmp_path: Path) -> Path:
    """A study file over a 1 s stretch of the paper's path: Eq. 13, SNS, a global plan."""
    (tmp_path / "fig3_setup.toml").write_text((SCEN / "fig3_setup.toml").read_text())
    f = tmp_path / "short.toml"
    f.write_text('''extends = "fig3_setup.toml"
name = "short"
[[path.waypoint]]
name = "A"
R0 = 0.235
phi = 0.0
[[path.waypoint]]
name = "B"
R0 = 0.235
phi = -0.02
[[compare.variant]]
name = "eq13"
set = { "controller.k" = 0.0 }
[[compare.variant]]
name = "sns_h_a"
set = { "controller.law" = "sns" }
[[compare.variant]]
name = "plan_h_a"
set = { "controller.law" = "global_plan", "controller.margin" = 0.0 }
''')  # fmt: skip
    return f


def test_study_runs_its_cases_in_the_batch_runner_resumes_and_tabulates(tmp_path, monkeypatch):
    """Cases run into run folders, a second run keeps them all (same hash), and the tables
    are the run folders' summaries: the numbers of metrics.log_metrics for the same run."""
    from tensegrity_sim.runs.loop import simulate
    from tensegrity_sim.runs.metrics import log_metrics

    monkeypatch.setattr(study, "STUDY", {"paper": _short_study(tmp_path)})
    out = tmp_path / "out"
    events: list[tuple[str, str]] = []
    first = study.run_study(out, jobs=1, on_event=lambda e, n, s: events.append((e, n)))
    assert first["paper"].complete and [e for e, _ in events] == ["done"] * 3
    assert sorted(n for _, n in events) == ["paper/eq13", "paper/plan_h_a", "paper/sns_h_a"]
    assert (out / "paper" / "summary.md").is_file()
    events.clear()
    again = study.run_study(out, jobs=1, on_event=lambda e, n, s: events.append((e, n)))
    assert again["paper"].skipped == ["eq13", "sns_h_a", "plan_h_a"] and {e for e, _ in events} == {
        "skip"
    }

    md_all = (out / "paper" / "summary.md").read_text()
    one = study.run_study(out, ["paper/eq13"], jobs=1)  # a subset keeps the full index
    assert one["paper"].skipped == ["eq13"] and (out / "paper" / "summary.md").read_text() == md_all
    assert list(study.study_results(out, ["paper/eq13"])) == ["paper/eq13"]

    results = study.study_results(out)
    assert list(results) == ["paper/eq13", "paper/sns_h_a", "paper/plan_h_a"]
    run = out / "paper" / "eq13"
    s = load_scenario(run / "scenario.toml")
    fresh = log_metrics(s, simulate(s, progress=False))
    r = results["paper/eq13"]
    for k, v in fresh.items():
        assert r[k] == v == read_summary(run)[k], k
    assert r["case"]["set"] == {"controller.k": 0.0} and "scenario" not in r
    sns, plan = results["paper/sns_h_a"], results["paper/plan_h_a"]
    assert sns["controller_report"]["infeasible_ticks"] == 0
    assert sns["infeasible_where"] == [] and sns["geometric_infeasible_where"] == []
    assert plan["plan"]["cost"] == "joint_limits" and plan["plan"]["wall_time_s"] > 0
    assert math.isfinite(plan["max_plan_deviation_mm"]) and plan["max_plan_deviation_mm"] >= 0

    json_path, md_path = study.write_study(out, results)
    assert list(json.loads(json_path.read_text())) == list(results)
    md = md_path.read_text()
    for name in ("| eq13 |", "| sns_h_a |", "| plan_h_a |", "| paper/plan_h_a | joint_limits"):
        assert name in md
    assert f"{r['h_a_integral_s']:.3f}" in md
