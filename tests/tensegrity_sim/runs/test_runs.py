"""Run folders whatever happens: failed runs keep their summary, health warnings, streaming.

A run that fails for any reason writes its folder (status, reason, rows so far); a run that
finishes with slack cables, spring-range violations or a tracking error beyond its band says so
(``status = "warnings"``); a run written in chunks gives the same files as one written whole;
a run too long for the disk is refused before it starts.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from tensegrity_sim import cli
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.runs import metrics, runwriter
from tensegrity_sim.runs.health import SLACK_N, is_slack, run_health, tracking_band
from tensegrity_sim.runs.loop import COLUMNS, simulate
from tensegrity_sim.runs.results import read_summary, write_run
from tensegrity_sim.runs.tables import summary_markdown

ROOT = Path(__file__).resolve().parents[3]
PAPER = ROOT / "scenarios" / "paper_fig3.toml"
COL = {c: i for i, c in enumerate(COLUMNS)}
VOLATILE = ("wall_time_s", "real_time_factor")


@pytest.fixture(scope="module")
def short():
    """The paper's scenario for 1 s, and its log."""
    s = load_scenario(PAPER, {"sim.duration": 1.0})
    return s, simulate(s, progress=False)


def test_a_healthy_run_is_ok_with_its_health_figures(short, tmp_path):
    """The paper's run: no slack tick, no spring-range violation, well inside its band."""
    s, log = short
    summary = write_run(tmp_path, s, log)
    assert summary["status"] == "ok" and summary["warnings"] == []
    h = summary["health"]
    assert h["slack_ticks"] == 0 and h["spring_violation_ticks"] == 0
    assert h["tracking_band_mm"] == pytest.approx(2.5)  # 5 mm/s / 2 s^-1
    assert h["mean_radius_error_mm"] == pytest.approx(summary["mean_radius_error_mm"])


def test_tracking_band_follows_speed_gain_and_noise():
    """v / P + 3 sigma: twice the speed, twice the band; noise adds 3 sigma."""
    base = load_scenario(PAPER)
    fast = base.with_overrides({"path.speed": 0.01})
    noisy = base.with_overrides({"feedback.kind": "pose", "feedback.noise_position": 1e-4})
    assert tracking_band(fast) == pytest.approx(2 * tracking_band(base))
    assert tracking_band(noisy) == pytest.approx(tracking_band(base) + 3e-4)


def _damaged(log, slack_rows=slice(0, 0), radius=None, spring=None):
    data = log.data.copy()
    data[slack_rows, COL["tension_c1"]] = -0.0  # a slack cable: pull exactly 0 (printed -0.000)
    if radius is not None:
        data[:, COL["radius_error"]] = radius
    if spring is not None:
        data[spring, COL["spring_c_top"]] = 1.0  # 1 m: far beyond l0c + delta_ec
    return log._replace(data=data)


