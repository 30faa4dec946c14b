"""Scenario files: loading, overrides, round trip, and clear errors before any simulation."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from controllers.laws import units
from controllers.model import tomlio
from tensegrity_sim import ConfigError
from tensegrity_sim.config.scenario import load_scenario, parse_override

SCEN = Path(__file__).resolve().parents[3] / "scenarios"
PAPER = SCEN / "paper_fig3.toml"


def test_paper_scenario_is_the_papers_setup():
    """paper_fig3.toml holds the paper's path, speed, gains, k, p1, p2 and published figures."""
    s = load_scenario(PAPER)
    assert [w.name for w in s.path.waypoints] == list("ABCDEA")
    assert [w.R0 for w in s.path.waypoints] == [0.235, 0.235, 0.2, 0.2, 0.235, 0.235]
    assert [round(math.degrees(w.phi), 12) for w in s.path.waypoints] == [0, -35, -35, 35, 35, 0]
    assert s.path.speed == 0.005 and s.path.rcm == (0.0, 0.5)
    assert s.path.convention == "paper"
    c = s.controller
    assert (c.law, c.units, c.P, c.k, c.p1, c.p2) == (
        "gradient_projection", "paper", (2.0, 2.0, 0.1), 1e6, 1.0, 1.0,
    )  # fmt: skip
    assert not c.feedforward and c.damping == 0 and c.speed_limit == 0
    assert c.gains_si() == pytest.approx((2.0, 2.0, 0.1 * 180 / math.pi))
    assert c.k_si() == pytest.approx(1.0) == units.k_from_paper(1e6, "joint_limits")
    assert s.published["k0"] == {"mean_radius_error_mm": 0.88, "mean_angle_error_deg": 0.22}
    assert s.published["k1e6"] == {"mean_radius_error_mm": 0.28, "mean_angle_error_deg": 0.19}
    assert [v.name for v in s.variants] == ["k0", "k1e6"]


def test_normal_tool_scenario_differs_only_in_convention():
    """fig3_normal_tool.toml is the paper set-up with the tool along the platform normal."""
    a, b = load_scenario(SCEN / "fig3_setup.toml"), load_scenario(SCEN / "fig3_normal_tool.toml")
    da, db = a.to_dict(), b.to_dict()
    assert db["rcm"]["convention"] == "normal"
    for k in ("robot", "path", "sim", "initial", "controller", "feedback"):
        assert da[k] == db[k]


def test_resolved_scenario_round_trips(tmp_path):
    """to_toml() reloads to an equal scenario with the same hash."""
    s = load_scenario(PAPER, {"controller.k": 0.0, "sim.control_rate": 500.0})
    f = tmp_path / "scenario.toml"
    f.write_text(s.to_toml())
    s2 = load_scenario(f)
    assert s2.to_dict() == s.to_dict() and s2.hash() == s.hash()


def test_overrides_change_the_hash_and_parse_toml_values():
    """--set values are TOML (numbers, booleans, strings) and change the scenario hash."""
    assert parse_override("controller.k=0") == ("controller.k", 0)
    assert parse_override("controller.feedforward=true") == ("controller.feedforward", True)
    assert parse_override("rcm.convention=normal") == ("rcm.convention", "normal")
    a = load_scenario(PAPER)
    b = load_scenario(PAPER, dict([parse_override("controller.k=0")]))
    assert b.controller.k == 0.0 and a.hash() != b.hash()
    assert load_scenario(PAPER).hash() == a.hash()


def _bad(tmp_path, text: str) -> str:
    f = tmp_path / "bad.toml"
    f.write_text(load_scenario(PAPER).to_toml() + "\n" + text)  # flat: no extends to resolve
    with pytest.raises(ConfigError) as e:
        load_scenario(f)
    return str(e.value)


@pytest.mark.parametrize(
    ("override", "needles"),
    [
        ({"controller.kk": 1.0}, ["controller.kk", "valid keys", "k,"]),
        ({"controller.k": -1.0}, ["controller.k = -1.0", "[0, inf]"]),
        ({"controller.k": "big"}, ["controller.k = 'big'", "a number"]),
        ({"controller.law": "qp"}, ["controller.law = 'qp'", "'pinv'", "'gradient_projection'"]),
        ({"rcm.convention": "tool"}, ["rcm.convention", "'paper'", "'normal'"]),
        ({"sim.control_rate": 300.0}, ["sim.control_rate = 300.0", "divisor of 1/timestep"]),
        ({"sim.timestep": 0.1}, ["sim.timestep = 0.1", "0.005] s"]),
        ({"path.speed": 0.0}, ["path.speed = 0.0", "(0, 1] m/s"]),
        ({"robot.K": -3.0}, ["robot.K = -3.0", "> 0"]),
        ({"robot.Kb": 3.0}, ["robot.Kb", "unknown key", "valid keys"]),
        ({"feedback.kind": "camera"}, ["feedback.kind", "'joint'", "'pose'"]),
        ({"initial.rule": "given"}, ["initial.q", "4 lengths"]),
        ({"controller.P": [2.0, 2.0]}, ["controller.P", "array of 3"]),
        ({"bogus": 1}, ["unknown key bogus", "valid top-level keys"]),
    ],
)
def test_bad_values_name_file_key_value_and_range(override, needles):
    """Each bad value fails before simulation with file, key, value and the allowed range."""
    with pytest.raises(ConfigError) as e:
        load_scenario(PAPER, override)
    msg = str(e.value)
    assert str(PAPER) in msg
    for n in needles:
        assert n in msg, msg


