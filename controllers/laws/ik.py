"""Inverse kinematics on the self-motion manifold: the best q for a given pose.

The manipulator has 4 actuators for a 3-DOF pose, so the configurations reaching one pose x*
form a 1-D curve, the self-motion manifold {q : forward(q) = x*}. ``self_motion_optimum``
finds the admissible point of that curve where a secondary objective h (``controllers.laws.costs``)
is smallest, e.g. the h_a-optimal initial configuration at the start of the path (the paper
does not state its initial configuration; docs/paper-notes.md, "Reproduction of Fig. 3").

Method, all in Python floats on the closed-form model:

1. Newton projection onto the manifold, q <- q - J^+(q) (forward(q) - x*), with a backtracking
   step, until max |forward(q) - x*| < tol ([m] and [rad]).
2. Descent along the manifold: with n the unit null vector of J(q), the projected gradient is
   s = n . grad h. A secant (Newton) step t = -s / (ds/dt) along n, re-projected by 1., with an
   Armijo backtracking line search that also keeps every accepted point admissible; if the
   step leaves the admissible set, the admissible boundary is located by bisection.
3. Stop when |s| <= gtol |grad h| (an interior minimum), or when no admissible descent step
   longer than xtol remains (a minimum on an active limit, i.e. a bound of the admissible set).

If the projection of a seed is not admissible, a phase-1 walk along the manifold first drives
the violation V (sum of the excesses over the joint box, the spring ranges and the cable-cross
closure, [m]) to zero by Newton steps on V. Seeds: ``q0`` if given, then the centre of the
joint box, then a 3^4 grid of the box ordered by distance to the centre; the first seed that
reaches an admissible point of the manifold is optimised. Poses whose admissible set is a tiny
arc (configurations with two or three actuators on their limits) are found this way too.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np

from controllers.errors import InadmissibleError
from controllers.laws import stack_ik
from controllers.laws.costs import Cost
from controllers.laws.units import pose_to_paper
from controllers.model import kinematics
from controllers.model.kinematics import _jacobian_terms, forward_terms
from controllers.model.linalg import null_terms, pinv_apply_terms
from controllers.model.params import Params
from controllers.model.stack import Stack

__all__ = ["project_to_pose", "self_motion_optimum"]

_ARMIJO = 1e-4  # sufficient-decrease constant of the line search
_BISECT = 60  # bisections to locate the admissible boundary along a step
_GRID = (0.2, 0.5, 0.8)  # fractions of the joint box for the fallback seeds


def _pose(q: Sequence[float], p: Params) -> tuple[float, float, float] | None:
    """forward(q) as floats, or None outside the model's domain (cable cross cannot close)."""
    try:
        return forward_terms(q[0], q[1], q[2], q[3], p.L, p.lp, math)
    except (ValueError, ZeroDivisionError):
        return None


def _jac(q: Sequence[float], p: Params) -> tuple[float, ...]:
    e = _jacobian_terms(q[0], q[1], q[2], q[3], p.L, math.sqrt)
    return (*e[:8], 0.0, 0.0, e[8], e[9])


def _residual(q: Sequence[float], xt: Sequence[float], p: Params) -> list[float] | None:
    f = _pose(q, p)
    if f is None:
        return None
    return [f[0] - xt[0], f[1] - xt[1], f[2] - xt[2]]


def _project(
    q: Sequence[float], xt: Sequence[float], p: Params, tol: float, max_iter: int = 60
) -> list[float] | None:
    """Newton projection onto forward(q) = xt; None if it does not converge below tol."""
    q = list(q)
    r = _residual(q, xt, p)
    if r is None:
        return None
    err = max(map(abs, r))
    for _ in range(max_iter):
        if err < tol:
            return q
        try:
            step = pinv_apply_terms(_jac(q, p), r[0], r[1], r[2], 0.0)
        except (ValueError, ZeroDivisionError):
            return None
        t = 1.0
        for _ in range(40):  # backtracking: accept the first step that lowers the residual
            qt = [a - t * b for a, b in zip(q, step, strict=True)]
            rt = _residual(qt, xt, p)
            if rt is not None:
                et = max(map(abs, rt))
                if et < err:
                    q, r, err = qt, rt, et
                    break
            t *= 0.5
        else:
            return None
    return q if err < tol else None


