"""Reachability of single poses: which poses admit an admissible configuration.

Uses the closed-form self-motion manifold ``kinematics.inverse``: every configuration reaching
a pose x is q(x, a) for a cable-cross spring length a in [l0c, l0c + delta_ec], so a pose is
reachable iff some a on a fine grid gives an admissible q (joint limits, spring ranges, taut
cables). A stack of crosses (``Stack``) has no such closed form: its points are reached
numerically (``controllers.laws.stack_ik.reach``), each from the previous one along the path.
``check_path_reachable`` is scenario validation's check of a path; ``joint_margin`` is the
distance to the actuator limits used by the plan and the workspace map. Numpy only: this
module imports neither the scenario nor the plan.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import numpy as np

from controllers.errors import ConfigError
from controllers.laws import stack_ik
from controllers.model import kinematics, stack_statics
from controllers.model.params import Params
from controllers.model.stack import Robot, Stack
from tensegrity_sim.config.path import RcmPath, Waypoint, pose_from_rcm

__all__ = ["Reach", "a_grid", "check_path_reachable", "joint_margin", "reach", "violation"]


class Reach(NamedTuple):
    """Reachability of one pose.

    Attributes:
        ok: Some admissible configuration reaches the pose.
        a_range: (min, max) admissible cable-cross spring length a [m] (NaN if none): the
            self-motion range left at this pose.
        q_closest: The admissible q (ok) or the least-violating one (not ok) [m], shape (4,).
    """

    ok: bool
    a_range: tuple[float, float]
    q_closest: np.ndarray


def violation(q: np.ndarray, params: Params) -> np.ndarray:
    """Total distance [m] by which q exceeds its joint limits and spring ranges (0: admissible).

    Args:
        q: Configurations [m], shape (n, 4); NaN rows (no closed cross) give inf.
    """
    q = np.atleast_2d(q)
    lo, hi = np.asarray(params.q_min), np.asarray(params.q_max)
    v = np.sum(np.maximum(lo - q, 0) + np.maximum(q - hi, 0), axis=-1)
    with np.errstate(invalid="ignore"):
        ell = kinematics.spring_lengths(q, params)
    r = kinematics.spring_ranges(params)
    v = v + np.sum(np.maximum(r[:, 0] - ell, 0) + np.maximum(ell - r[:, 1], 0), axis=-1)
    return np.where(np.isfinite(v), v, np.inf)


def a_grid(params: Params, n: int) -> np.ndarray:
    """n values of the cable-cross spring length a, evenly over ``[l0c, l0c + delta_ec]`` [m]."""
    return np.linspace(params.l0c, params.l0c + params.delta_ec, n)


def reach(x: np.ndarray, params: Params, n_a: int = 801) -> Reach:
    """Whether pose x is reachable, with the self-motion range and a witness configuration.

    Args:
        x: Pose [x, y, phi] ([m], [m], [rad]), shape (3,).
        params: Robot parameters.
        n_a: Grid points over a in [l0c, l0c + delta_ec] (801: 0.125 mm steps for Table 1).
    """
    a = a_grid(params, n_a)
    q = kinematics.inverse(x, a, params)
    ok = kinematics.is_admissible(np.nan_to_num(q, nan=-1.0), params)
    if ok.any():
        mid = np.flatnonzero(ok)
        return Reach(True, (float(a[mid[0]]), float(a[mid[-1]])), q[mid[len(mid) // 2]])
    v = violation(q, params)
    i = int(np.argmin(v))
    return Reach(False, (math.nan, math.nan), q[i])


def check_path_reachable(path: RcmPath, params: Robot, where: str, step: float = 2e-3) -> None:
    """Raise ConfigError if any waypoint, or any point every ``step`` [m] of the path, is out of
    reach; the message names the waypoint (or segment), the pose and the violated limits.

    The answer depends on the waypoints, the RCM, the convention, the parameters and the step
    only, and is kept per process for the paper's robot (a sweep's points share their path:
    the check costs 0.2 s); a stack's is searched each time (its numerical reach walks the path).
    """
    args = (tuple(path.waypoints), tuple(path.rcm), path.convention, params, step)
    find = _path_problem if isinstance(params, Params) else _path_problem.__wrapped__
    problem = find(*args)
    if problem is not None:
        raise ConfigError(f"{where}: {problem}")


@functools.lru_cache(maxsize=64)
def _path_problem(waypoints: tuple[Waypoint, ...], rcm: tuple[float, float], convention: str,
                  params: Robot, step: float) -> str | None:  # fmt: skip
    """The first point of the path out of reach, as the message says it, or None."""
    names = [w.name or f"W{i}" for i, w in enumerate(waypoints)]
    points = [(w.R0, w.phi, f"path waypoint {names[i]!r}") for i, w in enumerate(waypoints)]
    for (i, a), b in zip(enumerate(waypoints), waypoints[1:], strict=False):
        length = abs(b.R0 - a.R0) + a.R0 * abs(b.phi - a.phi)
        label = f"path segment {names[i]!r} -> {names[i + 1]!r}"
        points += [
            (a.R0 + f * (b.R0 - a.R0), a.phi + f * (b.phi - a.phi), label)
            for f in np.linspace(0, 1, max(2, math.ceil(length / step) + 1))[1:-1]
        ]
    hint: list[np.ndarray | None] = [None]  # a stack's last reached q: the next one's start
    for R0, phi, label in points:
        problem = _point_problem(rcm, convention, params, R0, phi, label, hint)
        if problem is not None:
            return problem
    return None


def _point_problem(rcm, convention, params, R0, phi, label, hint) -> str | None:
    x = pose_from_rcm(R0, phi, rcm, convention)
    if isinstance(params, Stack):
        ok, q = stack_ik.reach(x, params, hint[0])
        hint[0] = q if ok else hint[0]
        if ok:
            return None
        why = ("; ".join(stack_statics.admissibility(q, params)) if q is not None
               else "no closed configuration (the pose is beyond the crosses' reach)")  # fmt: skip
        return _problem(R0, phi, label, convention, why)
    r = reach(x, params)
    if r.ok:
        return None
    if np.all(np.isfinite(r.q_closest)):
        why = "; ".join(kinematics.admissibility(r.q_closest, params))
    else:
        why = "no closed configuration (the pose is beyond the crosses' reach)"
    return _problem(R0, phi, label, convention, why)


def _problem(R0, phi, label, convention, why) -> str:
    return (
        f"{label} at R0 = {R0 * 1e3:.2f} mm, phi = {math.degrees(phi):.2f} deg "
        f"(convention {convention!r}) is outside the reachable workspace: the closest "
        f"configuration violates: {why}"
    )


def joint_margin(q: np.ndarray, params: Params) -> np.ndarray:
    """Distance to the nearest actuator limit [m], negative outside the joint box.

    m(q) = min_i min(q_i - q_min,i, q_max,i - q_i); NaN entries (no closed cross) give -inf.

    Args:
        q: Configurations [m], shape (..., 4).
        params: Robot parameters (the strokes).

    Returns:
        Shape (...,) [m].
    """
    q = np.asarray(q, dtype=float)
    lo, hi = np.asarray(params.q_min), np.asarray(params.q_max)
    m = np.min(np.minimum(q - lo, hi - q), axis=-1)
    return np.where(np.isnan(m), -np.inf, m)