def test_unreachable_path_names_the_waypoint_and_the_limit():
    """A path out of the workspace fails naming the waypoint and the violated limit."""
    with pytest.raises(ConfigError) as e:
        load_scenario(PAPER, {"robot.rho_b_min": 0.25})
    msg = str(e.value)
    assert "waypoint 'B'" in msg and "rho_b2" in msg and "joint limits [250, 500] mm" in msg


def test_unreachable_segment_between_reachable_waypoints_is_caught(tmp_path):
    """An arc whose ends are reachable but whose middle is not is named by its waypoints."""
    f = tmp_path / "arc.toml"
    f.write_text(
        '[rcm]\nconvention = "normal"\n[path]\nspeed = 0.005\n'
        '[[path.waypoint]]\nname = "P"\nR0 = 0.25\nphi = -0.6981317007977318\n'
        '[[path.waypoint]]\nname = "Q"\nR0 = 0.25\nphi = 0.0\n'
    )
    with pytest.raises(ConfigError) as e:
        load_scenario(f)
    msg = str(e.value)
    assert "segment 'P' -> 'Q'" in msg and "outside the reachable workspace" in msg


def test_bad_toml_and_missing_file_are_clear(tmp_path):
    """Broken TOML and a missing file name the file."""
    f = tmp_path / "broken.toml"
    f.write_text("name = \n")
    with pytest.raises(ConfigError, match=r"broken\.toml: not valid TOML"):
        load_scenario(f)
    with pytest.raises(ConfigError, match="no such scenario file"):
        load_scenario(tmp_path / "nope.toml")


def test_missing_waypoint_value_is_named(tmp_path):
    """A waypoint without R0 is reported as missing, with its index."""
    d = load_scenario(PAPER).to_dict()
    d["path"]["waypoint"].append({"name": "Z", "phi": 0.0})
    f = tmp_path / "bad.toml"
    f.write_text(tomlio.dumps(d))  # (the writer may put the waypoints inline: no appending)
    with pytest.raises(ConfigError, match=r"path\.waypoint\[6\]\.R0 is missing"):
        load_scenario(f)


def test_published_figures_must_name_a_variant(tmp_path):
    """[published.x] for an unknown variant lists the variants."""
    msg = _bad(tmp_path, "[published.k5]\nmean_radius_error_mm = 1.0\n")
    assert "published.k5" in msg and "k0, k1e6" in msg


def test_speed_limit_is_one_value_or_one_per_actuator():
    """controller.speed_limit takes a scalar or 4 values [m/s]; 0 means off; others fail."""
    assert load_scenario(PAPER).controller.speed_limit_si() is None
    one = load_scenario(PAPER, {"controller.speed_limit": 0.01}).controller
    four = load_scenario(PAPER, {"controller.speed_limit": [0.01, 0.01, 0.02, 0.02]}).controller
    assert one.speed_limit_si() == (0.01,) * 4 and four.speed_limit_si() == (0.01, 0.01, 0.02, 0.02)
    with pytest.raises(ConfigError, match=r"controller\.speed_limit"):
        load_scenario(PAPER, {"controller.speed_limit": [0.01, 0.0, 0.02, 0.02]})


def test_new_laws_and_their_settings_are_validated():
    """controller.law accepts sns and global_plan; their settings are range-checked."""
    s = load_scenario(PAPER, {"controller.law": "sns", "controller.margin": 0.002})
    assert s.controller.law == "sns" and s.controller.margin == 0.002
    assert load_scenario(PAPER, {"controller.law": "global_plan"}).controller.plan_n_a == 401
    for over, needle in (
        ({"controller.law": "sns", "controller.horizon": 0.001}, "one control period"),
        ({"controller.plan_n_a": 2}, "controller.plan_n_a = 2"),
        ({"controller.plan_n_a": 3.5}, "an integer"),
        ({"controller.margin": 0.2}, "controller.margin = 0.2"),
        ({"controller.cost": "comfort"}, "'distance_to_limits'"),
    ):
        with pytest.raises(ConfigError) as e:
            load_scenario(PAPER, over)
        assert needle in str(e.value), str(e.value)
