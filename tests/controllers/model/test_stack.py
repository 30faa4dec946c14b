"""The robot description: stacks of crosses, robot files, and their checks."""

from __future__ import annotations

import copy
from pathlib import Path

import pytest
from support import ALT_A, ALT_B, _stack_data, stacks

from controllers.errors import ConfigError
from controllers.model.params import Params
from controllers.model.robotfile import load_robot, robot_from_mapping, stack_from_mapping
from controllers.model.stack import Stack, as_robot

ROBOTS = Path(__file__).resolve().parents[3] / "scenarios" / "robots"


def _data(name: str = "bars_cables_cables") -> dict:
    return copy.deepcopy(_stack_data()[name])


def test_the_papers_robot_file_is_table1():
    """scenarios/robots/paper.toml loads as the paper's Params, field for field Table 1."""
    assert load_robot(ROBOTS / "paper.toml") == Params()


@pytest.mark.parametrize("p", [Params(), ALT_A, ALT_B], ids=["table1", "alt_a", "alt_b"])
def test_params_round_trip_through_a_stack(p):
    """Params -> Stack -> Params is the identity (the same floats); the stack is two stages."""
    st = Stack.from_params(p)
    assert st.n_stages == 2 and [s.actuation for s in st.stages] == ["bars", "cables"]
    assert st.to_params() == p
    assert as_robot(st) == p
    assert st.q_min == p.q_min and st.q_max == p.q_max


def test_a_stack_of_another_form_stays_a_stack():
    """Per-stage values that Params cannot hold (two K) keep the stack general."""
    st = stacks()["bars_cables"]
    assert st.to_params() is None and as_robot(st) is st


def test_existing_parameter_files_load_unchanged():
    """The flat [params] files still load as Params (a robot file reader reads both)."""
    assert load_robot(ROBOTS / "stiff_springs.toml") == Params(K=1000.0)
    assert load_robot(ROBOTS / "heavy_platform.toml") == Params(mp=1.0)


@pytest.mark.parametrize(("name", "form"), [
    ("one_bar", ["bars"]), ("one_cable", ["cables"]), ("cables_bars", ["cables", "bars"]),
    ("bars_cables_cables", ["bars", "cables", "cables"]), ("tapered3", ["cables"] * 3),
    ("four_stage", ["bars"] + ["cables"] * 3),
])  # fmt: skip
def test_the_bundled_robot_files_are_the_stacks_they_say(name, form):
    """Each bundled stack's file loads, passes its checks and has the crosses its header names."""
    st = load_robot(ROBOTS / f"{name}.toml")
    assert isinstance(st, Stack) and [s.actuation for s in st.stages] == form


def test_to_dict_round_trips(tmp_path):
    """A stack written as a robot file reads back equal (value for value)."""
    from controllers.model import tomlio

    for st in stacks().values():
        f = tmp_path / "r.toml"
        f.write_text(tomlio.dumps(st.to_dict()))
        assert load_robot(f) == st


def test_names_are_indexed_bottom_up():
    """Actuators stage<k>_bar_<i> / stage<k>_cable_<i>; springs stage<k>_<side>."""
    st = stacks()["cables_bars"]
    assert st.actuator_names == ("stage1_cable_1", "stage1_cable_2", "stage2_bar_1",
                                 "stage2_bar_2")  # fmt: skip
    assert st.spring_names == ("stage1_bottom", "stage1_top", "stage2_bottom", "stage2_top",
                               "stage2_left", "stage2_right")  # fmt: skip
    assert st.cable_actuators == (0, 1) and st.bar_actuators == (2, 3)


def _error(data: dict, where: str = "robot.toml") -> str:
    with pytest.raises(ConfigError) as e:
        stack_from_mapping(data, where)
    return str(e.value)


@pytest.mark.parametrize("n", [0, 7])
def test_stage_count_is_refused_outside_one_to_six(n):
    """N = 0 or N > 6: one line naming the key and the allowed range."""
    d = _data("six")
    d["stage"] = d["stage"][:1] * n
    d["intermediate"] = d["intermediate"][:1] * max(n - 1, 0)
    msg = _error(d)
    assert msg.startswith("robot.toml: stage") and "1 to 6" in msg and "\n" not in msg


