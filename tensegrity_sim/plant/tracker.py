"""A simulated pose tracker: the true pose, seeded Gaussian noise, and a latency (delay line).

``feedback.kind = "pose"`` feeds the controller what a tracker would measure: at tick i it
delivers the pose measured ``delay`` ticks earlier (the latency, a multiple of the control
period), with noise added when it was measured. Before the first ``delay`` ticks have passed it
delivers the first measurement (the plant starts at rest). Noise is drawn once per tick, as the
loop always did (so runs without latency keep their numbers).
"""

from __future__ import annotations

from collections import deque

import numpy as np

__all__ = ["Tracker"]


class Tracker:
    """Noisy, delayed pose measurements.

    Args:
        delay: Latency in control ticks (>= 0).
        noise_position: Std of the noise on x and y [m].
        noise_angle: Std of the noise on phi [rad].
        rng: The run's seeded generator (drawn from only when noise is on).
    """

    __slots__ = ("_buf", "_delay", "_rng", "_sa", "_sp")

    def __init__(self, delay: int, noise_position: float, noise_angle: float,
                 rng: np.random.Generator) -> None:  # fmt: skip
        if int(delay) != delay or delay < 0:
            raise ValueError(f"delay = {delay!r}: expected an integer >= 0 (ticks)")
        self._delay = int(delay)
        self._sp, self._sa = noise_position, noise_angle
        self._rng = rng
        self._buf: deque[tuple[float, float, float]] = deque()

    @property
    def delay(self) -> int:
        """Latency [ticks]."""
        return self._delay

    def measure(self, pose: tuple[float, float, float]) -> tuple[float, float, float]:
        """Record the true pose of this tick ([m], [m], [rad]); return the delivered one."""
        if self._sp or self._sa:
            e = self._rng.normal(size=3)
            pose = (pose[0] + self._sp * e[0], pose[1] + self._sp * e[1],
                    pose[2] + self._sa * e[2])  # fmt: skip
        buf = self._buf
        buf.append(pose)
        if len(buf) > self._delay + 1:
            buf.popleft()
        return buf[0]
