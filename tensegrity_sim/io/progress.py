"""Progress bars on stderr (tqdm), with the one wording of what was done and how fast.

A bar is shown when stderr is a terminal; ``enabled=True`` shows it on a redirected stderr
too, where it writes a line every few seconds instead of redrawing one (a log reads in lines),
and ``enabled=False`` (``--quiet``) shows nothing. A run's bar counts simulated seconds and
shows the simulated time and the real-time factor; a video's counts frames and shows frames per
second (``Progress.text``).
"""

from __future__ import annotations

import sys
from typing import IO, Any

__all__ = ["SIM_TIME", "Progress"]

SIM_TIME = "s"
"""The unit of a run's bar: simulated seconds (its rate is the real-time factor)."""
_BAR_FORMAT = "{desc} [{bar:28}] {percentage:5.1f}% {text}"
_LOG_INTERVAL = 5.0  # [s] between the lines of a bar on a redirected stderr


class Progress:
    """Progress bar: ``with Progress(total, "label", unit="frame") as bar: bar.update(done)``.

    Args:
        total: Amount of work, in ``unit``.
        label: Text before the bar.
        unit: ``SIM_TIME`` (simulated seconds: "t = 12.34 s  real-time x  40.1"), a noun
            counted ("frame": "frame 12/300    5.2 frames/s"), or None (no such text).
        enabled: Show it; by default only when stderr is a terminal.
        min_interval: Seconds between redraws on a terminal [s].
    """

    def __init__(
        self,
        total: float,
        label: str = "",
        *,
        unit: str | None = None,
        enabled: bool | None = None,
        min_interval: float = 0.2,
    ) -> None:
        tty = sys.stderr.isatty()
        self.enabled = tty if enabled is None else bool(enabled)
        self.total = max(float(total), 1e-12)
        self.unit = unit
        self._done, self._extra = 0.0, ""
        self._bar: Any = None
        if self.enabled:  # tqdm is imported (and a bar made) only when one is shown
            self._bar = _bar(self, label, tty, min_interval)

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        if self._bar is not None:
            self._bar.close()  # draws the final state and ends the line

    def update(self, done: float, extra: str = "") -> None:
        """Set the work done and a text after the bar's; redrawn at most every interval (and
        at the end of the ``with`` block, whatever the interval).

        Args:
            done: Work done so far, in ``unit``.
            extra: Appended to the bar's text (e.g. "max pos err 0.00012 mm").
        """
        self._done, self._extra = float(done), extra
        bar = self._bar
        if bar is None:
            return
        bar.update(min(max(self._done, 0.0), self.total) - bar.n)

    def text(self, elapsed: float) -> str:
        """What was done and how fast, after ``elapsed`` seconds of wall time [s], and the
        caller's extra text: the one place this is worded."""
        done, unit, extra = self._done, self.unit, self._extra
        rate = done / elapsed if elapsed > 0 else 0.0
        if unit is None:
            return extra
        if unit == SIM_TIME:
            head = f"t = {done:7.2f} s  real-time x{rate:6.1f}"
        else:
            head = f"{unit} {round(done)}/{round(self.total)}  {rate:5.1f} {unit}s/s"
        return f"{head}  {extra}" if extra else head


def _bar(owner: Progress, label: str, tty: bool, min_interval: float) -> Any:
    """The tqdm bar of a Progress: its text from ``owner.text``; lines when not a terminal."""
    from tqdm import tqdm

    class Bar(tqdm):
        monitor_interval = 0  # no monitor thread: a bar is redrawn by its own updates

        @property
        def format_dict(self) -> dict[str, Any]:
            d = super().format_dict
            d["text"] = owner.text(d["elapsed"])
            return d

    return Bar(
        total=owner.total, desc=label, file=sys.stderr if tty else _Lines(sys.stderr),
        mininterval=min_interval if tty else max(min_interval, _LOG_INTERVAL), miniters=0,
        bar_format=_BAR_FORMAT, ascii="-#", leave=True,
    )  # fmt: skip


class _Lines:
    """A redirected stderr for tqdm: each redraw becomes a line of its own (trailing padding
    dropped, a line equal to the one before left out), tqdm's carriage returns dropped."""

    def __init__(self, stream: IO[str]) -> None:
        self._stream = stream
        self._last: str | None = None

    def write(self, s: str) -> None:
        line = s.replace("\r", "").rstrip()
        if line and line != self._last:
            self._stream.write(line + "\n")
            self._last = line

    def flush(self) -> None:
        self._stream.flush()
