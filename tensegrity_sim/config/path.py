"""The RCM path: waypoints (R0, phi) about the remote centre of motion -> x*(t), xdot*(t).

Consecutive waypoints are joined by an arc (same R0, phi changes) or a radial segment (same
phi, R0 changes), travelled at a constant speed along the path. Two conventions place the
end-effector point O_m for a tool at distance R0 from the RCM:

* ``normal``: the tool lies along the platform normal n = (-sin phi, cos phi),
  O_m = O_RCM - R0 n (physically consistent with Eq. 7);
* ``paper``: O_m = O_RCM - R0 (sin phi, cos phi), the convention under which the paper's
  statements hold (see docs/paper-notes.md).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, NamedTuple

import numpy as np

from controllers.errors import ConfigError
from controllers.laws.settings import Setting, setting
from controllers.model import checks
from tensegrity_sim.config.section import Section

__all__ = [
    "CONVENTIONS",
    "EXCITATIONS",
    "Excitation",
    "RcmPath",
    "Reference",
    "Waypoint",
    "pose_from_rcm",
    "rcm_from_pose",
    "tool_axis",
]

CONVENTIONS = ("paper", "normal")
EXCITATIONS = ("step", "chirp")
_SIGN = {"paper": -1.0, "normal": 1.0}  # x-offset of O_m from the RCM is sign * R0 sin(phi)
_bisect_right, _sin, _cos = bisect.bisect_right, math.sin, math.cos
_new = tuple.__new__  # Reference without the NamedTuple's Python-level __new__ (every tick)


@dataclass(frozen=True)
class Waypoint:
    """A point of the path about the RCM.

    Attributes:
        R0: Distance from the RCM to O_m along the tool [m].
        phi: Platform orientation [rad].
        name: Label used in messages and plots.
    """

    R0: float
    phi: float
    name: str = ""


class Reference(NamedTuple):
    """The reference at one time (floats; units in brackets).

    Attributes:
        x: Pose x* = [x, y, phi] ([m], [m], [rad]).
        xdot: Its time derivative ([m/s], [m/s], [rad/s]).
        R0: Reference tool distance [m].
        phi: Reference orientation [rad] (= x[2]).
    """

    x: tuple[float, float, float]
    xdot: tuple[float, float, float]
    R0: float
    phi: float


def pose_from_rcm(R0, phi, rcm, convention: str) -> np.ndarray:
    """Pose [x, y, phi] of O_m for a tool at distance R0 from the RCM (either convention).

    Args:
        R0: Tool distance [m], scalar or shape (n,).
        phi: Orientation [rad], same shape.
        rcm: O_RCM [m], shape (2,).
        convention: ``"paper"`` or ``"normal"``.
    """
    sgn = _sign(convention)
    R0, phi = np.asarray(R0, dtype=float), np.asarray(phi, dtype=float)
    return np.stack(
        [rcm[0] + sgn * R0 * np.sin(phi), rcm[1] - R0 * np.cos(phi), phi + 0 * R0], axis=-1
    )


def tool_axis(phi, convention: str) -> np.ndarray:
    """Unit vector of the tool from O_m towards the RCM, shape (..., 2)."""
    sgn = _sign(convention)
    phi = np.asarray(phi, dtype=float)
    return np.stack([-sgn * np.sin(phi), np.cos(phi)], axis=-1)


def rcm_from_pose(x: np.ndarray, rcm) -> tuple[np.ndarray, np.ndarray]:
    """Distance |O_RCM - O_m| [m] and the direction of O_m -> O_RCM, shape (..., 2)."""
    x = np.asarray(x, dtype=float)
    d = np.asarray(rcm, dtype=float) - x[..., :2]
    r = np.linalg.norm(d, axis=-1)
    return r, d / r[..., None]


def _sign(convention: str) -> float:
    try:
        return _SIGN[convention]
    except KeyError:
        raise ConfigError(
            f"rcm.convention = {convention!r}: allowed {', '.join(CONVENTIONS)}"
        ) from None


@dataclass(frozen=True)
class Excitation(Section):
    """The scenario's ``[reference]``: the path (``kind = "path"``, the default) or a test
    reference about the first waypoint instead of it, a step or a chirp.

    The offset (dR0, dphi) = (R0_amplitude, phi_amplitude) * w(tau), tau = t - start [s]
    (from the path's start time): a step, w = 1 for tau >= 0; a chirp,
    w = sin(2 pi (f0 tau + (f1 - f0) tau^2 / (2 duration))), a sine whose frequency sweeps
    linearly from f0 to f1 over ``duration``, 0 outside [0, duration]. With ``kind = "path"``
    no other key is allowed, and the section is written back only for a step or a chirp.

    Attributes:
        kind: ``"path"``, ``"step"`` or ``"chirp"``.
        R0_amplitude: Amplitude on R0 [m].
        phi_amplitude: Amplitude on phi [rad].
        start: Delay of the step / the chirp's start after the path's start time [s].
        duration: Length of the reference after ``start`` [s].
        f0: Chirp start frequency [Hz].
        f1: Chirp end frequency [Hz].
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

    @classmethod
    def keys(cls, mapping: Mapping[str, Any] | None = None) -> tuple[str, ...]:
        """``kind`` alone for the path; every key for a step or a chirp."""
        return ("kind",) if (mapping or {}).get("kind", "path") == "path" else super().keys()

    def check(self, sections: Mapping[str, Section], where: str) -> None:
        """A step or a chirp moves R0 or phi."""
        if self.kind != "path" and not (self.R0_amplitude or self.phi_amplitude):
            raise checks.fail("reference.R0_amplitude", 0.0,
                              "an amplitude != 0 on R0 or phi (phi_amplitude)", where)  # fmt: skip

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


@dataclass(frozen=True)
class RcmPath:
    """A path of waypoints about the RCM, travelled at constant speed.

    Attributes:
        waypoints: At least two waypoints.
        speed: Speed of O_m along the path [m/s].
        rcm: O_RCM in the base frame [m].
        convention: ``"paper"`` or ``"normal"``.
        start_time: Time the reference starts moving; before it, x* = first waypoint [s].
        excitation: A step or chirp about the first waypoint replacing the path, or None
            (``kind = "path"`` is None too).
    """

    waypoints: tuple[Waypoint, ...]
    speed: float
    rcm: tuple[float, float] = (0.0, 0.5)
    convention: str = "paper"
    start_time: float = 0.0
    excitation: Excitation | None = None

    def __post_init__(self) -> None:
        _sign(self.convention)
        if self.excitation is not None and self.excitation.kind == "path":
            object.__setattr__(self, "excitation", None)
        if len(self.waypoints) < 2:
            raise ConfigError("path.waypoint: at least two waypoints are needed")
        checks.positive(self.speed, "path.speed", unit="m/s")
        for w in self.waypoints:
            checks.positive(w.R0, f"path waypoint {w.name!r}: R0", unit="m")
            checks.real(w.phi, f"path waypoint {w.name!r}: phi", unit="rad")
        times = [self.start_time]
        for a, b in zip(self.waypoints, self.waypoints[1:], strict=False):
            same_r, same_phi = math.isclose(a.R0, b.R0), math.isclose(a.phi, b.phi)
            if same_r and same_phi:
                raise ConfigError(f"path: waypoints {a.name!r} and {b.name!r} coincide")
            if not (same_r or same_phi):
                raise ConfigError(
                    f"path: waypoints {a.name!r} -> {b.name!r} change both R0 and phi; a "
                    "segment is an arc (same R0) or radial (same phi): insert a waypoint"
                )
            length = abs(b.R0 - a.R0) if same_phi else a.R0 * abs(b.phi - a.phi)
            times.append(times[-1] + length / self.speed)
        object.__setattr__(self, "_times", tuple(times))
        # per segment, the quantities polar() recomputes each call (same values, so the
        # reference is bit for bit polar()'s): start time, duration, start (R0, phi), their
        # changes and rates
        segs = []
        for i, (a, b) in enumerate(zip(self.waypoints, self.waypoints[1:], strict=False)):
            dt = times[i + 1] - times[i]
            rate = 1.0 / dt
            dr, dp = b.R0 - a.R0, b.phi - a.phi
            segs.append((times[i], dt, a.R0, dr, a.phi, dp, dr * rate, dp * rate))
        object.__setattr__(self, "_segments", tuple(segs))
        object.__setattr__(self, "_sgn", _SIGN[self.convention])

    @property
    def segment_times(self) -> tuple[float, ...]:
        """Times at which each waypoint is reached [s], shape (n_waypoints,)."""
        return self._times  # type: ignore[attr-defined]

    @property
    def length(self) -> float:
        """Path length [m]."""
        return (self.segment_times[-1] - self.start_time) * self.speed

    @property
    def end_time(self) -> float:
        """Time the last waypoint is reached [s] (an excitation: start + its duration)."""
        ex = self.excitation
        if ex is not None:
            return self.start_time + ex.start + ex.duration
        return self.segment_times[-1]

    def polar(self, t: float) -> tuple[float, float, float, float]:
        """(R0, phi, dR0/dt, dphi/dt) at time t [s] (held at the ends)."""
        ts = self.segment_times
        w = self.waypoints
        ex = self.excitation
        if ex is not None:
            dr, dp, vr, vp = ex.offset(t - self.start_time - ex.start)
            return w[0].R0 + dr, w[0].phi + dp, vr, vp
        if t <= ts[0]:
            return w[0].R0, w[0].phi, 0.0, 0.0
        if t >= ts[-1]:
            return w[-1].R0, w[-1].phi, 0.0, 0.0
        i = bisect.bisect_right(ts, t) - 1
        a, b = w[i], w[i + 1]
        f = (t - ts[i]) / (ts[i + 1] - ts[i])
        rate = 1.0 / (ts[i + 1] - ts[i])
        return (
            a.R0 + f * (b.R0 - a.R0),
            a.phi + f * (b.phi - a.phi),
            (b.R0 - a.R0) * rate,
            (b.phi - a.phi) * rate,
        )

    def reference(self, t: float) -> Reference:
        """x*(t) and xdot*(t) for the convention (pure floats: called every control tick).

        Between waypoints, ``polar`` written out on the per-segment constants (same values,
        same formulas); at the ends and with an excitation, ``polar`` itself.
        """
        ts = self._times  # type: ignore[attr-defined]
        if self.excitation is not None or t <= ts[0] or t >= ts[-1]:
            R0, phi, dR, dphi = self.polar(t)
        else:
            t0, dt, r0, dr, p0, dp, dR, dphi = self._segments[_bisect_right(ts, t) - 1]  # type: ignore[attr-defined]
            f = (t - t0) / dt
            R0 = r0 + f * dr
            phi = p0 + f * dp
        sgn = self._sgn  # type: ignore[attr-defined]
        s, c = _sin(phi), _cos(phi)
        rcm = self.rcm
        x = (rcm[0] + sgn * R0 * s, rcm[1] - R0 * c, phi)
        xdot = (sgn * (dR * s + R0 * c * dphi), -dR * c + R0 * s * dphi, dphi)
        return _new(Reference, (x, xdot, R0, phi))

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Reference (R0, phi) at many times [s] -> arrays ([m], [rad]), shape (n,) each."""
        rp = np.array([self.polar(float(ti))[:2] for ti in np.asarray(t, dtype=float)])
        return rp[:, 0], rp[:, 1]

    def points(self, step: float = 1e-3) -> np.ndarray:
        """(R0, phi) every ``step`` metres of path, waypoints included, shape (n, 2)."""
        out = []
        for a, b in zip(self.waypoints, self.waypoints[1:], strict=False):
            length = abs(b.R0 - a.R0) + a.R0 * abs(b.phi - a.phi)
            n = max(1, math.ceil(length / step))
            f = np.linspace(0.0, 1.0, n + 1)[:-1]
            out.append(np.stack([a.R0 + f * (b.R0 - a.R0), a.phi + f * (b.phi - a.phi)], -1))
        out.append(np.array([[self.waypoints[-1].R0, self.waypoints[-1].phi]]))
        return np.concatenate(out)
