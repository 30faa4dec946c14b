"""Processes and signals: workers never outlive the batch, finished runs survive any stop.

Every test here drives the real command line in a subprocess (``python -m tensegrity_sim``)
and injects the fault from outside: SIGINT or SIGTERM to the main process alone or to its
process group, ``kill -9`` of the main process at a random moment. Durations are tiny
(``--set sim.duration=...``) so that the file stays within CI's time budget; ``--slow`` tries
more kill moments.
"""

from __future__ import annotations

import csv
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tensegrity_sim.runs.results import read_states, read_summary, read_timeseries

ROOT = Path(__file__).resolve().parents[3]
PAPER = ROOT / "scenarios" / "paper_fig3.toml"
VOLATILE = ("wall_time_s", "real_time_factor")
pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc")


def _cli(*args: str, session: bool = False) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "tensegrity_sim", *args]
    return subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=session)  # fmt: skip


def _state(pid: int) -> str | None:
    """The /proc state letter of pid (None: no such process)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[1].split()[0]


def _children(pid: int) -> set[int]:
    """Live processes whose parent is pid."""
    out = set()
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                fields = (d / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and fields[0] != "Z":
                out.add(int(d.name))
    return out


def _wait_gone(pids: set[int], timeout: float) -> set[int]:
    """Wait until every pid is gone or a zombie; the ones still alive after timeout."""
    deadline = time.monotonic() + timeout
    alive = set(pids)
    while alive and time.monotonic() < deadline:
        alive = {p for p in alive if _state(p) not in (None, "Z")}
        time.sleep(0.1)
    return alive


def _wait_for(pred, timeout: float, proc: subprocess.Popen) -> None:
    deadline = time.monotonic() + timeout
    while not pred():
        if proc.poll() is not None:
            raise AssertionError(f"command ended early:\n{proc.stdout.read()}")
        if time.monotonic() > deadline:
            proc.kill()
            raise AssertionError("timed out waiting")
        time.sleep(0.05)


def _stable(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in VOLATILE and k != "scenario"}


def _check_no_damage(folder: Path) -> None:
    """Every file of a batch folder reads back whole; no temporary file is left behind."""
    assert not list(folder.rglob("*.tmp")), list(folder.rglob("*.tmp"))
    for f in folder.rglob("*.json"):
        json.loads(f.read_text(encoding="utf-8"))
    for f in folder.rglob("timeseries.csv"):
        read_timeseries(f)
    for f in folder.rglob("states.npy"):
        read_states(f)
    for f in folder.rglob("*.png"):
        from PIL import Image

        with Image.open(f) as im:
            im.verify()


# --- stopping a batch: Ctrl-C / SIGTERM, to the main process alone or to its group ----------
STOPS = {
    "sigint-main": (signal.SIGINT, False, 130),
    "sigterm-group": (signal.SIGTERM, True, 143),
}


@pytest.mark.parametrize("how", list(STOPS))
def test_stop_keeps_finished_points_and_ends_every_worker(tmp_path, how):
    """Two short points finish, a long one runs: the stop records the two as done, writes the
    long one's rows so far as ``interrupted``, and leaves no worker behind."""
    sig, group, code = STOPS[how]
    out = tmp_path / "sweep"
    proc = _cli("sweep", str(PAPER), "--out", str(out), "--jobs", "2", "--quiet",
                "--grid", "sim.duration=0.3,0.4,200", session=group)  # fmt: skip
    _wait_for(lambda: all((out / p / "summary.json").exists() for p in ("p0000", "p0001")),
              120, proc)  # fmt: skip
    _wait_for(lambda: len(_children(proc.pid)) >= 2, 30, proc)
    time.sleep(1.0)  # p0002 is simulating
    workers = _children(proc.pid)
    if group:
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    stdout, _ = proc.communicate(timeout=120)
    assert proc.returncode == code, stdout
    assert not _wait_gone(workers, 10), "a worker outlived its parent"
    index = json.loads((out / "summary.json").read_text())
    assert sorted(index["runs"]) == ["p0000", "p0001"]
    assert index["missing"] == ["p0002"] and not index["complete"]
    partial = read_summary(out / "p0002")
    assert partial["status"] == "interrupted" and partial["rows"] > 0
    _check_no_damage(out)


# --- kill -9 of the main process: no orphan --------------------------------------------
def _descendants(pid: int) -> set[int]:
    out, todo = set(), [pid]
    while todo:
        kids = _children(todo.pop())
        out |= kids
        todo += kids
    return out


