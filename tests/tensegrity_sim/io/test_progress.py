"""Progress bars (tqdm): quiet when asked or when stderr is not a terminal, lines in a log."""

from __future__ import annotations

import pytest

from tensegrity_sim.io.progress import SIM_TIME, Progress


def _run(bar: Progress, steps: int, total: float) -> None:
    with bar:
        for k in range(steps + 1):
            bar.update(total * k / steps)


@pytest.mark.parametrize("enabled", [False, None])  # --quiet, and the default off a terminal
def test_quiet_and_redirected_stderr_show_nothing(capsys, enabled) -> None:
    _run(Progress(2.0, "run x", unit=SIM_TIME, enabled=enabled), 50, 2.0)
    assert capsys.readouterr().err == ""


def test_a_forced_bar_on_a_redirected_stderr_writes_whole_lines(capsys) -> None:
    """No carriage returns in a log: the first state and the last, each a line of its own,
    with the simulated time and the real-time factor."""
    _run(Progress(2.0, "run x", unit=SIM_TIME, enabled=True), 50, 2.0)
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert "\r" not in err and err.endswith("\n")
    assert lines[0].startswith("run x [") and "0.0% t =    0.00 s  real-time x" in lines[0]
    assert "100.0% t =    2.00 s  real-time x" in lines[-1]
    assert len(lines) == 2  # within the 5 s between log lines: the start and the end only


def test_the_rate_text_of_each_unit() -> None:
    frames = Progress(10, "render", unit="frame", enabled=False)
    frames.update(3, "extra")
    assert frames.text(2.0) == "frame 3/10    1.5 frames/s  extra"
    run = Progress(150.0, "run", unit=SIM_TIME, enabled=False)
    run.update(12.5)
    assert run.text(0.5) == "t =   12.50 s  real-time x  25.0"
    plain = Progress(4, "validate", enabled=False)
    plain.update(1, "max pos err 0.1 mm")
    assert plain.text(1.0) == "max pos err 0.1 mm"
