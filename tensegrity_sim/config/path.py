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
import itertools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from controllers.errors import ConfigError
from controllers.model import checks
from tensegrity_sim.config.reference import Excitation

__all__ = [
    "CONVENTIONS",
    "RcmPath",
    "Reference",
    "Waypoint",
    "pose_from_rcm",
    "rcm_from_pose",
    "segment_durations",
    "tool_axis",
]

CONVENTIONS = ("paper", "normal")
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


def segment_durations(waypoints: tuple[Waypoint, ...], speed: float) -> list[float]:
    """Time to travel each segment at ``speed`` [s]: an arc's length R0 |dphi|, a radial
    segment's |dR0| (a segment that changes both is refused by ``RcmPath``)."""
    out = []
    for a, b in itertools.pairwise(waypoints):
        radial = math.isclose(a.phi, b.phi)
        out.append((abs(b.R0 - a.R0) if radial else a.R0 * abs(b.phi - a.phi)) / speed)
    return out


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
        blend: Corner blend of the reference the controllers track, ``target`` [s] (0: the
            path itself; taken from ``excitation.blend`` when that is given).
    """

    waypoints: tuple[Waypoint, ...]
    speed: float
    rcm: tuple[float, float] = (0.0, 0.5)
    convention: str = "paper"
    start_time: float = 0.0
    excitation: Excitation | None = None
    blend: float = 0.0

    def __post_init__(self) -> None:
        _sign(self.convention)
        if self.excitation is not None:
            if self.excitation.blend:
                object.__setattr__(self, "blend", self.excitation.blend)
            if self.excitation.kind == "path":
                object.__setattr__(self, "excitation", None)
        checks.nonnegative(self.blend, "reference.blend", unit="s")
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
        durations = segment_durations(self.waypoints, self.speed)
        if self.blend > min(durations):  # it would cut a segment away
            raise checks.fail("reference.blend", self.blend,
                              f"0 <= blend <= {min(durations):.6g} s (the path's shortest "
                              f"segment at path.speed = {self.speed:g} m/s)")  # fmt: skip
        for d in durations:
            times.append(times[-1] + d)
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
        # the integrals of R0*, phi* from the start to each waypoint (the blend's moving average)
        acc, cum = (0.0, 0.0), [(0.0, 0.0)]
        for _, dt, r0, dr, p0, dp, _, _ in segs:
            acc = (acc[0] + dt * (r0 + 0.5 * dr), acc[1] + dt * (p0 + 0.5 * dp))
            cum.append(acc)
        object.__setattr__(self, "_integrals", tuple(cum))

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
        return self._pose(R0, phi, dR, dphi)

    def _integral(self, t: float) -> tuple[float, float]:
        """(integral of R0* [m s], of phi* [rad s]) from the start time to t [s] (negative
        before it, where the path is held at the first waypoint; held at the last after it)."""
        ts, cum, w = self._times, self._integrals, self.waypoints  # type: ignore[attr-defined]
        if t <= ts[0]:
            return (t - ts[0]) * w[0].R0, (t - ts[0]) * w[0].phi
        if t >= ts[-1]:
            return cum[-1][0] + (t - ts[-1]) * w[-1].R0, cum[-1][1] + (t - ts[-1]) * w[-1].phi
        i = _bisect_right(ts, t) - 1
        t0, dt, r0, dr, p0, dp, _, _ = self._segments[i]  # type: ignore[attr-defined]
        u = t - t0
        f = 0.5 * u / dt  # the trapezoid from the segment's start to t
        return cum[i][0] + u * (r0 + f * dr), cum[i][1] + u * (p0 + f * dp)

    def target(self, t: float) -> Reference:
        """The reference the controllers track at t [s]: the path with its corners blended.

        The centred moving average over w = ``blend`` of the path's polar reference, exact on
        its piecewise-linear R0*(t), phi*(t) (``_integral``), and its rate:

            R0_w(t) = (1/w) int_{t - w/2}^{t + w/2} R0*(s) ds,
            dR0_w/dt = (R0*(t + w/2) - R0*(t - w/2)) / w,

        phi_w likewise, then mapped to x*, xdot* as ``reference`` does. It equals the path
        wherever no corner is within w/2 of t; at a corner it cuts inside by at most
        |dv| w / 8, dv the corner's change of (dR0/dt, dphi/dt). With ``blend = 0``: the path.
        """
        w = self.blend
        if w == 0.0:
            return self.reference(t)
        a, b = t - 0.5 * w, t + 0.5 * w
        (ra, pa), (rb, pb) = self._integral(a), self._integral(b)
        Ra, Pa = self.polar(a)[:2]
        Rb, Pb = self.polar(b)[:2]
        return self._pose((rb - ra) / w, (pb - pa) / w, (Rb - Ra) / w, (Pb - Pa) / w)

    def _pose(self, R0: float, phi: float, dR: float, dphi: float) -> Reference:
        """(R0 [m], phi [rad], their rates) -> the Reference x*, xdot* of the convention."""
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
