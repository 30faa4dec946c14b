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

import math
from typing import NamedTuple

import numpy as np

from controllers.errors import ConfigError
from controllers.laws import stack_ik
from controllers.model import kinematics, stack_statics
from controllers.model.params import Params
from controllers.model.stack import Robot, Stack
from tensegrity_sim.config.path import RcmPath, pose_from_rcm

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
    reach; the message names the waypoint (or segment), the pose and the violated limits."""
    names = [w.name or f"W{i}" for i, w in enumerate(path.waypoints)]
    hint: list[np.ndarray | None] = [None]  # a stack's last reached q: the next one's start
    for i, w in enumerate(path.waypoints):
        _check_point(path, params, w.R0, w.phi, f"path waypoint {names[i]!r}", where, hint)
    for (i, a), b in zip(enumerate(path.waypoints), path.waypoints[1:], strict=False):
        length = abs(b.R0 - a.R0) + a.R0 * abs(b.phi - a.phi)
        for f in np.linspace(0, 1, max(2, math.ceil(length / step) + 1))[1:-1]:
            R0, phi = a.R0 + f * (b.R0 - a.R0), a.phi + f * (b.phi - a.phi)
            label = f"path segment {names[i]!r} -> {names[i + 1]!r}"
            _check_point(path, params, R0, phi, label, where, hint)


def _check_point(path, params, R0, phi, label, where, hint) -> None:
    x = pose_from_rcm(R0, phi, path.rcm, path.convention)
    if isinstance(params, Stack):
        ok, q = stack_ik.reach(x, params, hint[0])
        hint[0] = q if ok else hint[0]
        if ok:
            return
        why = ("; ".join(stack_statics.admissibility(q, params)) if q is not None
               else "no closed configuration (the pose is beyond the crosses' reach)")  # fmt: skip
        _refuse(path, R0, phi, label, where, why)
    r = reach(x, params)
    if r.ok:
        return
    if np.all(np.isfinite(r.q_closest)):
        why = "; ".join(kinematics.admissibility(r.q_closest, params))
    else:
        why = "no closed configuration (the pose is beyond the crosses' reach)"
    _refuse(path, R0, phi, label, where, why)


def _refuse(path, R0, phi, label, where, why) -> None:
    raise ConfigError(
        f"{where}: {label} at R0 = {R0 * 1e3:.2f} mm, phi = {math.degrees(phi):.2f} deg "
        f"(convention {path.convention!r}) is outside the reachable workspace: the closest "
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
