"""The scenario's ``[reference]`` section: the path itself (optionally corner-blended for the
controllers) or a test reference, a step or a chirp about the first waypoint
(``tensegrity_sim.config.path.RcmPath`` uses it)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from controllers.laws.settings import Setting, setting
from controllers.model import checks
from tensegrity_sim.config.section import Section

__all__ = ["EXCITATIONS", "Excitation"]

EXCITATIONS = ("step", "chirp")


@dataclass(frozen=True)
class Excitation(Section):
    """The scenario's ``[reference]``: the path (``kind = "path"``, the default) or a test
    reference about the first waypoint instead of it, a step or a chirp.

    The offset (dR0, dphi) = (R0_amplitude, phi_amplitude) * w(tau), tau = t - start [s]
    (from the path's start time): a step, w = 1 for tau >= 0; a chirp,
    w = sin(2 pi (f0 tau + (f1 - f0) tau^2 / (2 duration))), a sine whose frequency sweeps
    linearly from f0 to f1 over ``duration``, 0 outside [0, duration]. With ``kind = "path"``
    only ``blend`` may be given besides, and the section is written back only for a step, a
    chirp or a blend.

    ``blend`` > 0 (a path only) gives the controllers the path with its corners blended: the
    centred moving average of R0*(t) and phi*(t) over ``blend`` seconds (``RcmPath.target``),
    which looks blend / 2 ahead on the known path. A corner's velocity step becomes a ramp of
    that length, so the laws no longer step the actuators' rates there (a step of the rates is
    a transient of the cables' pulls: docs/tension-study.md). The run's errors are still
    measured against the path itself, so what the blend cuts off a corner counts in them.

    Attributes:
        kind: ``"path"``, ``"step"`` or ``"chirp"``.
        R0_amplitude: Amplitude on R0 [m].
        phi_amplitude: Amplitude on phi [rad].
        start: Delay of the step / the chirp's start after the path's start time [s].
        duration: Length of the reference after ``start`` [s].
        f0: Chirp start frequency [Hz].
        f1: Chirp end frequency [Hz].
        blend: Corner blend of the reference the controllers track [s] (0: the path itself).
    """

    section: ClassVar[str] = "reference"
    omit_default: ClassVar[bool] = True

    kind: str = setting("path", Setting.choice(("path", *EXCITATIONS), doc="the reference"))
    R0_amplitude: float = setting(
        0.0, Setting.number(lo=-0.05, hi=0.05, unit="m", doc="amplitude on R0")
    )
    phi_amplitude: float = setting(
        0.0, Setting.number(lo=-0.5, hi=0.5, unit="rad", doc="amplitude on phi")
    )
    start: float = setting(
        0.5, Setting.number(lo=0.0, hi=600.0, unit="s", doc="delay after the path's start")
    )
    duration: float = setting(
        3.0, Setting.number(lo=0.0, hi=600.0, lo_open=True, unit="s", doc="its length")
    )
    f0: float = setting(
        0.1, Setting.number(lo=0.0, hi=50.0, lo_open=True, unit="Hz", doc="chirp's start")
    )
    f1: float = setting(
        5.0, Setting.number(lo=0.0, hi=50.0, lo_open=True, unit="Hz", doc="chirp's end")
    )
    blend: float = setting(
        0.0,
        Setting.number(lo=0.0, hi=10.0, unit="s", doc="corner blend of the tracked path"),
        omit_default=True,
    )

    @classmethod
    def keys(cls, mapping: Mapping[str, Any] | None = None) -> tuple[str, ...]:
        """``kind`` and ``blend`` for the path; every key for a step or a chirp."""
        if (mapping or {}).get("kind", "path") == "path":
            return ("kind", "blend")
        return super().keys()

    def check(self, sections: Mapping[str, Section], where: str) -> None:
        """A step or a chirp moves R0 or phi and is not blended (``RcmPath`` checks a blend
        against the path's segments)."""
        if self.kind != "path" and not (self.R0_amplitude or self.phi_amplitude):
            raise checks.fail("reference.R0_amplitude", 0.0,
                              "an amplitude != 0 on R0 or phi (phi_amplitude)", where)  # fmt: skip
        if self.blend and self.kind != "path":
            raise checks.fail("reference.blend", self.blend,
                              f"0 with kind = {self.kind!r} (a blend smooths a waypoint path's "
                              "corners: kind = 'path')", where)  # fmt: skip

    def offset(self, tau: float) -> tuple[float, float, float, float]:
        """(dR0 [m], dphi [rad], their rates [m/s], [rad/s]) at tau [s] after the start."""
        if tau < 0.0:
            return 0.0, 0.0, 0.0, 0.0
        if self.kind == "step":
            return self.R0_amplitude, self.phi_amplitude, 0.0, 0.0
        if tau > self.duration:
            return 0.0, 0.0, 0.0, 0.0
        k = (self.f1 - self.f0) / self.duration
        arg = 2.0 * math.pi * (self.f0 * tau + 0.5 * k * tau * tau)
        w, dw = math.sin(arg), math.cos(arg) * 2.0 * math.pi * (self.f0 + k * tau)
        return (self.R0_amplitude * w, self.phi_amplitude * w,
                self.R0_amplitude * dw, self.phi_amplitude * dw)  # fmt: skip

    def extremes(self) -> tuple[tuple[float, float], ...]:
        """The offsets (dR0, dphi) the reference reaches at its extremes [m, rad]."""
        a, b = self.R0_amplitude, self.phi_amplitude
        return ((a, b),) if self.kind == "step" else ((a, b), (-a, -b))