def project_to_pose(
    q: np.ndarray, x_target: np.ndarray, params: Params, tol: float = 1e-12
) -> np.ndarray | None:
    """Newton projection q <- q - J^+ (forward(q) - x*) onto the self-motion manifold.

    Args:
        q: Start [m], shape (4,).
        x_target: Pose x* ([m], [m], [rad]), shape (3,).
        params: Robot parameters.
        tol: Task residual max |forward(q) - x*| to reach ([m] and [rad]).

    Returns:
        q on the manifold [m], shape (4,), or None if the iteration fails (admissibility is
        not checked).
    """
    out = _project(np.asarray(q, float).tolist(), np.asarray(x_target, float).tolist(), params, tol)
    return None if out is None else np.array(out)


def _violation(q: Sequence[float], p: Params) -> tuple[float, list[float]]:
    """How far q is from admissible [m], and its (sub)gradient [m/m] (0 and 0 if admissible).

    V = sum of the excesses over the joint box, the spring ranges (s of Eq. 1, a of Eq. 2)
    and the cable-cross closure |rho_c1 - rho_c2| < 2a; inf where a is undefined.
    """
    rb1, rb2, rc1, rc2 = q
    g = [0.0, 0.0, 0.0, 0.0]
    v = 0.0
    for i, (a, lo, hi) in enumerate(zip(q, p.q_min, p.q_max, strict=True)):
        if a < lo:
            v, g[i] = v + lo - a, g[i] - 1.0
        elif a > hi:
            v, g[i] = v + a - hi, g[i] + 1.0
    s = kinematics.bar_cross_side(rb1, rb2)
    sign = -1.0 if s < p.l0b else (1.0 if s > p.l0b + p.delta_eb else 0.0)
    if sign:
        v += p.l0b - s if sign < 0 else s - p.l0b - p.delta_eb
        g[0] += sign * rb1 / (4.0 * s)  # ds/drho_b1
        g[1] += sign * rb2 / (4.0 * s)
    a2 = kinematics.cable_cross_spring_squared(rc1, rc2, p.L)
    if a2 <= 0.0:
        return math.inf, g
    a = math.sqrt(a2)
    da = (-rc2 / (2.0 * a), -rc1 / (2.0 * a))  # da/drho_c1, da/drho_c2
    sign = -1.0 if a < p.l0c else (1.0 if a > p.l0c + p.delta_ec else 0.0)
    if sign:
        v += p.l0c - a if sign < 0 else a - p.l0c - p.delta_ec
        g[2] += sign * da[0]
        g[3] += sign * da[1]
    gap = abs(rc1 - rc2) - 2.0 * a
    if gap >= 0.0:
        sd = 1.0 if rc1 >= rc2 else -1.0
        v += gap
        g[2] += sd - 2.0 * da[0]
        g[3] += -sd - 2.0 * da[1]
    return v, g


def _feasible(
    q: list[float], xt: list[float], p: Params, tol: float, max_iter: int = 60
) -> tuple[list[float], float]:
    """Walk along the manifold from q (on it) to reduce the violation V to 0 (phase 1).

    Newton steps on V(t) along the null vector n: t = -(V + margin) / (n . grad V), each
    re-projected; returns the last point and its violation (0 when admissible).
    """
    v, gv = _violation(q, p)
    for _ in range(max_iter):
        if v == 0.0 and kinematics.is_admissible(np.array(q), p):
            return q, 0.0
        n = null_terms(_jac(q, p), math.sqrt)
        slope = sum(a * b for a, b in zip(n, gv, strict=True))
        if slope == 0.0 or not math.isfinite(v):
            break
        t = -(v + 1e-12) / slope  # aim 1 pm inside the admissible set
        for _ in range(30):
            qt = _project([a + t * b for a, b in zip(q, n, strict=True)], xt, p, tol)
            if qt is not None:
                vt, gt = _violation(qt, p)
                if vt < v or (vt == 0.0 and kinematics.is_admissible(np.array(qt), p)):
                    q, v, gv = qt, vt, gt
                    break
            t *= 0.5
        else:
            break
    return q, v