def test_unknown_actuation_is_refused():
    """actuation must be one of "bars", "cables"; the message names the stage."""
    d = _data()
    d["stage"][1]["actuation"] = "pistons"
    msg = _error(d)
    assert "stage.2.actuation = 'pistons'" in msg and "'bars', 'cables'" in msg


def test_missing_and_unknown_stage_keys_are_refused():
    """A stage missing a key, or holding one it does not have, names stage and key."""
    d = _data()
    del d["stage"][2]["K"]
    assert "stage.3.K is missing" in _error(d)
    d = _data()
    d["stage"][0]["L"] = 0.2  # a bar stage has no fixed bars
    msg = _error(d)
    assert "stage.1.L: unknown key" in msg and "rho_max" in msg
    d = _data()
    d["stage"][1]["stiffness"] = 1.0
    assert "stage.2.stiffness: unknown key" in _error(d)
    d = _data()
    d["platform"]["colour"] = "red"
    assert "platform.colour: unknown key" in _error(d)


def test_bars_that_cannot_cross_are_refused():
    """A cable stage whose fixed bars are not longer than the springs' free length."""
    d = _data()
    d["stage"][1]["L"] = d["stage"][1]["l0"] * 0.9
    msg = _error(d)
    assert "stage.2.L" in msg and "cannot cross" in msg


def test_per_stage_range_checks_name_the_stage():
    """Strokes and spring ranges are checked stage by stage, with the paper's relations."""
    d = _data()
    d["stage"][0]["rho_min"] = 0.5 * d["stage"][0]["l0"]
    assert "stage.1.rho_min" in _error(d) and "sqrt(2)*l0" in _error(d)
    d = _data()
    d["stage"][2]["rho_max"] = d["stage"][2]["L"] * 0.99
    assert "stage.3.rho_max" in _error(d) and "sqrt(L^2 - l0^2)" in _error(d)
    d = _data()
    d["stage"][1]["K"] = -1.0
    assert "stage.2.K = -1.0 is out of range" in _error(d)
    d = _data()
    d["stage"][1]["rho_min"] = d["stage"][1]["rho_max"]
    assert "stage.2.rho_min" in _error(d) and "< rho_max" in _error(d)
    d = _data()
    d["stage"][1]["rail_half_width"] = 0.01
    assert "stage.2.rail_half_width" in _error(d)


def test_components_are_checked():
    """The number of intermediate components, their masses and lp, the platform's mass."""
    d = _data()
    d["intermediate"] = d["intermediate"][:1]
    assert "intermediate" in _error(d) and "2 (one between two" in _error(d)
    d = _data()
    d["intermediate"][1]["lp"] = 0.0
    assert "intermediate.2.lp = 0.0 is out of range" in _error(d)
    d = _data()
    del d["platform"]["mass"]
    assert "platform.mass is missing" in _error(d)
    d = _data()
    d["intermediate"] = {"mass": 0.3, "lp": 0.01}  # one table for all
    st = stack_from_mapping(d)
    assert all(c.mass == 0.3 and c.lp == 0.01 for c in st.intermediates)


def test_a_scenario_prefix_names_the_robot_key():
    """In a scenario the keys read robot.stage.<k>.<key>, after the file's name."""
    d = _data()
    d["stage"][1]["K"] = 0.0
    with pytest.raises(ConfigError, match=r"^s\.toml: robot\.stage\.2\.K = 0\.0 is out"):
        robot_from_mapping(d, "s.toml", prefix="robot.")


def test_robot_file_errors_name_the_file(tmp_path):
    """A robot file's error starts with its path; a bad TOML is one line too."""
    f = tmp_path / "bad.toml"
    f.write_text('[[stage]]\nactuation = "bars"\n')
    with pytest.raises(ConfigError, match=f"^{f}: stage.1.K is missing"):
        load_robot(f)
    f.write_text("[[stage]\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_robot(f)


def test_a_stack_validates_in_code_too():
    """Stacks built in code are checked on construction (frozen values, floats)."""
    st = stacks()["four"]
    with pytest.raises(ConfigError, match=r"stage\.3\.K"):
        st.replace_stage(2, K=float("nan"))
    assert isinstance(st.replace_stage(0, K=300).stages[0].K, float)
