"""Inverse kinematics of any stack: reaching a pose admissibly, and the h-optimal q there.

A stack of N crosses has 2N actuators for the 3-coordinate pose, so the configurations reaching
a pose x* form a (2N - 3)-dimensional self-motion manifold {q : forward(q) = x*}. The paper's
robot has a closed form for it (``kinematics.inverse``, ``controllers.laws.ik``); a stack is
handled numerically, all in numpy on the analytic model (``controllers.model.stack_kinematics``):

1. ``project``: Newton's method q <- q - J^+ (forward(q) - x*) with a backtracking step.
2. ``reach``: seeds are admissible configurations (sampled, seeded) whose poses are nearest
   to x* (positions in metres, phi weighted by ``PHI_LENGTH``); each is projected onto the
   manifold and, if it is not admissible there, walked along it (steps -N grad V re-projected,
   N = I - J^+ J) to where the violation V (sum of the excesses over the strokes, the spring
   ranges and the cable crosses' closure, [m]) is 0.
3. ``optimum``: from an admissible point, an interior (log-barrier) method on the manifold:
   h(q) - mu sum log g_i(q) over the margins g_i (strokes, spring ranges, closure), reduced
   Newton steps in the null space of J (the cost's Hessian by central differences of its
   gradient, the barrier's Gauss-Newton), re-projected, with a line search that keeps every
   margin positive; mu from 1e-3 down to 1e-9. The result is admissible and within about
   mu / |multiplier| of a constrained minimum of h (an interior minimum exactly).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from controllers.errors import InadmissibleError
from controllers.model import stack_kinematics as sk
from controllers.model import stack_statics as ss
from controllers.model.crosses import bar_cross_side, cable_cross_spring
from controllers.model.stack import Stack

__all__ = ["PHI_LENGTH", "margins", "optimum", "project", "reach", "violation"]

PHI_LENGTH = 0.1  # [m/rad]: how far a radian of phi counts as, when seeds are ranked by pose
_SEED_SAMPLES = 3000  # configurations drawn for the seeds
_SEEDS = 8  # the nearest of them tried


def _residual(q: np.ndarray, x: np.ndarray, stack: Stack) -> np.ndarray | None:
    try:
        f = np.array(sk.forward_list(q.tolist(), stack))
    except (ValueError, ZeroDivisionError):
        return None
    return f - x


def _pinv(J: np.ndarray) -> np.ndarray:
    return J.T @ np.linalg.solve(J @ J.T, np.eye(3))


def project(q: np.ndarray, x: np.ndarray, stack: Stack, tol: float = 1e-12,
            max_iter: int = 60) -> np.ndarray | None:  # fmt: skip
    """Newton projection of q onto forward(q) = x; None if it does not converge below tol
    ([m], [rad]); admissibility is not checked."""
    q = np.asarray(q, dtype=float).copy()
    x = np.asarray(x, dtype=float)
    r = _residual(q, x, stack)
    if r is None:
        return None
    err = np.abs(r).max()
    for _ in range(max_iter):
        if err < tol:
            return q
        try:
            step = _pinv(np.array(sk.jacobian_list(q.tolist(), stack))) @ r
        except (ValueError, ZeroDivisionError, np.linalg.LinAlgError):
            return None
        t = 1.0
        for _ in range(40):  # backtracking: the first step that lowers the residual
            qt = q - t * step
            rt = _residual(qt, x, stack)
            if rt is not None and np.abs(rt).max() < err:
                q, r, err = qt, rt, np.abs(rt).max()
                break
            t *= 0.5
        else:
            return None
    return q if err < tol else None


def _side_grads(q: np.ndarray, stack: Stack) -> list[tuple[float, np.ndarray]]:
    """Each cross's side (s or a) [m] and its gradient d side / dq, shape (2N,)."""
    out = []
    for k, st in enumerate(stack.stages):
        r1, r2 = q[2 * k], q[2 * k + 1]
        g = np.zeros(len(q))
        if st.is_cables:
            a = cable_cross_spring(r1, r2, st.L)
            g[2 * k], g[2 * k + 1] = -r2 / (2 * a), -r1 / (2 * a)
            out.append((a, g))
        else:
            s = bar_cross_side(r1, r2)
            g[2 * k], g[2 * k + 1] = r1 / (4 * s), r2 / (4 * s)
            out.append((s, g))
    return out


