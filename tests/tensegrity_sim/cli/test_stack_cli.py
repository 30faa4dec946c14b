"""Stacks on the command line: bad robot files and scenarios are one line, exit 2, before
any simulation; a stack that cannot span the task is refused for runs but still validated."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
from support import _stack_data

from controllers.model import tomlio
from tensegrity_sim import cli

ROOT = Path(__file__).resolve().parents[3]
SETUP = ROOT / "scenarios" / "fig3_setup.toml"
ROBOTS = ROOT / "scenarios" / "robots"


def _robot(tmp_path: Path, name: str, data: dict) -> Path:
    f = tmp_path / f"{name}.toml"
    f.write_text(tomlio.dumps(data))
    return f


def _scenario(tmp_path: Path, robot: Path, extra: str = "") -> Path:
    f = tmp_path / "s.toml"
    f.write_text(f'extends = "{SETUP}"\n[robot]\nfile = "{robot}"\n{extra}')
    return f


def _fails(argv: list[str], capsys, *words: str) -> str:
    code = cli.main([str(a) for a in argv])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert err.startswith("error: ") and "\n" not in err and "Traceback" not in err
    for w in words:
        assert w in err, (w, err)
    return err


def _bad(kind: str) -> dict:
    d = copy.deepcopy(_stack_data()["bars_cables_cables"])
    if kind == "none":
        d["stage"], d["intermediate"] = [], []
    elif kind == "seven":
        d["stage"] = [copy.deepcopy(_stack_data()["six"]["stage"][0]) for _ in range(7)]
        d["intermediate"] = [{"mass": 0.25, "lp": 0.02}] * 6
    elif kind == "actuation":
        d["stage"][1]["actuation"] = "pistons"
    elif kind == "cannot-cross":
        d["stage"][2]["L"] = 0.5 * d["stage"][2]["l0"]
    elif kind == "missing":
        del d["stage"][2]["rho_max"]
    elif kind == "unknown":
        d["stage"][0]["L"] = 0.2
    return d


@pytest.mark.parametrize(("kind", "words"), [
    ("none", ["stage", "1 to 6"]),
    ("seven", ["stage: 7 [[stage]] tables", "1 to 6"]),
    ("actuation", ["stage.2.actuation = 'pistons'", "'bars', 'cables'"]),
    ("cannot-cross", ["stage.3.L", "cannot cross"]),
    ("missing", ["stage.3.rho_max is missing"]),
    ("unknown", ["stage.1.L: unknown key"]),
])  # fmt: skip
def test_bad_robot_files_are_one_line(kind, words, tmp_path, capsys, no_simulation):
    """validate --params and run on a bad robot file: one line naming stage and key, exit 2."""
    f = _robot(tmp_path, kind, _bad(kind))
    _fails(["validate", "--params", f, "--samples", "1"], capsys, f.name, *words)
    _fails(["run", _scenario(tmp_path, f), "--out", tmp_path / "o"], capsys, *words)


@pytest.mark.parametrize(("name", "words"), [
    ("cables1", ["cannot span the task", "fewer than three actuators", "validate"]),
    ("bars1", ["cannot span the task", "fewer than three actuators"]),
])  # fmt: skip
def test_a_stack_that_cannot_span_the_task_is_refused_for_runs(name, words, tmp_path, capsys,
                                                              no_simulation):  # fmt: skip
    """Fewer than three actuators: refused by rank with the reason, before any simulation."""
    f = _robot(tmp_path, name, _stack_data()[name])
    _fails(["run", _scenario(tmp_path, f), "--out", tmp_path / "o"], capsys, *words)


def test_a_stack_without_a_cable_cross_is_refused(tmp_path, capsys, no_simulation):
    """Bar crosses alone cannot turn the platform: rank 2, the reason says so."""
    d = copy.deepcopy(_stack_data()["four"])
    d["stage"] = [d["stage"][0], d["stage"][2]]
    d["intermediate"] = d["intermediate"][:1]
    f = _robot(tmp_path, "bars2", d)
    _fails(["run", _scenario(tmp_path, f), "--out", tmp_path / "o"], capsys, "no cable cross",
           "rank J = 2")  # fmt: skip


def test_such_a_stack_is_still_validated_and_viewed(tmp_path, capsys):
    """A one-stage robot validates (statics) and its model is written."""
    f = _robot(tmp_path, "cables1", _stack_data()["cables1"])
    assert cli.main(["validate", "--params", str(f), "--samples", "1", "--quiet"]) == 0
    assert "PASS" in capsys.readouterr().out
    assert cli.main(["model", "--params", str(f), "--out", str(tmp_path / "m")]) == 0
    assert "stage1_cable_1" in (tmp_path / "m" / "tensegrity.xml").read_text()


def test_a_path_outside_the_stacks_workspace_is_refused(tmp_path, capsys, no_simulation):
    """A stack too tall for the RCM: the waypoint and the violated limit are named."""
    d = copy.deepcopy(_stack_data()["four"])  # 0.6-0.7 scale crosses: too tall for R0 = 235
    f = _robot(tmp_path, "tall", d)
    _fails(["run", _scenario(tmp_path, f), "--out", tmp_path / "o"], capsys,
           "waypoint 'A'", "outside the reachable workspace", "stage1_bar_1")  # fmt: skip


@pytest.mark.parametrize(("sets", "words"), [
    (["controller.law=sns"], ["controller.law = 'sns'", "'gradient_projection', 'pinv'",
                              "null space of dimension 3"]),
    (["controller.law=global_plan"], ["controller.law = 'global_plan'", "paper's two-stage"]),
    (["sim.gravity=true", "load.payload=-1"], ["load.payload = -1 is out of range"]),
    (["controller.law=tension_qp", "controller.model=loaded"],
     ["controller.model = 'loaded'", "'gravity_aware'"]),
    (["drive.model=cubic"], ["drive.model = 'cubic'", "'hold', 'ramp'"]),
    (["drive.model=ramp", "drive.velocity_limit=0"], ["drive.velocity_limit = 0"]),
    (["tension.min_pull=6"], ["tension.min_pull = 6", "sampled: 256 seeded draws of the "
                              "3-dimensional self-motion", "seed 0", "path waypoint 'A'",
                              "best found 5.1 N"]),
    (["controller.cost=pull_balance"], ["pull_balance", "'distance_to_limits'"]),
    (["robot.stage.9.K=1.0"], ["robot.stage.9.K", "'9' is not one of the 3 tables"]),
    (["robot.stage.2.K=-1.0"], ["robot.stage.2.K = -1.0 is out of range"]),
    (["robot.stage.2.colour=1"], ["robot.stage.2.colour: unknown key"]),
    (["initial.rule=given", "initial.q=[0.2,0.2,0.05,0.05]"], ["initial.q", "6 lengths"]),
])  # fmt: skip
def test_bad_stack_scenario_keys_are_one_line(sets, words, tmp_path, capsys, no_simulation):
    """--set on a stack's scenario: the law, a load, drives, stage keys, q0, a T_min no
    sampled self-motion holds: one line, exit 2."""
    s = _scenario(tmp_path, ROBOTS / "bars_cables_cables.toml")
    argv = ["run", s, "--out", tmp_path / "o"]
    for x in sets:
        argv += ["--set", x]
    _fails(argv, capsys, *words)


def test_a_stage_key_is_set_from_the_command_line(tmp_path):
    """robot.stage.2.K reaches stage 2 of the robot file; robot.set does the same in a file."""
    from tensegrity_sim.config.scenario import load_scenario

    s = _scenario(tmp_path, ROBOTS / "bars_cables_cables.toml")
    sc = load_scenario(s, {"robot.stage.2.K": 300.0})
    assert [st.K for st in sc.params.stages] == [250.0, 300.0, 250.0]
    s2 = _scenario(tmp_path, ROBOTS / "bars_cables_cables.toml",
                   'set = { "stage.3.damping" = 5.0 }\n')  # fmt: skip
    assert load_scenario(s2).params.stages[2].damping == 5.0
    # a scenario that extends it varies one stage without restating the stages
    child = tmp_path / "child.toml"
    child.write_text(f'extends = "{s2}"\n[robot]\nset = {{ "stage.1.K" = 260.0 }}\n')
    st = load_scenario(child).params.stages
    assert (st[0].K, st[2].damping) == (260.0, 5.0)
    # the resolved scenario holds the robot inline and reads back equal
    again = tmp_path / "again.toml"
    again.write_text(load_scenario(child).to_toml())
    assert load_scenario(again).params == load_scenario(child).params
    assert load_scenario(again).hash() == load_scenario(child).hash()


def test_a_stage_key_given_with_a_new_robot_file_reaches_that_file(tmp_path):
    """--set robot.file=X with --set robot.stage.1.K: the key applies to X's stage 1 (it was
    silently dropped when the file replaced the robot after the overrides), in either order."""
    from tensegrity_sim.config.scenario import load_scenario

    s = _scenario(tmp_path, ROBOTS / "bars_cables_cables.toml")
    new = str(ROBOTS / "tapered3.toml")
    for sets in ({"robot.file": new, "robot.stage.1.K": 300.0},
                 {"robot.stage.1.K": 300.0, "robot.file": new}):  # fmt: skip
        st = load_scenario(s, sets).params
        assert st == load_scenario(s, {"robot.file": new, "robot.set": {"stage.1.K": 300.0}}).params
        assert st.stages[0].K == 300.0 and st.label() != load_scenario(s).params.label()


def test_the_papers_robot_file_gives_the_papers_scenario(tmp_path):
    """robot.file = robots/paper.toml is Table 1: the same scenario hash as without it."""
    from tensegrity_sim.config.scenario import load_scenario

    s = _scenario(tmp_path, ROBOTS / "paper.toml")
    assert load_scenario(s).hash() == load_scenario(SETUP).hash()


def test_a_t_min_the_sampled_self_motion_holds_passes_the_check(tmp_path):
    """tension.min_pull = 4.5 N: tapered3 holds it on the whole path (a witness carried along,
    sampled where it fails), four_stage not at A (whose best found is below it)."""
    from controllers.errors import ConfigError
    from tensegrity_sim.config.scenario import check_scenario, load_scenario
    from tensegrity_sim.config.tension import path_best_pulls

    s = load_scenario(_scenario(tmp_path, ROBOTS / "tapered3.toml"), {"tension.min_pull": 4.5})
    check_scenario(s)
    pts, best = path_best_pulls(s)
    assert len(pts) > 50 and (best >= 4.5).all()
    with pytest.raises(ConfigError, match=r"path waypoint 'A'.*best found 4\.3 N"):
        load_scenario(_scenario(tmp_path, ROBOTS / "four_stage.toml"),
                      {"tension.min_pull": 4.5})  # fmt: skip
