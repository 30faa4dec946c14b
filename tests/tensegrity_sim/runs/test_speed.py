"""The paper's path at speed: the shape-lag law, the tracker's latency, step and chirp
references, and the 50 mm/s goal (docs/dynamics-at-speed.md)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from controllers.errors import ConfigError
from controllers.laws import registry
from controllers.laws.shape_lag import ShapeLagController, ShapeLagSettings
from controllers.model.params import Params
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.plant.tracker import Tracker
from tensegrity_sim.runs.loop import simulate
from tensegrity_sim.runs.metrics import log_metrics

ROOT = Path(__file__).resolve().parents[3]
FAST = ROOT / "scenarios" / "fast_50mms.toml"


# --- the law's settings ----------------------------------------------------------------------
@pytest.mark.parametrize(
    ("key", "value", "needle"),
    [
        ("compensation", 2.0, "compensation = 2.0 is out of range"),
        ("compensation", -0.1, "compensation = -0.1 is out of range"),
        ("relinearize", 0.0, "relinearize = 0.0 is out of range"),
        ("estimator", "kalman", "estimator"),
        ("latency", 2.0, "latency = 2.0 is out of range"),
        ("tracker_filter", float("nan"), "tracker_filter"),
        ("no_such_key", 1, "no_such_key"),
    ],
)
def test_shape_lag_settings_are_validated(key, value, needle):
    with pytest.raises(ConfigError, match=needle) as e:
        ShapeLagSettings.from_mapping({key: value}, "f.toml")
    assert "f.toml" in str(e.value)


def test_shape_lag_is_registered_and_defaults_feed_forward():
    assert "shape_lag" in registry.law_names()
    s = ShapeLagSettings()
    assert s.feedforward is True and s.compensation == (0.8, 1.0, 1.0)
    c = registry.make_controller("shape_lag", Params(), s)
    assert isinstance(c, ShapeLagController) and c.feedforward is True


def test_compensation_zero_is_eq14_with_feedforward():
    """compensation = 0 gives the qdot of Eq. 14 with feed-forward (same J^+, same null term)."""
    p = Params()
    q = [0.27, 0.25, 0.08, 0.06]
    from controllers.model import kinematics

    x = kinematics.forward(np.array(q), p).tolist()
    xr = [x[0] + 1e-3, x[1] - 2e-3, x[2] + 0.01]
    xd = [0.01, -0.02, 0.05]
    eq14 = registry.make_controller("gradient_projection", p, {"feedforward": True})
    sl = ShapeLagController(p, ShapeLagSettings(compensation=0.0))
    sl.set_time(0.0)
    np.testing.assert_allclose(sl.velocity(q, x, xr, xd), eq14.velocity(q, x, xr, xd), atol=1e-12)


# --- the tracker's latency -------------------------------------------------------------------
@pytest.mark.parametrize("delay", [0, 1, 5])
def test_tracker_delays_by_exactly_the_latency(delay):
    tr = Tracker(delay, 0.0, 0.0, np.random.default_rng(0))
    out = [tr.measure((float(i), 2.0 * i, -float(i)))[0] for i in range(12)]
    # tick i delivers the pose of tick i - delay (the first one until then)
    assert out == [float(max(0, i - delay)) for i in range(12)]


def test_tracker_noise_is_drawn_when_measured():
    a = Tracker(3, 1e-3, 1e-3, np.random.default_rng(7))
    b = Tracker(0, 1e-3, 1e-3, np.random.default_rng(7))
    pa = [a.measure((0.0, 0.0, 0.0)) for _ in range(10)]
    pb = [b.measure((0.0, 0.0, 0.0)) for _ in range(10)]
    assert pa[3:] == pb[:7]


def test_latency_setting_is_validated_and_not_written_when_off(tmp_path):
    base = load_scenario(ROOT / "scenarios" / "paper_fig3.toml")
    assert "latency" not in base.to_dict()["feedback"]
    pose = {"feedback.kind": "pose"}
    s = base.with_overrides(pose | {"feedback.latency": 0.02})
    assert s.feedback.latency_ticks(s.sim.control_rate) == 5
    assert s.to_dict()["feedback"]["latency"] == 0.02
    with pytest.raises(ConfigError, match="multiple of the control period"):
        base.with_overrides(pose | {"feedback.latency": 0.003})
    with pytest.raises(ConfigError, match=r"feedback\.kind"):
        base.with_overrides({"feedback.latency": 0.004})
    with pytest.raises(ConfigError, match=r"feedback\.latency = -0\.004 is out of range"):
        base.with_overrides(pose | {"feedback.latency": -0.004})


def test_latency_in_the_loop_is_the_delayed_true_pose():
    s = load_scenario(FAST).with_overrides(
        {"feedback.kind": "pose", "feedback.latency": 0.012, "sim.duration": 0.3}
    )
    log = simulate(s, progress=False)
    from tensegrity_sim.runs.loop import COLUMNS

    col = {n: i for i, n in enumerate(COLUMNS)}
    D = log.data
    true = D[:, [col["x"], col["y"], col["phi"]]]
    fb = D[:, [col["x_fb"], col["y_fb"], col["phi_fb"]]]
    np.testing.assert_array_equal(fb[3:], true[:-3])
    np.testing.assert_array_equal(fb[:3], np.repeat(true[:1], 3, axis=0))


# --- step and chirp references ---------------------------------------------------------------
def _excited(kind):
    return load_scenario(ROOT / "scenarios" / "speed_excitation.toml").with_overrides(
        {"reference.kind": kind}
    )


def test_step_reference_values():
    s = _excited("step")
    path, ex = s.path, s.path.excitation
    w = path.waypoints[0]
    before, after = path.reference(ex.start - 1e-3), path.reference(ex.start + 1e-3)
    assert (before.R0, before.phi) == (w.R0, w.phi)
    assert pytest.approx(w.R0 + ex.R0_amplitude) == after.R0
    assert after.phi == pytest.approx(w.phi + ex.phi_amplitude)
    assert after.xdot == (0.0, 0.0, 0.0) or np.allclose(after.xdot, 0.0)
    assert s.duration == pytest.approx(ex.start + ex.duration)


def test_chirp_reference_derivative_matches_finite_differences():
    s = _excited("chirp")
    path, ex = s.path, s.path.excitation
    h = 1e-6
    for t in np.linspace(ex.start + 0.01, ex.start + ex.duration - 0.01, 37):
        r = path.reference(float(t))
        fd = (np.array(path.reference(t + h).x) - np.array(path.reference(t - h).x)) / (2 * h)
        np.testing.assert_allclose(r.xdot, fd, rtol=1e-5, atol=1e-7)
    # the sweep's instantaneous frequency runs f0 -> f1: zero crossings get denser
    t = np.linspace(ex.start, ex.start + ex.duration, 40001)
    dR = np.array([path.polar(float(ti))[0] for ti in t]) - path.waypoints[0].R0
    crossings = t[1:][np.diff(np.sign(dR)) != 0]
    gaps = np.diff(crossings)
    assert gaps[0] > 5 * gaps[-1]
    assert 1 / (2 * gaps[-1]) == pytest.approx(ex.f1, rel=0.05)
    assert path.reference(ex.start + ex.duration + 0.1).R0 == path.waypoints[0].R0


def test_reference_section_is_validated():
    base = load_scenario(ROOT / "scenarios" / "paper_fig3.toml")
    assert "reference" not in base.to_dict()
    with pytest.raises(ConfigError, match=r"reference\.kind"):
        base.with_overrides({"reference.kind": "ramp"})
    with pytest.raises(ConfigError, match=r"reference\.R0_amplitude"):
        base.with_overrides({"reference.kind": "step"})
    with pytest.raises(ConfigError, match=r"reference\.f1"):
        base.with_overrides({"reference.kind": "chirp", "reference.R0_amplitude": 1e-3,
                             "reference.f1": 0.0})  # fmt: skip
    with pytest.raises(ConfigError, match="reference"):
        base.with_overrides({"reference.f0": 1.0})  # keys of a step/chirp need its kind


# --- the 50 mm/s scenario --------------------------------------------------------------------
def test_fast_50mms_loads_with_its_comparison():
    s = load_scenario(FAST)
    assert s.path.speed == 0.05
    names = ["eq14", "eq14_ff", "shape_lag", "eq14_ff_1khz", "shape_lag_1khz"]
    assert [v.name for v in s.variants] == names
    runs = [s.with_overrides(v.set) for v in s.variants]
    assert [type(r.controller).law for r in runs] == ["gradient_projection", "gradient_projection",
                                                      "shape_lag", "gradient_projection",
                                                      "shape_lag"]  # fmt: skip
    assert [r.controller.feedforward for r in runs] == [False, True, True, True, True]
    assert [r.sim.control_rate for r in runs] == [250.0, 250.0, 250.0, 1000.0, 1000.0]


def _run(scenario, variant, **over):
    v = next(v for v in scenario.variants if v.name == variant)
    s = scenario.with_overrides(dict(v.set) | over)
    log = simulate(s, progress=False)
    assert log.status == "ok", log.error
    return log_metrics(s, log)


def test_shape_lag_beats_feedforward_alone_over_three_seconds():
    """The first 3 s at 50 mm/s (the start from rest, arc AB, corner B): the law's radius
    error, angle error and dynamic deviation are below those of Eq. 14 + feed-forward."""
    s = load_scenario(FAST)
    ff = _run(s, "eq14_ff", **{"sim.duration": 3.0})
    sl = _run(s, "shape_lag", **{"sim.duration": 3.0})
    assert sl["mean_radius_error_mm"] < ff["mean_radius_error_mm"]
    assert sl["mean_angle_error_deg"] < ff["mean_angle_error_deg"]
    assert sl["mean_dynamic_deviation_mm"] > 0.0  # the lag is there, the law steers around it
    assert sl["saturation_any_fraction"] == 0.0


@pytest.mark.slow
def test_fast_50mms_goal_errors_and_saturation():
    m = _run(load_scenario(FAST), "shape_lag")
    assert m["mean_radius_error_mm"] <= 0.1
    assert m["mean_angle_error_deg"] <= 0.05
    assert m["saturation_any_fraction"] == 0.0


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="not reached at 250 Hz: the set-points are held for a control period, so a cable "
    "moving at v gets a set-point step kp v / f per tick (1e5 N/m x 0.02 m/s / 250 Hz = 8 N) "
    "and its 3-17 N pull touches 0 (docs/dynamics-at-speed.md)",
)
def test_fast_50mms_goal_cable_pull_at_250hz():
    m = _run(load_scenario(FAST), "shape_lag")
    assert m["min_cable_tension_after_1s_N"] >= 0.5


@pytest.mark.slow
def test_fast_50mms_every_goal_at_1khz():
    m = _run(load_scenario(FAST), "shape_lag_1khz")
    assert m["mean_radius_error_mm"] <= 0.1
    assert m["mean_angle_error_deg"] <= 0.05
    assert m["saturation_any_fraction"] == 0.0
    assert m["min_cable_tension_after_1s_N"] >= 0.5


def test_dynamic_deviation_is_zero_for_a_static_log():
    from controllers.model import kinematics
    from tensegrity_sim.runs.metrics import summary_metrics

    p = Params()
    q = np.tile([0.27, 0.25, 0.08, 0.06], (5, 1))
    x = kinematics.forward(q, p)
    t = np.linspace(0.0, 2.0, 5)
    ell = kinematics.spring_lengths(q, p)
    sat, ten = np.zeros((5, 4)), np.full((5, 2), 3.0)
    m = summary_metrics(x, np.full(5, 0.235), x[:, 2], sat, ten, ell, p, (0.0, 0.5), "paper",
                        q=q, t=t)  # fmt: skip
    assert m["mean_dynamic_deviation_mm"] == pytest.approx(0.0, abs=1e-9)
    assert m["min_cable_tension_after_1s_N"] == 3.0
    x2 = x.copy()
    x2[:, 0] += 1e-3
    m2 = summary_metrics(x2, np.full(5, 0.235), x[:, 2], sat, ten, ell, p, (0.0, 0.5), "paper",
                         q=q, t=t)  # fmt: skip
    assert m2["mean_dynamic_deviation_mm"] == pytest.approx(1.0)
    assert math.isclose(m2["max_dynamic_deviation_mm"], 1.0)


def test_sweep_figure_draws_a_key_of_names(tmp_path):
    from tensegrity_sim.runs.plots import sweep_figure

    rows = [
        {"reference.kind": k, "controller.law": law, "mean_radius_error_mm": v}
        for (k, law), v in zip(
            [("step", "a"), ("step", "b"), ("chirp", "a"), ("chirp", "b")],
            [1.0, 2.0, 3.0, 4.0],
            strict=True,
        )
    ]
    figs = sweep_figure(tmp_path, rows, "reference.kind", "mean_radius_error_mm",
                        ["controller.law"])  # fmt: skip
    assert figs[0].is_file() and figs[0].stat().st_size > 0


def test_shape_lag_model_predicts_the_dynamic_deviation_of_a_run():
    """The law's filter, replayed on the measured lengths of Eq. 14 + feed-forward at 50 mm/s
    (3 s: the start and corner B), predicts the measured deviation x - forward(q)."""
    from controllers.laws.shape_lag import _LagModel
    from controllers.model import kinematics
    from tensegrity_sim.runs.loop import COLUMNS

    s = load_scenario(FAST)
    v = next(v for v in s.variants if v.name == "eq14_ff")
    sc = s.with_overrides(dict(v.set) | {"sim.duration": 3.0})
    D = simulate(sc, progress=False).data
    col = {n: i for i, n in enumerate(COLUMNS)}
    q = D[:, [col[f"rho_{a}"] for a in ("b1", "b2", "c1", "c2")]]
    x = D[:, [col["x"], col["y"], col["phi"]]]
    dev = x - kinematics.forward(q, sc.params)
    dt = 1.0 / sc.sim.control_rate
    state, pred, model = np.zeros(16), np.zeros((len(q), 3)), None
    for k in range(len(q)):
        if k % 25 == 0:  # every 0.1 s, as the law's default
            model = _LagModel(q[k], sc.params)
        pred[k] = model.Cf @ state[:8]
        if k + 1 < len(q):
            state = model.advance(state, (q[k + 1] - q[k]) / dt, dt)
    measured = np.hypot(dev[:, 0], dev[:, 1]).mean()
    residual = np.hypot(*(dev - pred)[:, :2].T).mean()
    assert measured > 1e-4  # 0.1 mm: the lag is there
    assert residual < 0.25 * measured
    assert np.abs(dev - pred)[:, 2].mean() < 0.25 * np.abs(dev[:, 2]).mean()


def test_closed_loop_reset_empties_the_delay_line():
    """A new episode (``ClosedLoop.reset``) starts with the tracker's first measurement, not the
    last episode's delayed poses."""
    from tensegrity_sim.plant.tick import ClosedLoop
    from tensegrity_sim.runs.loop import initial_configuration

    s = load_scenario(FAST).with_overrides({"feedback.kind": "pose", "feedback.latency": 0.02})
    loop = ClosedLoop(s)
    q0 = initial_configuration(s)
    obs = loop.reset(q0)
    for _ in range(10):
        loop.step([0.02, -0.02, 0.01, -0.01])
        obs = loop.observe()
    assert obs.feedback != tuple(obs.reading.pose)  # 5 ticks late while moving
    obs = loop.reset(q0)
    assert obs.feedback == tuple(obs.reading.pose)