def margins(q: np.ndarray, stack: Stack) -> tuple[np.ndarray, np.ndarray]:
    """The admissibility margins g(q) >= 0 [m] and their gradients dg/dq.

    Per actuator q - rho_min and rho_max - q; per cross side - l0 and l0 + delta - side; per
    cable cross 2L - rho_1 - rho_2 (it closes: |rho_1 - rho_2| < 2a). Raises ValueError
    where a cable cross cannot close.
    """
    n = len(q)
    lo, hi = np.asarray(stack.q_min), np.asarray(stack.q_max)
    g = [q - lo, hi - q]
    G = [np.eye(n), -np.eye(n)]
    for (side, ds), st in zip(_side_grads(q, stack), stack.stages, strict=True):
        g.append(np.array([side - st.l0, st.l0 + st.delta - side]))
        G.append(np.vstack([ds, -ds]))
    for k, st in enumerate(stack.stages):
        if st.is_cables:
            e = np.zeros(n)
            e[2 * k] = e[2 * k + 1] = -1.0
            g.append(np.array([2 * st.L - q[2 * k] - q[2 * k + 1]]))
            G.append(e[None, :])
    return np.concatenate(g), np.vstack(G)


def violation(q: np.ndarray, stack: Stack) -> tuple[float, np.ndarray]:
    """V(q) = sum of the excesses over every bound [m] (0: admissible) and its gradient;
    (inf, 0) where a cable cross cannot close."""
    try:
        g, G = margins(q, stack)
    except (ValueError, ZeroDivisionError):
        return math.inf, np.zeros(len(q))
    bad = g < 0
    return float(-g[bad].sum()), -G[bad].sum(axis=0)


def _walk(q: np.ndarray, x: np.ndarray, stack: Stack, max_iter: int = 80) -> np.ndarray | None:
    """Walk along the self-motion manifold at x from q to an admissible point (V = 0)."""
    v, gv = violation(q, stack)
    for _ in range(max_iter):
        if v == 0.0:
            return q
        J = np.array(sk.jacobian_list(q.tolist(), stack))
        d = -(gv - _pinv(J) @ (J @ gv))  # -N grad V
        nd = np.linalg.norm(d)
        if nd < 1e-14:
            return None
        t = min(1.0, 2.0 * v / (nd * nd)) if v > 0 else 1.0  # a Newton step on V, then halved
        for _ in range(20):
            qt = project(q + t * d, x, stack)
            if qt is not None:
                vt, gt = violation(qt, stack)
                if vt < v:
                    q, v, gv = qt, vt, gt
                    break
            t *= 0.5
        else:
            return None
    return q if v == 0.0 else None