def _seeds(p: Params, q0: np.ndarray | None) -> list[list[float]]:
    lo, hi = np.asarray(p.q_min), np.asarray(p.q_max)
    grid = [lo + (hi - lo) * np.array(f) for f in itertools.product(_GRID, repeat=4)]
    grid.sort(key=lambda g: float(np.sum(((g - lo) / (hi - lo) - 0.5) ** 2)))
    seeds = [0.5 * (lo + hi), *grid]
    if q0 is not None:
        q0 = np.asarray(q0, dtype=float)
        if q0.shape != (4,) or not np.all(np.isfinite(q0)):
            raise ValueError(f"q0 must be 4 finite lengths [m], got {q0!r}")
        seeds.insert(0, q0)
    return [s.tolist() for s in seeds]


def self_motion_optimum(
    x_target: np.ndarray,
    params: Params,
    cost: Cost,
    q0: np.ndarray | None = None,
    tol: float = 1e-12,
    max_iter: int = 200,
    gtol: float = 1e-10,
    xtol: float = 1e-14,
) -> np.ndarray:
    """The admissible q with forward(q) = x* that minimises h on the self-motion manifold.

    Minimises h(q) subject to forward(q) = x* (Eqs. 5-7) and kinematics.is_admissible(q),
    by Newton projection and secant descent along the null vector of J (module docstring).
    The result is a local minimum on the admissible part of the manifold reached from the
    first seed that leads to it (module docstring); at an interior minimum n . grad h = 0,
    otherwise a limit (joint stroke or spring range) is active.

    A stack of crosses (``Stack``) is solved by ``controllers.laws.stack_ik.optimum`` (an
    interior method on its (2N - 3)-dimensional manifold; the other arguments unused).

    Args:
        x_target: Target pose x* = [x, y, phi] ([m], [m], [rad]), shape (3,).
        params: Robot parameters (or a ``Stack``).
        cost: Secondary objective h (``controllers.laws.costs``).
        q0: First seed [m], shape (4,); default the centre of the joint box.
        tol: Task residual max |forward(q) - x*| of the result ([m] and [rad]).
        max_iter: Descent iterations along the manifold (if they run out, the last iterate,
            admissible and on the manifold, is returned).
        gtol: Stop when |n . grad h| <= gtol |grad h| [dimensionless].
        xtol: Stop when the admissible descent step along the manifold is shorter [m].

    Returns:
        q [m], shape (4,).

    Raises:
        InadmissibleError: no admissible configuration reaches x*; the message gives x* in
            mm and degrees and the limits violated by the closest configuration found.
        ValueError: x_target or q0 of the wrong shape.
    """
    xt = np.asarray(x_target, dtype=float)
    if xt.shape != (3,) or not np.all(np.isfinite(xt)):
        raise ValueError(f"x_target must be 3 finite numbers, got {x_target!r}")
    if isinstance(params, Stack):  # a (2N - 3)-dimensional manifold: numerically
        return stack_ik.optimum(xt, params, cost, q0)
    xt_l = xt.tolist()
    best: tuple[float, list[float]] | None = None
    for seed in _seeds(params, q0):
        q = _project(seed, xt_l, params, tol)
        if q is None:
            continue
        q, v = _feasible(q, xt_l, params, tol)
        if v == 0.0:
            return np.array(_descend(q, xt_l, params, cost, tol, max_iter, gtol, xtol))
        if best is None or v < best[0]:
            best = (v, q)
    xp = pose_to_paper(xt)
    where = f"x* = ({xp[0]:.3f} mm, {xp[1]:.3f} mm, {xp[2]:.3f} deg)"
    if best is None:
        raise InadmissibleError(
            f"no configuration reaches {where}: the Newton projection onto forward(q) = x* "
            "failed from every seed (the pose is outside the reachable workspace)"
        )
    why = "; ".join(kinematics.admissibility(np.array(best[1]), params))
    raise InadmissibleError(
        f"no admissible configuration reaches {where}: the closest one found, "
        f"q = {np.round(np.array(best[1]) * 1e3, 3).tolist()} mm (limits exceeded by "
        f"{best[0] * 1e3:.3f} mm in total), violates: {why}"
    )


