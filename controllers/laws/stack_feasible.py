"""The tension-feasible self-motion of a stack at a pose, sampled (seeded).

A stack of N crosses reaches a pose x on a self-motion manifold M(x) = {q : forward(q) = x}
of dimension d = 2N - rank J (2N - 3 where the stack spans the task). Where d = 1 the paper's
robot has an exact answer (``controllers.model.feasible``: root-finding along the curve); for
d > 1 there is none here, so the feasible part

    F(x) = {q in M(x) : strokes, spring ranges, closed cable crosses,
                        T_min <= c_i(q) (<= T_max) for every cable i}

is sampled (``sample_self_motion``):

1. an anchor q0 in M(x), admissible (``stack_ik.reach``, seeded; none: x is unreachable);
2. ``n`` configurations q drawn uniformly (seeded) from the admissible set of the joint space
   (``stack_statics.sample_admissible``), taken to their null-space coordinates about q0,
   c = Z (q - q0) with Z an orthonormal basis of ker J(q0) (rows), and put on the tangent
   plane, q0 + Z^T c (the draws' shadow on the self-motion's chart: about ten times the
   admissible yield of uniform draws in the box of c over the stroke box, for five
   dimensions);
3. each projected back onto M(x) by Newton's method (``project_many``: minimum-norm steps
   q <- q - J^+ (forward(q) - x), batched, halved where the residual grows), those that
   converge kept;
4. the share of the admissible ones whose every pull holds T_min is ``fraction_feasible``
   (uniform in the chart's coordinates, not in the manifold's volume: a comparison figure);
5. the best least pull min_i c_i over the anchor and the admissible samples, then improved
   from the anchor and the region's three best by ``rounds`` rounds each of 32 draws in a
   box about the best so far (half the chart's box over the strokes first, halved after
   each round that finds nothing better: a seeded local search, several starts for the
   several local maxima a least pull has), is ``best_min_pull``.

Every configuration counted is a real point of M(x) (residual < 1e-10), so ``best_min_pull``
is a lower bound of the true best: it approaches the exact 1-D value from below for the
paper's robot written as a stack (tests/controllers/laws/test_stack_feasible.py states the
gap). Pulls are the gravity-free equilibrium's (``stack_statics.tensions``). Numpy only.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from controllers.laws import stack_ik
from controllers.model import stack_kinematics as sk
from controllers.model import stack_statics as ss
from controllers.model.stack import Stack

__all__ = [
    "SAMPLES",
    "SampledSelfMotion",
    "least_pulls",
    "project_many",
    "sample_self_motion",
]

SAMPLES = 256  # draws of the region (step 2) by default
_LOCAL = 32  # draws per round of the local search (step 5)
_ROUNDS = 12
_STARTS = 3  # the region's best draws the local search starts from (and the anchor)
_TOL = 1e-10  # [m], [rad]: the projection's residual
_NEWTON = 30


class SampledSelfMotion(NamedTuple):
    """The sampled tension-feasible self-motion at one pose (module docstring).

    Attributes:
        dimension: d, the self-motion's dimension at the anchor (0 when unreachable).
        samples: Draws of the region (step 2).
        admissible: Of them, projected onto M(x) and admissible.
        feasible: Of those, every cable holding T_min (and T_max).
        best_min_pull: The best least cable pull found [N] (-inf: unreachable).
        q_best: Where [m], shape (2N,) (NaN when unreachable).
    """

    dimension: int
    samples: int
    admissible: int
    feasible: int
    best_min_pull: float
    q_best: np.ndarray

    @property
    def fraction_feasible(self) -> float:
        """feasible / admissible [-] (0 when nothing is admissible)."""
        return self.feasible / self.admissible if self.admissible else 0.0


def least_pulls(Q: np.ndarray, stack: Stack) -> tuple[np.ndarray, np.ndarray]:
    """(least, largest) cable pull [N] at the gravity-free equilibrium of each q, shape (n,)
    each, from Q [m], shape (n, 2N); +inf / -inf for a stack without cables."""
    cols = list(stack.cable_actuators)
    if not cols:
        return np.full(len(Q), np.inf), np.full(len(Q), -np.inf)
    with np.errstate(invalid="ignore", divide="ignore"):
        T = ss.tensions(Q, stack).actuators[:, cols]
    return T.min(axis=1), T.max(axis=1)


def project_many(Q: np.ndarray, x: np.ndarray, stack: Stack,
                 tol: float = _TOL) -> np.ndarray:  # fmt: skip
    """Newton's method on forward(q) = x for every row of Q [m], shape (n, 2N), at once:
    q <- q - t J^+(q) (forward(q) - x), t halved (up to 10 times) where the residual would
    not fall. Rows that do not converge below ``tol`` in 30 steps are NaN."""
    Q = np.array(Q, dtype=float)
    x = np.asarray(x, dtype=float)

    def residual(P):
        with np.errstate(invalid="ignore", divide="ignore"):
            r = sk.forward(P, stack) - x
        return r, np.where(np.isfinite(r).all(axis=1), np.abs(r).max(axis=1), np.inf)

    r, err = residual(Q)
    for _ in range(_NEWTON):
        live = err >= tol
        if not live.any() or not np.isfinite(err[live]).any():
            break
        with np.errstate(invalid="ignore", divide="ignore"):
            J = sk.jacobian(Q, stack)
            JJ = J @ np.swapaxes(J, 1, 2)
        good = live & np.isfinite(JJ).all(axis=(1, 2)) & (np.abs(np.linalg.det(
            np.where(np.isfinite(JJ), JJ, 0.0))) > 1e-30)  # fmt: skip
        step = np.zeros_like(Q)
        if good.any():
            y = np.linalg.solve(JJ[good], r[good][:, :, None])[:, :, 0]
            step[good] = np.einsum("nij,ni->nj", J[good], y)
        t = np.ones(len(Q))
        for _ in range(10):
            trial = Q - t[:, None] * step
            rt, et = residual(trial)
            better = good & (et < err)
            Q[better], r[better], err[better] = trial[better], rt[better], et[better]
            good &= ~better
            t = np.where(good, 0.5 * t, t)
            if not good.any():
                break
    Q[~(err < tol)] = np.nan
    return Q


def _chart(q0: np.ndarray, stack: Stack) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Z, lo, hi): an orthonormal basis of ker J(q0) (rows, shape (d, 2N)) and the range of
    Z (q - q0) over the stroke box [m], shape (d,) each."""
    J = sk.jacobian(q0, stack)
    _, sv, Vt = np.linalg.svd(J)
    rank = int(np.sum(sv > 1e-10 * max(1.0, sv[0])))
    Z = Vt[rank:]
    a = Z * (np.asarray(stack.q_min) - q0)
    b = Z * (np.asarray(stack.q_max) - q0)
    return Z, np.minimum(a, b).sum(axis=1), np.maximum(a, b).sum(axis=1)


