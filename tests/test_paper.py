"""The paper's Fig. 3 comparison (scenarios/paper_fig3.toml), checked where the numbers come
from rather than to their last printed digit (docs/paper-notes.md, "Reproduction of Fig. 3").

Without feed-forward the proportional law lags a reference moving at speed v by v / g: in
phi on the arcs (phi_dot* = v / R0, gain g_phi), radially on the radial segments (gain g_x).
Time-averaged over the path these lags are the mean errors, whatever the plant does at the
level of a MuJoCo release (its dynamic deviation is microns). What the paper says of the two
laws (k = 0 saturates the bars and tracks worse; k != 0 saturates nothing) is checked as
stated. The bands below hold the transients at the corners, not a release's digits.
"""

from __future__ import annotations

import itertools
import json
import math
from pathlib import Path

import pytest

from controllers.laws.units import gains_from_paper
from tensegrity_sim import cli
from tensegrity_sim.config.scenario import load_scenario

PAPER = Path(__file__).resolve().parent.parent / "scenarios" / "paper_fig3.toml"
LAG_BAND = 0.01
"""Relative band of the angle lag: the first-order transients at the corners cancel over the
run (area under a lag's rise = under its decay) but for the last arc's rise, ~0.2 % here."""
ARCS_RADIUS_MM = 0.03
"""Most the arcs may add to the radial lag's mean radius error [mm] (a tangential lag of
2.5 mm changes the radius by a few hundredths of a millimetre; measured: 0.01 mm)."""


def _lags(scenario) -> tuple[float, float]:
    """(mean angle lag [deg], mean radial lag [mm]) over the path at constant speed."""
    d = scenario.to_dict()
    g_x, _, g_phi = gains_from_paper(d["controller"]["P"])
    v, wps = d["path"]["speed"], d["path"]["waypoint"]
    angle = radial = total = 0.0
    for a, b in itertools.pairwise(wps):
        arc = a["R0"] == b["R0"]
        length = a["R0"] * abs(b["phi"] - a["phi"]) if arc else abs(b["R0"] - a["R0"])
        total += length
        if arc:
            angle += length * (v / a["R0"]) / g_phi
        else:
            radial += length * v / g_x
    return math.degrees(angle / total), 1e3 * radial / total


@pytest.fixture(scope="module")
def fig3(tmp_path_factory) -> dict[str, dict]:
    """The two runs of `compare scenarios/paper_fig3.toml` (k = 0 and k = 1e6): summaries."""
    out = tmp_path_factory.mktemp("fig3")
    assert cli.main(["compare", str(PAPER), "--out", str(out), "--quiet"]) == 0
    return {v: json.loads((out / v / "summary.json").read_text()) for v in ("k0", "k1e6")}


def test_both_laws_finish_ok(fig3):
    assert {v: s["status"] for v, s in fig3.items()} == {"k0": "ok", "k1e6": "ok"}


def test_the_angle_error_is_the_kinematic_lag_for_both_laws(fig3):
    """Mean angle error = the path-weighted lag phi_dot* / g_phi (0.22 / 0.19 deg published:
    the paper's difference between the laws is not the kinematics', docs/paper-notes.md)."""
    angle, _ = _lags(load_scenario(PAPER))
    for v, s in fig3.items():
        assert s["mean_angle_error_deg"] == pytest.approx(angle, rel=LAG_BAND), v


def test_k_nonzero_radius_error_is_the_radial_lag(fig3):
    """k = 1e6 (0.28 mm published): the radial segments' lag v / g_x, plus what the arcs add."""
    _, radial = _lags(load_scenario(PAPER))
    mean = fig3["k1e6"]["mean_radius_error_mm"]
    assert radial * (1 - LAG_BAND) <= mean <= radial + ARCS_RADIUS_MM


def test_the_paper_comparison_of_the_two_laws(fig3):
    """k = 0 saturates the bar actuators and tracks worse; k != 0 avoids every saturation and
    keeps the springs in range and the cables taut (the paper's Section 3)."""
    k0, k = fig3["k0"], fig3["k1e6"]
    assert max(k0["saturation_fraction"][:2]) > 0.0
    assert k0["mean_radius_error_mm"] > k["mean_radius_error_mm"]
    assert max(k["saturation_fraction"]) == 0.0
    assert k["spring_range_violations"]["any_fraction"] == 0.0
    assert k["min_cable_tension_N"] > 0.0