def _descend(
    q: list[float],
    xt: list[float],
    p: Params,
    cost: Cost,
    tol: float,
    max_iter: int,
    gtol: float,
    xtol: float,
) -> list[float]:
    """Secant descent of h along the admissible self-motion manifold from q (on it)."""

    def h_of(qq: list[float]) -> float:
        return float(cost.value(np.array(qq)))

    def ok(qq: list[float] | None) -> bool:
        return qq is not None and bool(kinematics.is_admissible(np.array(qq), p))

    def slope(qq: list[float], ref: Sequence[float] | None) -> tuple[float, tuple, float]:
        g = cost.gradient_list(qq)
        n = null_terms(_jac(qq, p), math.sqrt)
        if ref is not None and sum(a * b for a, b in zip(n, ref, strict=True)) < 0:
            n = tuple(-a for a in n)
        return sum(a * b for a, b in zip(n, g, strict=True)), n, math.sqrt(sum(a * a for a in g))

    def moved(qq: list[float], n: Sequence[float], t: float) -> list[float] | None:
        return _project([a + t * b for a, b in zip(qq, n, strict=True)], xt, p, tol)

    span = max(b - a for a, b in zip(p.q_min, p.q_max, strict=True))
    t_max = 0.05 * span  # longest step along the manifold [m]
    h = h_of(q)
    s, n, gn = slope(q, None)
    curv = None  # ds/dt from the last step
    for _ in range(max_iter):
        if gn == 0.0 or abs(s) <= gtol * gn:
            return q
        if curv is None or curv <= 0.0:
            probe = -math.copysign(min(1e-6 * span, abs(s) / gn * span), s)
            qp = moved(q, n, probe)
            if qp is not None:
                sp, _, _ = slope(qp, n)
                curv = (sp - s) / probe
        # secant (Newton) step along the manifold, else the longest step
        t = -s / curv if curv is not None and curv > 0.0 else -math.copysign(t_max, s)
        t = math.copysign(min(abs(t), t_max), t)
        trial = moved(q, n, t)
        if not ok(trial):  # locate the admissible boundary between 0 and t
            lo, hi, q_lo = 0.0, t, None
            for _ in range(_BISECT):
                mid = 0.5 * (lo + hi)
                qm = moved(q, n, mid)
                if ok(qm):
                    lo, q_lo = mid, qm
                else:
                    hi = mid
            if q_lo is None or abs(lo) <= xtol:
                return q  # a limit blocks every descent step: minimum on the boundary
            t, trial = lo, q_lo
        ht = h_of(trial)
        while ht > h + _ARMIJO * t * s:  # Armijo backtracking (t s < 0)
            t *= 0.5
            if abs(t) <= xtol:
                return q  # no decrease above round-off: converged
            trial = moved(q, n, t)
            if not ok(trial):
                return q
            ht = h_of(trial)
        s_new, n_new, gn = slope(trial, n)
        curv = (s_new - s) / t
        q, h, s, n = trial, ht, s_new, n_new
    return q