def _draw(q0, x, stack, rng, n, scale=None):
    """The admissible points of M(x) projected from n draws about q0: (Q [m] (m, 2N), least
    pulls (m,), largest pulls (m,), d). scale None: the region's draws (step 2); else uniform
    in the chart's box about q0 times scale (step 5)."""
    Z, lo, hi = _chart(q0, stack)
    if scale is None:
        c = (ss.sample_admissible(stack, n, rng) - q0) @ Z.T
    else:
        c = rng.uniform(lo * scale, hi * scale, size=(n, len(Z)))
    Q = project_many(q0 + c @ Z, x, stack)
    Q = Q[np.isfinite(Q).all(axis=1)]
    Q = Q[np.asarray(ss.is_admissible(Q, stack), dtype=bool)] if len(Q) else Q
    lo_T, hi_T = least_pulls(Q, stack)
    return Q, lo_T, hi_T, len(Z)


def sample_self_motion(
    x: np.ndarray,
    stack: Stack,
    min_pull: float = 0.0,
    max_pull: float | None = None,
    n: int = SAMPLES,
    seed: int = 0,
    q_hint: np.ndarray | None = None,
    rounds: int = _ROUNDS,
) -> SampledSelfMotion:
    """The sampled tension-feasible self-motion at pose x (module docstring).

    Args:
        x: Pose [x, y, phi] ([m], [m], [rad]).
        stack: The stack (gravity-free model).
        min_pull: T_min [N].
        max_pull: T_max [N], or None.
        n: Draws of the region.
        seed: Seed of the draws and of the anchor's search.
        q_hint: A configuration to try first for the anchor (e.g. the previous pose's).
        rounds: Rounds of the local search for the best least pull (0: the region's best).

    Returns:
        The counts, the feasible share and the best least pull with its configuration.
    """
    x = np.asarray(x, dtype=float)
    ok, q0 = stack_ik.reach(x, stack, q_hint, seed)
    if not ok:
        return SampledSelfMotion(0, n, 0, 0, -math.inf, np.full(stack.n_actuators, np.nan))
    rng = np.random.default_rng(seed)
    Q, lo_T, hi_T, d = _draw(q0, x, stack, rng, n)
    hi_ok = np.ones(len(Q), dtype=bool) if max_pull is None else hi_T <= max_pull
    feasible = int(np.sum((lo_T >= min_pull) & hi_ok))
    # the local search from the anchor and the region's best few (other local maxima)
    top = np.argsort(-lo_T)[:_STARTS]
    starts = [(float(least_pulls(q0[None], stack)[0][0]), q0)]
    starts += [(float(lo_T[i]), Q[i]) for i in top]
    t_best, best_q = max(starts, key=lambda s: s[0])
    for t0, qs in starts if d else ():
        t1, q1 = _climb(t0, qs, x, stack, rng, rounds)
        if t1 > t_best:
            t_best, best_q = t1, q1
    return SampledSelfMotion(d, n, len(Q), feasible, t_best, best_q)


def _climb(t_best: float, best_q: np.ndarray, x: np.ndarray, stack: Stack,
           rng: np.random.Generator, rounds: int) -> tuple[float, np.ndarray]:  # fmt: skip
    """The local search of step 5 from one start: ``rounds`` rounds of 32 draws in the
    chart's box about the best so far (half of it first, halved after a round that finds
    nothing better)."""
    scale = 0.5
    for _ in range(rounds):
        Ql, Tl, _, _ = _draw(best_q, x, stack, rng, _LOCAL, scale)
        if len(Ql) and Tl.max() > t_best:
            i = int(np.argmax(Tl))
            t_best, best_q = float(Tl[i]), Ql[i]
        else:
            scale *= 0.5  # nothing better this far out: look closer
    return t_best, best_q
