"""compare and sweep: batch folders, figures, resuming, failures, backends."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from tensegrity_sim.cli import main
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.runs.batch import grid_points, parse_grid, run_points
from tensegrity_sim.runs.workers import KILL_HOOK

PAPER = Path(__file__).resolve().parents[3] / "scenarios" / "paper_fig3.toml"
SHORT = ["--set", "sim.duration=3.0", "--quiet"]
VOLATILE = ("wall_time_s", "real_time_factor")


def _stable(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in VOLATILE}


@pytest.fixture(scope="module")
def compare_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("compare")
    assert main(["compare", str(PAPER), "--out", str(out), "--jobs", "2", *SHORT]) == 0
    return out


def test_compare_writes_runs_table_and_figures(compare_dir):
    """compare writes one run folder per variant, summary.json/.md and PNG+SVG figures."""
    index = json.loads((compare_dir / "summary.json").read_text())
    assert index["variants"] == ["k0", "k1e6"] and index["complete"]
    for v in index["variants"]:
        for f in ("timeseries.csv", "summary.json", "scenario.toml", "states.npy"):
            assert (compare_dir / v / f).exists()
        own = json.loads((compare_dir / v / "summary.json").read_text())
        assert _stable({k: x for k, x in own.items() if k != "scenario"}) == _stable(
            index["runs"][v]
        )
    md = (compare_dir / "summary.md").read_text()
    assert "| k0 (ours) | k0 (paper) | k1e6 (ours) | k1e6 (paper) |" in md
    assert "| mean radius error [mm] |" in md and "| 0.88 |" in md and "| 0.28 |" in md
    for stem in ("fig3_paths", "fig3_errors", "actuators", "springs", "tensions"):
        for ext in ("png", "svg"):
            assert (compare_dir / f"{stem}.{ext}").stat().st_size > 1000


def test_compare_variants_are_the_scenario_with_overrides(compare_dir):
    """Variant k0 is the scenario with controller.k = 0; k1e6 is the scenario as written."""
    k0 = load_scenario(compare_dir / "k0" / "scenario.toml")
    k1 = load_scenario(compare_dir / "k1e6" / "scenario.toml")
    base = load_scenario(PAPER, {"sim.duration": 3.0})
    assert k0.controller.k == 0.0 and k1.hash() == base.hash()
    assert k0.hash() == base.with_overrides({"controller.k": 0.0}).hash()


def test_rerun_does_only_what_is_missing(compare_dir):
    """A rerun skips finished variants (same hash) and redoes one whose summary is gone."""
    keep = (compare_dir / "k1e6" / "timeseries.csv").stat().st_mtime_ns
    (compare_dir / "k0" / "summary.json").unlink()
    base = load_scenario(PAPER, {"sim.duration": 3.0})
    from tensegrity_sim.runs.batch import variant_points

    events = []
    result = run_points(variant_points(base), compare_dir, jobs=1,
                        on_event=lambda e, n, s: events.append((e, n)))  # fmt: skip
    assert ("skip", "k1e6") in events and ("done", "k0") in events
    assert (compare_dir / "k1e6" / "timeseries.csv").stat().st_mtime_ns == keep
    assert result.complete and result.skipped == ["k1e6"]


def test_changed_scenario_is_not_reused(tmp_path):
    """A folder holding a run of a different scenario (hash) is run again, not reused."""
    base = load_scenario(PAPER, {"sim.duration": 1.0})
    pts = grid_points(base, {"controller.k": [0.0]})
    run_points(pts, tmp_path, jobs=1)
    pts2 = grid_points(load_scenario(PAPER, {"sim.duration": 1.5}), {"controller.k": [0.0]})
    r = run_points(pts2, tmp_path, jobs=1)
    assert r.skipped == [] and list(r.summaries) == ["p0000"]
    assert r.summaries["p0000"]["sim_time_s"] == pytest.approx(1.5, abs=1e-6)


def test_a_failing_variant_is_reported_while_the_others_complete(tmp_path):
    """A diverging point is reported with its error; the other points finish normally."""
    base = load_scenario(
        PAPER, {"sim.duration": 2.0, "controller.units": "si", "controller.k": 1.0}
    )
    grid = {"controller.P": [[2.0, 2.0, 5.7], [1000.0, 1000.0, 1000.0], [3.0, 3.0, 6.0]]}
    r = run_points(grid_points(base, grid), tmp_path, jobs=2)
    assert set(r.summaries) == {"p0000", "p0001", "p0002"}
    assert r.summaries["p0001"]["status"] == "failed"
    assert "branch flip" in r.summaries["p0001"]["error"]
    assert r.summaries["p0000"]["status"] == r.summaries["p0002"]["status"] == "ok"


def test_killed_worker_keeps_finished_points_and_rerun_completes(tmp_path, monkeypatch):
    """A worker killed mid-batch: finished points are kept, the rest reported missing, and a
    rerun of the same folder runs only the missing ones."""
    base = load_scenario(PAPER, {"sim.duration": 1.0})
    pts = grid_points(base, {"controller.k": [0.0, 1e5, 1e6]})
    run_points(pts[:1], tmp_path, jobs=1)  # p0000 already finished earlier
    monkeypatch.setenv(KILL_HOOK, "p0001")
    r = run_points(pts, tmp_path, jobs=2)
    assert "p0000" in r.skipped and "p0001" in r.missing and not r.complete
    monkeypatch.delenv(KILL_HOOK)
    r2 = run_points(pts, tmp_path, jobs=2)
    assert r2.complete and "p0000" in r2.skipped and "p0001" not in r2.skipped


def test_parse_grid_values_are_toml():
    """Grid values are parsed as TOML; commas inside brackets do not split values."""
    g = parse_grid(["controller.k=0,1e4,1e6", "controller.P=[2.0, 2.0, 0.1],[1.0, 1.0, 0.1]"])
    assert g == {"controller.k": [0, 1e4, 1e6],
                 "controller.P": [[2.0, 2.0, 0.1], [1.0, 1.0, 0.1]]}  # fmt: skip


def test_bad_grid_fails_before_running(tmp_path):
    """A grid value out of range fails validation (file, key, value) before any point runs."""
    code = main(["sweep", str(PAPER), "--grid", "controller.k=0,-5", "--out", str(tmp_path)])
    assert code == 2 and not any(tmp_path.iterdir())


def test_sweep_local_and_dask_give_identical_numbers(tmp_path):
    """The same sweep on the local pool and on a 2-worker Dask LocalCluster agrees exactly."""
    pytest.importorskip("distributed")
    args = ["--grid", "controller.k=0,1e4,1e5,1e6", "--set", "sim.duration=4.0", "--quiet"]
    a, b = tmp_path / "local", tmp_path / "dask"
    assert main(["sweep", str(PAPER), "--out", str(a), "--jobs", "2", *args]) == 0
    assert main(["sweep", str(PAPER), "--out", str(b), "--backend", "dask", "--jobs", "2",
                 *args]) == 0  # fmt: skip
    ia, ib = (json.loads((d / "summary.json").read_text()) for d in (a, b))
    assert list(ia["runs"]) == list(ib["runs"]) == ["p0000", "p0001", "p0002", "p0003"]
    for n in ia["runs"]:
        assert _stable(ia["runs"][n]) == _stable(ib["runs"][n])
    rows = (a / "sweep.csv").read_text().splitlines()
    assert rows[0].startswith("point,controller.k,status,mean_radius_error_mm") and len(rows) == 5
    assert (a / "sweep_mean_radius_error_mm.png").exists()
    assert os.path.getsize(b / "sweep_mean_radius_error_mm.svg") > 1000


def test_ctrl_c_keeps_finished_points_and_reports_the_missing(tmp_path):
    """SIGINT during a sweep: exit 130, finished points kept, the rest listed as missing."""
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "tensegrity_sim", "sweep", str(PAPER), "--out", str(out), "--jobs",
           "1", "--grid", "controller.k=0,1e5,1e6", "--set", "sim.duration=120.0"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 120
    while not (out / "p0000" / "summary.json").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)  # into the second point
    proc.send_signal(signal.SIGINT)
    stdout, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, stdout
    index = json.loads((out / "summary.json").read_text())
    assert index["runs"]["p0000"]["status"] == "ok"
    assert "p0002" in index["missing"] and not index["complete"]
    assert "missing (interrupted; rerun the same command" in stdout


@pytest.mark.parametrize("public", [False, True])
def test_stop_workers_terminates_then_kills_after_the_grace(public: bool) -> None:
    """SIGTERM first (Python 3.14's terminate_workers when there is one, emulated here), then
    SIGKILL for a worker that ignores it once the grace is over; the pool is shut down."""
    import concurrent.futures as cf
    import multiprocessing as mp
    import signal
    import time

    from tensegrity_sim.runs.workers import stop_workers

    ex = cf.ProcessPoolExecutor(1, mp_context=mp.get_context("spawn"))
    ex.submit(signal.signal, signal.SIGTERM, signal.SIG_IGN).result()  # the worker ignores it
    busy = ex.submit(time.sleep, 60)
    while not busy.running():  # handed to the worker (else shutdown would just cancel it)
        time.sleep(0.01)
    time.sleep(0.3)  # and begun there
    procs = list(ex._processes.values())
    called = []
    if public:

        def terminate_workers() -> None:  # what Python 3.14 does: shutdown, then SIGTERM
            called.append(True)
            ex.shutdown(wait=False, cancel_futures=True)
            for p in procs:
                p.terminate()

        ex.terminate_workers = terminate_workers  # type: ignore[attr-defined]
    t0 = time.monotonic()
    stop_workers(ex, grace=1.0)
    waited = time.monotonic() - t0
    assert called == ([True] if public else [])
    assert 1.0 <= waited < 10.0 and not any(p.is_alive() for p in procs)
    with pytest.raises(RuntimeError):  # shut down: nothing new is accepted
        ex.submit(time.sleep, 0)
