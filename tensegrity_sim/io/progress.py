"""A dependency-free progress bar on stderr (quiet when stderr is not a terminal, unless forced)."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress"]


class Progress:
    """Progress bar: ``with Progress(total, "label") as bar: bar.update(done, "extra")``.

    Args:
        total: Amount of work (any unit).
        label: Text before the bar.
        enabled: Show it; by default only when stderr is a terminal, or always when stderr is
            redirected but ``force`` is set.
        min_interval: Seconds between redraws [s].
    """

    def __init__(
        self,
        total: float,
        label: str = "",
        *,
        enabled: bool | None = None,
        min_interval: float = 0.2,
    ) -> None:
        self.total = max(float(total), 1e-12)
        self.label = label
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self._tty = sys.stderr.isatty()
        # A log file gets a line every few seconds, not a redraw every 0.2 s.
        self.min_interval = min_interval if self._tty else max(min_interval, 5.0)
        self._last = 0.0
        self._start = time.perf_counter()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        if self.enabled:
            sys.stderr.write("\n" if self._tty else "")
            sys.stderr.flush()

    def update(self, done: float, extra: str = "", *, force: bool = False) -> None:
        """Redraw with ``done`` units finished and an extra text (rate-limited)."""
        if not self.enabled:
            return
        now = time.perf_counter()
        if not force and now - self._last < self.min_interval and done < self.total:
            return
        self._last = now
        frac = min(max(done / self.total, 0.0), 1.0)
        width = 28
        bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
        line = f"{self.label} [{bar}] {100 * frac:5.1f}% {extra}"
        if self._tty:
            sys.stderr.write("\r" + line[:150])
        else:
            sys.stderr.write(line + "\n")
        sys.stderr.flush()

    @property
    def elapsed(self) -> float:
        """Wall time since creation [s]."""
        return time.perf_counter() - self._start