@functools.lru_cache(maxsize=32)
def _cloud(stack: Stack, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """The seeds' candidates: admissible configurations (seeded) and their poses, drawn once
    per stack and seed (a map or a path asks for many poses)."""
    qs = ss.sample_admissible(stack, _SEED_SAMPLES, np.random.default_rng(seed))
    return qs, sk.forward(qs, stack)


def _seeds(x: np.ndarray, stack: Stack, seed: int) -> np.ndarray:
    """Admissible configurations whose poses are nearest to x (``PHI_LENGTH`` weighting)."""
    qs, f = _cloud(stack, seed)
    d = np.hypot(f[:, 0] - x[0], f[:, 1] - x[1]) + PHI_LENGTH * np.abs(f[:, 2] - x[2])
    return qs[np.argsort(d)[:_SEEDS]]


def reach(x: np.ndarray, stack: Stack, q_hint: np.ndarray | None = None,
          seed: int = 0) -> tuple[bool, np.ndarray | None]:  # fmt: skip
    """Whether pose x has an admissible configuration, and one (or the least-violating one).

    Args:
        x: Pose [x, y, phi] ([m], [m], [rad]).
        stack: The stack.
        q_hint: A configuration to try first (e.g. the previous point's along a path).
        seed: Seed of the sampled seeds.

    Returns:
        (ok, q [m], shape (2N,)): the admissible q, or the projected seed of least violation
        (None when no seed reached the pose).
    """
    x = np.asarray(x, dtype=float)
    starts = [] if q_hint is None else [np.asarray(q_hint, dtype=float)]
    best, best_v = None, math.inf
    for i, s in enumerate([*starts, *_seeds(x, stack, seed)]):
        if i == len(starts) and best is not None and best_v == 0.0:
            break
        q = project(s, x, stack)
        if q is None:
            continue
        v, _ = violation(q, stack)
        if v > 0.0:
            walked = _walk(q, x, stack)
            if walked is not None:
                q, v = walked, 0.0
        if v < best_v:
            best, best_v = q, v
        if v == 0.0:
            return True, q
    return False, best


def _hessian(cost, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    n = len(q)
    H = np.empty((n, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h
        H[:, j] = (np.asarray(cost.gradient(q + e)) - np.asarray(cost.gradient(q - e))) / (2 * h)
    return 0.5 * (H + H.T)


def _barrier(cost, q: np.ndarray, stack: Stack, mu: float) -> float:
    try:
        g, _ = margins(q, stack)
    except (ValueError, ZeroDivisionError):
        return math.inf
    if np.any(g <= 0):
        return math.inf
    return float(cost.value(q)) - mu * float(np.log(g).sum())


def optimum(x: np.ndarray, stack: Stack, cost, q0: np.ndarray | None = None,
            seed: int = 0) -> np.ndarray:  # fmt: skip
    """The admissible q reaching pose x where the cost h is (nearly) smallest.

    Args:
        x: Pose [x, y, phi] ([m], [m], [rad]).
        stack: The stack.
        cost: A secondary cost (``value``, ``gradient``), e.g. h_a generalised per stage.
        q0: A starting configuration (projected onto the manifold first).
        seed: Seed of the sampled seeds.

    Returns:
        q [m], shape (2N,), admissible, forward(q) = x to 1e-12.

    Raises:
        InadmissibleError: no admissible configuration reaches x.
    """
    ok, q = reach(x, stack, q0, seed)
    if not ok:
        why = "; ".join(ss.admissibility(q, stack)) if q is not None else "no configuration"
        raise InadmissibleError(
            f"no admissible configuration reaches x = {np.round(x, 6).tolist()}: the closest "
            f"violates: {why}"
        )
    H_h = _hessian(cost, q)
    for mu in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9):
        for _ in range(40):
            g, G = margins(q, stack)
            grad = np.asarray(cost.gradient(q)) - mu * (G.T @ (1.0 / g))
            H = H_h + mu * G.T @ (G / (g * g)[:, None])
            J = np.array(sk.jacobian_list(q.tolist(), stack))
            Z = np.linalg.svd(J)[2][3:].T  # orthonormal basis of ker J, (2N, 2N - 3)
            gz = Z.T @ grad
            if np.linalg.norm(gz) < 1e-12 * max(1.0, np.linalg.norm(grad)):
                break
            try:
                d = -Z @ np.linalg.solve(Z.T @ H @ Z + 1e-12 * np.eye(Z.shape[1]), gz)
            except np.linalg.LinAlgError:  # a singular reduced Hessian: steepest descent
                d = -Z @ gz
            f0, t, moved = _barrier(cost, q, stack, mu), 1.0, False
            slope = 1e-4 * float(gz @ (Z.T @ d))  # Armijo: a share of the predicted decrease
            for _ in range(40):
                qt = project(q + t * d, x, stack)
                if qt is not None and _barrier(cost, qt, stack, mu) <= f0 + t * slope:
                    q, moved = qt, True
                    break
                t *= 0.5
            if not moved or t * np.linalg.norm(d) < 1e-13:
                break
    return q
