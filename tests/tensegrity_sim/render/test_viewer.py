"""`tensegrity-sim run --viewer`: fails at once without a display; under a (virtual) display the
run is paced and its numbers are those of the run without the viewer.

The display test runs the command under ``xvfb-run`` when it is installed (Debian:
``apt-get install xvfb``) and is skipped otherwise.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[3]
SCENARIO = ROOT / "scenarios" / "paper_fig3.toml"
SETS = ["--set", "sim.duration=1.0", "--set", "path.speed=0.02"]


def _cli(args: list[str], env: dict[str, str], wrap: list[str] | None = None):
    env = dict(env, PYTHONPATH=os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]))
    cmd = [*(wrap or []), sys.executable, "-m", "tensegrity_sim", *args]
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300, cwd=ROOT)


def test_no_display_fails_at_once_with_a_clear_message(tmp_path: Path) -> None:
    """Without DISPLAY/WAYLAND_DISPLAY: exit 2 before simulating, saying what to do."""
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    t0 = time.perf_counter()
    r = _cli(["run", str(SCENARIO), *SETS, "--viewer", "--quiet", "--out", str(tmp_path / "r")],
             env)  # fmt: skip
    assert r.returncode == 2, r.stderr
    for words in ("--viewer needs a window", "DISPLAY", "xvfb-run", "without --viewer"):
        assert words in r.stderr
    assert not (tmp_path / "r").exists()  # nothing was simulated or written
    assert time.perf_counter() - t0 < 30.0


def test_speed_without_viewer_is_refused(tmp_path: Path) -> None:
    """--speed paces the viewer only; alone it is an error, not silently ignored."""
    r = _cli(["run", str(SCENARIO), *SETS, "--speed", "2", "--quiet", "--out",
              str(tmp_path / "r")], dict(os.environ))  # fmt: skip
    assert r.returncode == 2 and "add --viewer" in r.stderr


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs xvfb-run (apt install xvfb)")
def test_viewer_run_is_paced_and_unchanged(tmp_path: Path) -> None:
    """Under Xvfb: the viewer opens, the 1 s run takes >= 0.5 s at --speed 2, and its time
    series and summary numbers equal those of the same run without the viewer."""
    env = dict(os.environ)
    plain = _cli(["run", str(SCENARIO), *SETS, "--quiet", "--out", str(tmp_path / "plain")], env)
    assert plain.returncode == 0, plain.stderr
    xvfb = ["xvfb-run", "-a", "-s", "-screen 0 1280x720x24"]
    live = _cli(["run", str(SCENARIO), *SETS, "--viewer", "--speed", "2", "--quiet", "--out",
                 str(tmp_path / "live")], env, xvfb)  # fmt: skip
    assert live.returncode == 0, live.stderr
    a = json.loads((tmp_path / "plain" / "summary.json").read_text())
    b = json.loads((tmp_path / "live" / "summary.json").read_text())
    assert b["wall_time_s"] >= 0.45  # 1 s simulated at twice real time
    assert a["wall_time_s"] < b["wall_time_s"]
    for key in ("wall_time_s", "real_time_factor"):
        a.pop(key), b.pop(key)
    assert a == b
    ta = np.loadtxt(tmp_path / "plain" / "timeseries.csv", delimiter=",", skiprows=1)
    tb = np.loadtxt(tmp_path / "live" / "timeseries.csv", delimiter=",", skiprows=1)
    assert np.array_equal(ta, tb)


def test_on_tick_sees_every_tick_and_changes_nothing() -> None:
    """simulate(on_tick=f) calls f once per tick with the loop and its record, same numbers."""
    from tensegrity_sim.config.scenario import load_scenario
    from tensegrity_sim.runs.loop import simulate

    scenario = load_scenario(SCENARIO, {"sim.duration": 0.2, "path.speed": 0.02})
    seen: list[float] = []

    def observer(loop, rec) -> None:
        seen.append(rec.obs.reading.t)
        assert loop.plant.time > rec.obs.reading.t  # called after the tick advanced

    a = simulate(scenario, progress=False)
    b = simulate(scenario, progress=False, on_tick=observer)
    assert np.array_equal(a.data, b.data) and np.array_equal(a.states, b.states)
    assert seen == list(a.data[:, 0])
