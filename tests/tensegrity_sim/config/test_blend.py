"""The corner-blended reference (``reference.blend``, ``RcmPath.target``): what it is, and
that a run tracks it while it is measured against the path itself."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tensegrity_sim.config.path import RcmPath, Waypoint
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.plant.tick import ClosedLoop

D35 = math.radians(35)
ABCDEA = (
    Waypoint(0.235, 0.0, "A"), Waypoint(0.235, -D35, "B"), Waypoint(0.2, -D35, "C"),
    Waypoint(0.2, D35, "D"), Waypoint(0.235, D35, "E"), Waypoint(0.235, 0.0, "A"),
)  # fmt: skip
FAST = "scenarios/tension_fast.toml"


def _path(blend: float, convention: str = "paper") -> RcmPath:
    return RcmPath(ABCDEA, 0.05, (0.0, 0.5), convention, start_time=0.3, blend=blend)


def _polar(p: RcmPath, t: float) -> np.ndarray:
    """(R0, phi) of a Reference through the convention's mapping back (R0, phi fields)."""
    r = p.target(t)
    return np.array([r.R0, r.phi])


def test_no_blend_is_the_path_bit_for_bit():
    """With blend = 0 the tracked reference is the path's reference, float for float."""
    p = _path(0.0)
    for t in np.random.default_rng(0).uniform(0.0, p.end_time + 1.0, 200):
        assert p.target(float(t)) == p.reference(float(t))


@pytest.mark.parametrize("convention", ["paper", "normal"])
def test_blend_equals_the_path_away_from_corners(convention):
    """Farther than blend/2 from every corner (and the start and end), target = reference."""
    w, p = 0.2, _path(0.2, convention)
    ts = np.asarray(p.segment_times)
    t = np.random.default_rng(1).uniform(0.0, p.end_time + 1.0, 2000)
    t = t[np.min(np.abs(t[:, None] - ts[None, :]), axis=1) > 0.5 * w + 1e-9]
    for ti in t:
        a, b = p.target(float(ti)), p.reference(float(ti))
        np.testing.assert_allclose(a.x, b.x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(a.xdot, b.xdot, rtol=0, atol=1e-12)


def test_blend_is_the_moving_average_of_the_path():
    """R0, phi of the target equal a dense quadrature of the path's over [t - w/2, t + w/2]."""
    w, p = 0.2, _path(0.2)
    rng = np.random.default_rng(2)
    corners = np.asarray(p.segment_times)
    for t in np.concatenate([corners + rng.uniform(-0.1, 0.1, corners.size), [0.0, 0.35]]):
        s = np.linspace(t - 0.5 * w, t + 0.5 * w, 20001)
        R, phi = p.sample(s)
        ds = np.diff(s)  # trapezoids (numpy 1.26 has no np.trapezoid)
        mean = [
            np.sum((R[1:] + R[:-1]) * ds) / (2 * w),
            np.sum((phi[1:] + phi[:-1]) * ds) / (2 * w),
        ]
        np.testing.assert_allclose(_polar(p, float(t)), mean, rtol=0, atol=1e-9)


@pytest.mark.parametrize("convention", ["paper", "normal"])
def test_blended_velocity_is_the_derivative_of_the_blended_pose(convention):
    """xdot of the target is the central difference of its x, inside the corners' windows."""
    p, h = _path(0.2, convention), 1e-6
    rng = np.random.default_rng(3)
    corners = np.asarray(p.segment_times)
    for t in corners + rng.uniform(-0.099, 0.099, corners.size):
        fd = (np.array(p.target(t + h).x) - np.array(p.target(t - h).x)) / (2 * h)
        np.testing.assert_allclose(p.target(float(t)).xdot, fd, rtol=0, atol=1e-7)


def test_a_corner_is_cut_by_the_rate_change_times_w_over_8():
    """At corner B the blend moves R0 and phi inside by |d(rate)| w / 8, the box filter's cut."""
    w, p = 0.2, _path(0.2)
    t_b = p.segment_times[1]
    before, after = p.polar(t_b - 1e-3), p.polar(t_b + 1e-3)
    cut = np.abs(np.subtract(after[2:], before[2:])) * w / 8
    np.testing.assert_allclose(np.abs(_polar(p, t_b) - p.polar(t_b)[:2]), cut, rtol=1e-9)


def test_blend_key_keeps_hashes_and_round_trips():
    """Unset, the key leaves the hash alone; set, it is written and read back the same."""
    base = load_scenario(FAST)
    s = load_scenario(FAST, {"reference.blend": 0.2})
    assert base.hash() == load_scenario(FAST, {"reference.blend": 0.0}).hash()
    assert s.hash() != base.hash() and s.path.blend == 0.2
    assert s.to_dict()["reference"] == {"kind": "path", "blend": 0.2}
    assert "reference" not in base.to_dict()


def test_the_loop_gives_the_law_the_blend_and_logs_the_path():
    """Observation.ref is the path's reference (logged, measured against), .target the blend."""
    s = load_scenario(FAST, {"reference.blend": 0.2, "sim.duration": 0.1})
    loop = ClosedLoop(s)
    from tensegrity_sim.runs.loop import initial_configuration

    obs = loop.reset(initial_configuration(s))
    t = obs.reading.t
    assert obs.ref == s.path.reference(t) and obs.target == s.path.target(t)
    assert obs.target != obs.ref  # the path starts within w/2: the blend looks ahead