def test_slack_cables_spring_violations_and_poor_tracking_are_warnings(short, tmp_path, capsys):
    """A third of the ticks slack, a few spring violations, a 17 mm mean radius error: the run
    finished (status "warnings"), and run's printout and summary.md name each problem."""
    s, log = short
    n = len(log.data)
    bad = _damaged(log, slack_rows=slice(0, n // 3), radius=0.017, spring=slice(0, 5))
    summary = write_run(tmp_path, s, bad)
    assert summary["status"] == "warnings"
    h = summary["health"]
    assert h["slack_ticks"] == n // 3 and h["spring_violation_ticks"] == 5
    assert h["mean_radius_error_mm"] == pytest.approx(17.0)
    text = " | ".join(summary["warnings"])
    assert "slack cables" in text and f"< {SLACK_N:g} N" in text
    assert "spring-range violations: 5 of" in text and "17.000 mm beyond the band 2.500 mm" in text
    from tensegrity_sim.cli.run import print_summary

    print_summary(summary)
    out = capsys.readouterr().out
    assert out.count("warning   ") == 3 and "-0.000" not in out
    index = {"scenario": "x", "variants": ["a"], "runs": {"a": summary}, "published": {}}
    md = summary_markdown(index)
    assert "Warnings (the run finished, but):" in md and "- a: slack cables" in md


def test_health_counts_nan_pulls_as_slack(short):
    """A NaN pull is not a taut cable."""
    s, log = short
    ten = log.data[:, [COL["tension_c1"], COL["tension_c2"]]].copy()
    ten[3, 1] = np.nan
    springs = log.data[:, [COL[c] for c in COLUMNS if c.startswith("spring_")]]
    h = run_health(s, ten, springs, log.data[:, COL["radius_error"]])
    assert h.slack_ticks == 1 and h.warnings


def test_one_slack_rule_for_numbers_and_arrays():
    """Below SLACK_N (or NaN) is slack, SLACK_N itself is taut: health, rewards, videos."""
    for pull in (0.0, -0.0, SLACK_N / 2, math.nan):
        assert is_slack(pull) is True
    for pull in (SLACK_N, 1.0, np.float64(2.4)):
        assert is_slack(pull) is False
    a = np.array([[0.0, 2.0], [np.nan, SLACK_N]])
    assert is_slack(a).tolist() == [[True, False], [True, False]]


def test_non_finite_metrics_make_a_failed_run_with_its_summary(tmp_path, capsys):
    """robot.K = 1e308: the spring energy overflows; the run's folder is still written, status
    failed, the reason, the metrics that were not finite (written as null; the summary writer
    used to raise); exit code 1. Whether MuJoCo warns first or integrates even this stiffness
    is its detail (legacy: a warning; discrete: integrated by MuJoCo 4.1, a warning at 3.13), so
    either reason is the product's; the overflow alone is tested below, without MuJoCo."""
    reason = (r"MuJoCo warning at t = \d+\.\d{4} s: mjWARN_[A-Z]+"
              r"|non-finite metrics \(.*mean_spring_energy_J")  # fmt: skip
    for physics in ("legacy", "standard"):
        out = tmp_path / physics
        code = cli.main(["run", str(PAPER), "--set", "robot.K=1e308", "--set",
                         "sim.duration=0.05", "--physics", physics, "--quiet", "--out",
                         str(out)])  # fmt: skip
        assert code == 1, capsys.readouterr()
        s = read_summary(out)
        # Which warning MuJoCo raises first is its detail (4.0 BADQACC, 4.1 BADQPOS)
        assert s["status"] == "failed"
        assert re.match(reason, s["error"]), s["error"]
        assert "mean_spring_energy_J" in s["non_finite_metrics"]
        assert s["mean_spring_energy_J"] is None
        assert (out / "timeseries.csv").is_file() and (out / "states.npy").is_file()


def test_non_finite_metrics_of_a_finished_run_make_it_failed(short, tmp_path):
    """A run that went to its end but whose numbers overflowed is failed, not ok."""
    s, log = short
    data = log.data.copy()
    data[2, COL["tension_c1"]] = -np.inf
    summary = write_run(tmp_path, s, log._replace(data=data))
    assert summary["status"] == "failed" and "non-finite metrics" in summary["error"]
    # the least pull, overall and of cable c1 (its per-cable metric)
    assert set(summary["non_finite_metrics"]) == {"min_cable_tension_N", "cable_min_pull_N.c1"}
    json.loads((tmp_path / "summary.json").read_text())  # valid JSON (no NaN, no Infinity)


def test_a_run_that_raises_writes_its_folder_then_is_an_internal_error(tmp_path, monkeypatch,
                                                                        capsys):  # fmt: skip
    """An exception inside the run (a bug): the folder says failed and why; exit 70."""
    import tempfile

    def boom(*_a, **_k):
        raise ZeroDivisionError("a bug in a law")

    monkeypatch.setattr("tensegrity_sim.runs.loop.simulate", boom)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    out = tmp_path / "run"
    code = cli.main(["run", str(PAPER), "--set", "sim.duration=0.05", "--quiet", "--out",
                     str(out)])  # fmt: skip
    assert code == cli.EXIT_INTERNAL
    assert "ZeroDivisionError: a bug in a law" in capsys.readouterr().err
    s = read_summary(out)
    assert s["status"] == "failed" and s["error"] == "ZeroDivisionError: a bug in a law"
    assert s["rows"] == 0


def test_a_run_written_in_chunks_equals_one_written_whole(short, tmp_path, monkeypatch):
    """Chunks of 97 rows: timeseries.csv, states.npy and scenario.toml byte for byte as the
    one-chunk writer; the combined metrics equal the whole-run ones (to rounding)."""
    s, log = short
    whole = write_run(tmp_path / "whole", s, log)
    monkeypatch.setattr("tensegrity_sim.runs.loop.CHUNK_ROWS", 97)
    chunked = write_run(tmp_path / "chunked", s, log)
    for f in ("timeseries.csv", "states.npy", "scenario.toml"):
        assert (tmp_path / "whole" / f).read_bytes() == (tmp_path / "chunked" / f).read_bytes()
    assert np.array_equal(np.load(tmp_path / "chunked" / "states.npy"), log.states)
    assert set(whole) == set(chunked)
    for k, v in whole.items():
        if k in VOLATILE:
            continue
        if isinstance(v, float):
            assert chunked[k] == pytest.approx(v, rel=1e-12, abs=1e-15), k
        elif k not in ("spring_range_violations", "saturation_fraction"):
            assert chunked[k] == v, k
    assert not list((tmp_path / "chunked").glob(".*"))  # no temporary left


def test_the_csv_writer_writes_savetxts_bytes(tmp_path, monkeypatch):
    """timeseries.csv's rows are np.savetxt's (%.12g) byte for byte, blocks or not, on
    awkward values: signed zeros, NaN, infinities, subnormals, integers, rounding ties."""
    rng = np.random.default_rng(3)
    data = rng.normal(size=(1100, 7)) * 10.0 ** rng.integers(-320, 300, size=(1100, 7))
    awkward = [-0.0, 0.0, np.nan, np.inf, -np.inf, 5e-324, 2.5, 1e16, 0.1, 123456789012.5, 7e22]
    data[: len(awkward), 0] = awkward
    data[:, 1] = rng.integers(-5, 5, size=len(data))  # integral values: "%.12g" % 3.0 = "3"
    for block in (1, 97, 512, 5000):
        monkeypatch.setattr(runwriter, "_CSV_BLOCK", block)
        with open(tmp_path / "ours.csv", "w") as f:
            runwriter._write_csv(f, data)
        with open(tmp_path / "numpy.csv", "w") as f:
            np.savetxt(f, data, fmt="%.12g", delimiter=",")
        assert (tmp_path / "ours.csv").read_bytes() == (tmp_path / "numpy.csv").read_bytes()


def test_combine_metrics_needs_a_rule_for_every_metric(short):
    """Every metric of a run declares its rule (in the run's order); a metric without one is
    an error, not a silent wrong number."""
    s, log = short
    assert list(metrics.log_metrics(s, log)) == list(metrics.COMBINE)
    with pytest.raises(ValueError, match="no rule"):
        metrics.combine_metrics([(1, {"median_x": 1.0}), (1, {"median_x": 2.0})])


def test_combine_metrics_by_their_rules():
    """Means weighted by rows (element by element), extremes without the chunks that have no
    sample, time ranges joined, integrals with the seams' trapezoids, a time at the minimum."""
    a = {"mean_h_a": 1.0, "saturation_fraction": [0.0, 1.0], "max_radius_error_mm": 2.0,
         "min_cable_tension_after_1s_N": None, "saturation_t_range_s": None,
         "h_a_integral_s": 1.0, "min_joint_margin_mm": 3.0,
         "t_min_joint_margin_s": 0.5}  # fmt: skip
    b = {"mean_h_a": 4.0, "saturation_fraction": [1.0, 1.0], "max_radius_error_mm": 1.0,
         "min_cable_tension_after_1s_N": 2.5, "saturation_t_range_s": [2.0, 3.0],
         "h_a_integral_s": 2.0, "min_joint_margin_mm": 1.0,
         "t_min_joint_margin_s": 2.5}  # fmt: skip
    whole = metrics.combine_metrics([(1, a), (2, b)], [{"h_a_integral_s": 0.25}])
    assert whole == {"mean_h_a": 3.0, "saturation_fraction": [2 / 3, 1.0],
                     "max_radius_error_mm": 2.0, "min_cable_tension_after_1s_N": 2.5,
                     "saturation_t_range_s": [2.0, 3.0], "h_a_integral_s": 3.25,
                     "min_joint_margin_mm": 1.0, "t_min_joint_margin_s": 2.5}  # fmt: skip


def test_a_run_too_long_for_the_disk_is_refused_before_it_starts(tmp_path, capsys,
                                                                 monkeypatch):  # fmt: skip
    """sim.duration = 1e9 (or path.speed = 1e-9): refused with the rows, the estimate and the
    free space, before anything runs (it used to try to allocate terabytes)."""

    def reached(*_a, **_k):
        raise AssertionError("simulated")

    monkeypatch.setattr("tensegrity_sim.runs.loop.simulate", reached)
    for over in ("sim.duration=1e9", "path.speed=1e-9"):
        code = cli.main(["run", str(PAPER), "--set", over, "--out", str(tmp_path / "x")])
        err = capsys.readouterr().err.strip()
        assert code == 2 and "needs up to" in err and "TB" in err and "free" in err, err


def test_the_announced_estimate_bounds_the_folder(short, tmp_path):
    """The run folder is smaller than the estimate announced before the run."""
    s, log = short
    write_run(tmp_path, s, log)
    rows, need = runwriter.run_budget(s)
    assert rows == len(log.data)
    used = sum(f.stat().st_size for f in tmp_path.iterdir())
    assert used < need
    data = json.loads((tmp_path / "summary.json").read_text())
    assert data["rows"] == rows


# --- streaming: run_to_folder -----------------------------------------------------------------
def test_a_streamed_run_equals_the_in_memory_one(short, tmp_path, monkeypatch):
    """run_to_folder in chunks of 50 ticks writes the same files as simulate + write_run."""
    s, log = short
    write_run(tmp_path / "memory", s, log)
    monkeypatch.setattr("tensegrity_sim.runs.loop.CHUNK_ROWS", 50)
    summary = runwriter.run_to_folder(s, tmp_path / "streamed", progress=False)
    for f in ("timeseries.csv", "states.npy", "scenario.toml"):
        assert (tmp_path / "memory" / f).read_bytes() == (tmp_path / "streamed" / f).read_bytes()
    memory = read_summary(tmp_path / "memory")
    assert summary["rows"] == memory["rows"] == len(log.data)
    assert summary["sim_time_s"] == memory["sim_time_s"] and summary["status"] == "ok"
    for k in ("mean_radius_error_mm", "max_radius_error_mm", "h_a_integral_s"):
        assert summary[k] == pytest.approx(memory[k], rel=1e-12)


def _peak_bytes(fn) -> int:
    """Peak traced memory of fn() [bytes], the cyclic garbage collector off (deterministic)."""
    import gc
    import tracemalloc

    gc.collect()
    gc.disable()
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
        gc.enable()


def test_memory_does_not_grow_with_the_duration(tmp_path, monkeypatch):
    """Streaming in chunks of 500 ticks: a run 5x longer peaks at about the same memory (its
    growth under a tenth of the in-memory simulate's, which holds every row)."""
    monkeypatch.setattr("tensegrity_sim.runs.loop.CHUNK_ROWS", 500)
    warm = load_scenario(PAPER, {"sim.duration": 0.1})
    runwriter.run_to_folder(warm, tmp_path / "warm", progress=False)  # imports, caches
    short_s = load_scenario(PAPER, {"sim.duration": 2.0})
    long_s = load_scenario(PAPER, {"sim.duration": 10.0})
    a = _peak_bytes(lambda: runwriter.run_to_folder(short_s, tmp_path / "a", progress=False))
    b = _peak_bytes(lambda: runwriter.run_to_folder(long_s, tmp_path / "b", progress=False))
    assert read_summary(tmp_path / "b")["rows"] == 10 * 250 + 1
    mem_a = _peak_bytes(lambda: simulate(short_s, progress=False))
    mem_b = _peak_bytes(lambda: simulate(long_s, progress=False))
    assert b - a < 0.1 * (mem_b - mem_a), (a, b, mem_a, mem_b)


def test_a_run_that_raises_mid_way_keeps_the_rows_logged_so_far(tmp_path, monkeypatch):
    """An exception at the 31st tick (chunks of 8): the folder holds the 30 ticks before it,
    status failed and the reason; the exception reaches the caller."""
    from tensegrity_sim.plant.plant import Plant

    calls = {"n": 0}
    failure = Plant.failure

    def failing(self, *a, **k):  # asked once per tick, after the physics steps
        calls["n"] += 1
        if calls["n"] == 31:
            raise RuntimeError("a bug at tick 31")
        return failure(self, *a, **k)

    monkeypatch.setattr(Plant, "failure", failing)
    monkeypatch.setattr("tensegrity_sim.runs.loop.CHUNK_ROWS", 8)
    s = load_scenario(PAPER, {"sim.duration": 1.0})
    with pytest.raises(RuntimeError, match="tick 31"):
        runwriter.run_to_folder(s, tmp_path, progress=False)
    summary = read_summary(tmp_path)
    assert summary["status"] == "failed" and summary["error"] == "RuntimeError: a bug at tick 31"
    assert summary["rows"] == 30
    assert len((tmp_path / "timeseries.csv").read_text().splitlines()) == 31  # header + rows
    assert np.load(tmp_path / "states.npy").shape[0] == 30


def test_a_diverging_streamed_run_keeps_its_rows_and_says_failed(tmp_path, monkeypatch):
    """Gains far too high flip the mechanism: status failed with the reason, the rows up to
    the failing tick kept, every file consistent."""
    monkeypatch.setattr("tensegrity_sim.runs.loop.CHUNK_ROWS", 64)
    s = load_scenario(PAPER, {"sim.duration": 2.0, "controller.units": "si", "controller.k": 1.0,
                              "controller.P": [1000.0, 1000.0, 1000.0]})  # fmt: skip
    summary = runwriter.run_to_folder(s, tmp_path, progress=False)
    assert summary["status"] == "failed" and "branch flip" in summary["error"]
    n = summary["rows"]
    assert 0 < n < 501
    assert len((tmp_path / "timeseries.csv").read_text().splitlines()) == n + 1
    assert np.load(tmp_path / "states.npy").shape[0] == n