BACKENDS = [pytest.param("local", id="local"),
            pytest.param("dask", id="dask", marks=pytest.mark.slow)]  # fmt: skip


@pytest.mark.parametrize("backend", BACKENDS)
def test_kill_9_of_the_main_process_ends_its_workers_mid_run(tmp_path, backend):
    """Workers simulating long points end within seconds of a kill -9 of their parent: they do
    not finish their point first, nor wait for work that will never come."""
    if backend == "dask":
        pytest.importorskip("distributed")
    out = tmp_path / "sweep"
    proc = _cli("sweep", str(PAPER), "--out", str(out), "--jobs", "2", "--quiet", "--backend",
                backend, "--grid", "controller.k=0,1e6", "--set", "sim.duration=600")  # fmt: skip
    _wait_for(lambda: len(_descendants(proc.pid)) >= 2, 120, proc)
    time.sleep(4.0)  # workers started, imported, simulating
    workers = _descendants(proc.pid)
    proc.kill()
    proc.wait(timeout=30)
    proc.stdout.close()
    assert not _wait_gone(workers, 5), "a worker outlived its parent by more than 5 s"
    # a local worker writes the rows of its point so far, as interrupted, then exits
    assert all(json.loads(f.read_text())["status"] == "interrupted"
               for f in out.rglob("summary.json"))  # fmt: skip


# --- kill -9 of the main process at random moments, then a rerun --------------------------
def _batch_args(kind: str, out: Path) -> list[str]:
    common = ["--out", str(out), "--jobs", "2", "--quiet", "--set", "sim.duration=0.4"]
    if kind == "compare":
        return ["compare", str(PAPER), *common]
    return ["sweep", str(PAPER), *common, "--grid", "controller.k=0,1e5,1e6"]


@pytest.mark.parametrize("kind", ["compare", "sweep"])
def test_kill_9_at_random_moments_then_rerun_equals_an_uninterrupted_run(tmp_path, kind, request):
    """kill -9 of the main process at seeded random moments of the batch (one in CI, five with
    --slow), each time on the same folder: its workers end within seconds and no file is
    damaged; the rerun completes, and its results equal an uninterrupted run's, file for file."""
    ref_dir, out = tmp_path / "reference", tmp_path / "batch"
    t0 = time.monotonic()
    ref = _cli(*_batch_args(kind, ref_dir))
    stdout, _ = ref.communicate(timeout=300)
    assert ref.returncode == 0, stdout
    full = time.monotonic() - t0
    rng = random.Random(20210601)
    for _ in range(5 if request.config.getoption("--slow") else 1):
        moment = rng.uniform(0.1, 0.7) * full
        proc = _cli(*_batch_args(kind, out))
        seen: set[int] = set()
        deadline = time.monotonic() + moment
        while time.monotonic() < deadline and proc.poll() is None:
            seen |= _children(proc.pid)
            time.sleep(0.02)
        proc.kill()
        proc.wait(timeout=30)
        proc.stdout.close()
        assert proc.returncode == -signal.SIGKILL, f"finished before the kill at {moment:.2f} s"
        assert not _wait_gone(seen, 15), f"workers outlived a kill -9 at {moment:.2f} s"
        _check_no_damage(out)
    rerun = _cli(*_batch_args(kind, out))
    stdout, _ = rerun.communicate(timeout=300)
    assert rerun.returncode == 0, stdout
    _check_no_damage(out)
    index = json.loads((out / "summary.json").read_text())
    expected = json.loads((ref_dir / "summary.json").read_text())
    assert index["complete"] and sorted(index["runs"]) == sorted(expected["runs"])
    for name, s in expected["runs"].items():
        assert _stable(index["runs"][name]) == _stable(s)
        for f in ("timeseries.csv", "scenario.toml", "states.npy"):
            assert (out / name / f).read_bytes() == (ref_dir / name / f).read_bytes()
    table = "sweep.csv" if kind == "sweep" else "summary.md"
    assert _table_without_times(out / table) == _table_without_times(ref_dir / table)


def _table_without_times(path: Path) -> list:
    """sweep.csv's rows or summary.md's lines, without the wall-time columns or row."""
    if path.suffix == ".csv":
        with path.open(newline="") as f:
            return [{k: v for k, v in r.items() if k not in VOLATILE} for r in csv.DictReader(f)]
    return [ln for ln in path.read_text().splitlines() if not ln.startswith("| wall time")]
