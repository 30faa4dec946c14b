"""The RCM path: geometry of both conventions, timing, velocities."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tensegrity_sim import ConfigError
from tensegrity_sim.config.path import RcmPath, Waypoint, pose_from_rcm, rcm_from_pose, tool_axis

D35 = math.radians(35)
ABCDEA = (
    Waypoint(0.235, 0.0, "A"), Waypoint(0.235, -D35, "B"), Waypoint(0.2, -D35, "C"),
    Waypoint(0.2, D35, "D"), Waypoint(0.235, D35, "E"), Waypoint(0.235, 0.0, "A"),
)  # fmt: skip


@pytest.mark.parametrize("convention", ["paper", "normal"])
def test_pose_is_at_distance_R0_along_the_tool_axis(convention):
    """O_m + R0 * tool_axis(phi) = O_RCM for both conventions, at random R0, phi."""
    rng = np.random.default_rng(0)
    R0, phi = rng.uniform(0.1, 0.3, 50), rng.uniform(-1, 1, 50)
    rcm = np.array([0.01, 0.5])
    x = pose_from_rcm(R0, phi, rcm, convention)
    tip = x[:, :2] + R0[:, None] * tool_axis(phi, convention)
    np.testing.assert_allclose(tip, np.broadcast_to(rcm, tip.shape), atol=1e-15)
    r, towards = rcm_from_pose(x, rcm)
    np.testing.assert_allclose(r, R0, rtol=1e-14)
    np.testing.assert_allclose(towards, tool_axis(phi, convention), atol=1e-14)


def test_normal_convention_tool_is_the_platform_normal():
    """With 'normal', the tool axis is the platform's normal (-sin phi, cos phi) (Eq. 7)."""
    phi = 0.3
    np.testing.assert_allclose(tool_axis(phi, "normal"), [-math.sin(phi), math.cos(phi)])
    np.testing.assert_allclose(tool_axis(phi, "paper"), [math.sin(phi), math.cos(phi)])


def test_paper_path_length_and_duration():
    """ABCDEA is 2 arcs of 35 deg at 235 mm, one of 70 deg at 200 mm, two 35 mm radials."""
    p = RcmPath(ABCDEA, 0.005)
    expected = 2 * 0.235 * D35 + 0.2 * 2 * D35 + 2 * 0.035
    assert p.length == pytest.approx(expected, rel=1e-14)
    assert p.end_time == pytest.approx(expected / 0.005, rel=1e-14)
    assert p.reference(0.0).x == pytest.approx((0.0, 0.265, 0.0))
    assert p.reference(1e9).x == pytest.approx((0.0, 0.265, 0.0))


@pytest.mark.parametrize("convention", ["paper", "normal"])
def test_reference_velocity_is_the_derivative_and_has_the_path_speed(convention):
    """xdot* equals the central difference of x*, and |d O_m/dt| = speed inside segments."""
    p = RcmPath(ABCDEA, 0.005, (0.0, 0.5), convention)
    ts = np.concatenate([np.linspace(0.5, t - 0.5, 7) for t in np.diff(p.segment_times)])
    ts = ts + np.repeat(np.array(p.segment_times[:-1]), 7)
    h = 1e-5
    for t in ts:
        r = p.reference(float(t))
        fd = (np.array(p.reference(t + h).x) - np.array(p.reference(t - h).x)) / (2 * h)
        np.testing.assert_allclose(r.xdot, fd, atol=1e-9)
        assert math.hypot(r.xdot[0], r.xdot[1]) == pytest.approx(0.005, rel=1e-12)


def test_start_time_holds_the_first_waypoint():
    """Before start_time the reference sits at the first waypoint with zero velocity."""
    p = RcmPath(ABCDEA, 0.005, start_time=2.0)
    r = p.reference(1.0)
    assert r.xdot == (0.0, 0.0, 0.0) and r.R0 == 0.235 and p.end_time > 2.0


@pytest.mark.parametrize(
    ("waypoints", "speed", "match"),
    [
        ((Waypoint(0.2, 0.0, "A"),), 0.005, "two waypoints"),
        ((Waypoint(0.2, 0.0, "A"), Waypoint(0.22, 0.1, "B")), 0.005, "change both"),
        ((Waypoint(0.2, 0.0, "A"), Waypoint(0.2, 0.0, "B")), 0.005, "coincide"),
        ((Waypoint(0.2, 0.0, "A"), Waypoint(0.2, 0.1, "B")), 0.0, "speed"),
        ((Waypoint(-0.2, 0.0, "A"), Waypoint(-0.2, 0.1, "B")), 0.005, "R0"),
    ],
)
def test_bad_paths_are_rejected(waypoints, speed, match):
    """Too few, diagonal, coincident waypoints, zero speed and negative R0 are refused."""
    with pytest.raises(ConfigError, match=match):
        RcmPath(waypoints, speed)


def test_unknown_convention_lists_the_choices():
    """An unknown RCM convention names the valid ones."""
    with pytest.raises(ConfigError, match="paper, normal"):
        RcmPath(ABCDEA, 0.005, convention="tool")


@pytest.mark.parametrize("convention", ["paper", "normal"])
def test_reference_is_polar_mapped_bit_for_bit(convention):
    """reference(t) (segment constants, per tick) gives exactly the floats of polar(t) mapped
    by the convention, at the waypoints, inside every segment and past the ends."""
    p = RcmPath(ABCDEA, 0.005, (0.01, 0.5), convention, start_time=1.5)
    sgn = -1.0 if convention == "paper" else 1.0
    ts = [0.0, *p.segment_times, p.end_time + 1.0]
    ts += [float(t) for t in np.linspace(0.0, p.end_time + 1.0, 2001)]
    for t in ts:
        R0, phi, dR, dphi = p.polar(t)
        s, c = math.sin(phi), math.cos(phi)
        r = p.reference(t)
        assert r.x == (0.01 + sgn * R0 * s, 0.5 - R0 * c, phi)
        assert r.xdot == (sgn * (dR * s + R0 * c * dphi), -dR * c + R0 * s * dphi, dphi)
        assert (r.R0, r.phi) == (R0, phi)
        assert type(r).__name__ == "Reference"
