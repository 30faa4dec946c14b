"""The tension-feasible self-motion at a pose: where every cable pulls >= T_min.

Every configuration reaching a pose x is q(a) for one cable-cross spring length a in
[l0c, l0c + delta_ec] (``kinematics.inverse``, the closed-form self-motion). The feasible set is

    F(x) = {a : q(a) closes, every actuator within its limits, every spring in [l0, l0 + delta],
                T_min <= c_i(q(a)) (<= T_max) for both cables},

a union of intervals of a. It is found exactly up to the resolution of a grid: the predicate
"a in F" is evaluated on ``n_a`` points of a, and every change of it between two neighbours is
bisected to ``_BISECTIONS`` halvings (1e-16 m for Table 1 at n_a = 801); the point of the
best min pull (below) joins the grid, so a feasible set narrower than a grid step about it is
found too; another excursion of a condition narrower than one grid step would be missed.
``best_min_pull`` is the largest min(c1, c2) over the admissible self-motion (the pulls set
aside), refined by golden-section search around the best grid point and compared with the
admissible interval's ends: no self-motion at x keeps both cables above it, so a T_min beyond
it is infeasible at x.

With a load (gravity, payload, tool loads) the pulls and spring forces are those of the loaded
equilibrium (``equilibrium``) and q(a) is the free q(a) projected onto the loaded pose
(``equilibrium.project_to_pose_loaded``: minimum-norm steps, so it stays near its place on the
manifold); each evaluation then costs a few loaded equilibria (milliseconds), so the loaded map
uses coarser grids. Numpy only.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from controllers.errors import TensegrityError
from controllers.model import kinematics, statics, tension
from controllers.model.coordinates import tendon_lengths
from controllers.model.equilibrium import equilibrium_loaded, jacobian_from
from controllers.model.inertia import MassModel
from controllers.model.loads import Load
from controllers.model.params import Params

__all__ = [
    "BestPull",
    "FeasibleSelfMotion",
    "SelfMotionModel",
    "best_min_pulls",
    "feasible_along",
    "feasible_self_motion",
]

_BISECTIONS = 44
_WIDEN = 0.015  # [m] of a about the free admissible range, for the loaded model
_BISECTIONS_LOADED = 20  # 2.5 mm / 2^20: 2.4 nm at the loaded map's 41 points
_NEWTON = 12
_GOLDEN = 40
_INVPHI = (math.sqrt(5.0) - 1.0) / 2.0


class FeasibleSelfMotion(NamedTuple):
    """The tension-feasible part of the self-motion at one pose.

    Attributes:
        intervals: The intervals of a [m] on which every condition holds, in increasing order
            (empty: no feasible self-motion).
        best_min_pull: max over the admissible self-motion of min(c1, c2) [N] (-inf when no
            configuration is admissible).
        a_best: The a where it is attained [m] (NaN when none).
        q_best: Its configuration [m], shape (4,) (NaN when none).
    """

    intervals: tuple[tuple[float, float], ...]
    best_min_pull: float
    a_best: float
    q_best: np.ndarray

    @property
    def feasible(self) -> bool:
        """Some self-motion satisfies every condition."""
        return bool(self.intervals)


class SelfMotionModel:
    """Configurations, cable pulls and admissibility along the self-motion at poses.

    Args:
        params: Robot parameters.
        load: Gravity and tool loads; None (or no load and no payload): the free model.
        mass: Mass table figures (the payload).
        springs: Loaded model: the equivalent springs (two halves of a split side summed) must
            be in [l0, l0 + delta] too (False: only the strokes and a stable equilibrium; under
            a load no self-motion may keep every spring in range at some poses).
    """

    def __init__(self, params: Params, load: Load | None = None,
                 mass: MassModel | None = None, springs: bool = True) -> None:  # fmt: skip
        self.params = params
        loaded = (load is not None and not load.is_none()) or (mass is not None and mass.payload)
        self.load = load if loaded else None
        self.mass = mass
        self.springs = springs
        self._cache: dict[tuple[float, ...], dict[float, tuple]] = {}
        self._ranges = kinematics.spring_ranges(params)

    @property
    def loaded(self) -> bool:
        """Whether the loaded equilibrium is used."""
        return self.load is not None

    def evaluate(self, X: np.ndarray, A: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q [m] (P, m, 4), pulls [c1, c2] [N] (P, m, 2), admissible (P, m)) at spring
        lengths A [m], shape (P, m), of the poses X, shape (P, 3).

        Admissible: the crosses close, the actuators are within their limits and the springs in
        their ranges (free model: ``kinematics.is_admissible``; loaded: the loaded equilibrium
        exists, is stable and keeps every spring at or beyond its free length). NaN where there
        is no configuration.
        """
        X, A = np.asarray(X, dtype=float), np.asarray(A, dtype=float)
        if self.load is None:
            p = self.params
            q = kinematics.inverse(X.T[:, :, None], A, p)  # broadcast over the poses
            flat = np.nan_to_num(q.reshape(-1, 4), nan=-1.0)
            ok = np.asarray(kinematics.is_admissible(flat, p)).reshape(A.shape)
            with np.errstate(invalid="ignore"):
                T = tension.pulls(flat, p).reshape(*A.shape, 2)
            T[~np.isfinite(q).all(axis=-1)] = np.nan
            return q, T, ok & np.isfinite(T).all(axis=-1)
        rows = [[self._loaded(x, float(v))[:3] for v in av] for x, av in zip(X, A, strict=True)]
        return tuple(np.array([[r[k] for r in row] for row in rows]) for k in range(3))

    def _loaded(self, x: np.ndarray, a: float) -> tuple[np.ndarray, np.ndarray, bool]:
        """One point of the loaded self-motion: Newton's method on the square system
        forward_loaded(q) = x, a(q) = a (a(q): Eq. 2 of q, the curve's coordinate), started
        from the nearest point already found at this pose (else the free q(a))."""
        p, nan = self.params, (np.full(4, np.nan), np.full(2, np.nan), False)
        key = tuple(x.tolist())
        seen = self._cache.setdefault(key, {})
        if a in seen:
            return seen[a]
        if seen:  # continuation: from the nearest point found
            q, z = seen[min(seen, key=lambda v: abs(v - a))][3:]
        else:
            q, z = kinematics.inverse(x, a, p), None
        if not np.isfinite(q).all():
            return nan
        try:
            for _ in range(_NEWTON):
                if z is None:  # Eqs. 1-2 as the start (also where q is inadmissible)
                    qu1, qu2 = statics.analytic_unconstrained(q, p)
                    z = np.concatenate([q, qu1, qu2, np.zeros(4)])
                eq = equilibrium_loaded(q, p, self.load, self.mass, z)
                z = eq.z
                r = np.r_[eq.pose - x, kinematics.cable_cross_spring(q[2], q[3], p.L) - a]
                if np.abs(r).max() < 1e-11:
                    break
                da = [0.0, 0.0, -q[3] / (2.0 * r[3] + 2.0 * a), -q[2] / (2.0 * r[3] + 2.0 * a)]
                q = q - np.linalg.solve(np.vstack([jacobian_from(eq, p), da]), r)
            else:
                return nan
        except (TensegrityError, ValueError, np.linalg.LinAlgError):
            return nan
        strokes = bool(np.all((q >= p.q_min) & (q <= p.q_max)))
        ok = eq.stable and strokes
        if ok and self.springs:
            ell = tendon_lengths(eq.z, p)
            eqv = np.array([ell[0] + ell[1], ell[2] + ell[3], ell[8], ell[9], ell[4] + ell[5],
                            ell[6] + ell[7]])  # kinematics.SPRING_NAMES' order  # fmt: skip
            ok = bool(np.all((eqv >= self._ranges[:, 0]) & (eqv <= self._ranges[:, 1])))
        out = (q, eq.actuator_tensions[2:].copy(), bool(ok))
        seen[a] = (*out, q, z)
        return out


def _bisect(pred, lo: np.ndarray, hi: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Halve each bracket [lo, hi] n times keeping pred(lo) != pred(hi) (vectorised)."""
    p_lo = pred(lo)
    for _ in range(n):
        mid = 0.5 * (lo + hi)
        same = pred(mid) == p_lo
        lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
    return lo, hi


def _golden(f, lo: np.ndarray, hi: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(argmax, max) of f on each [lo, hi] by golden-section search (vectorised; f unimodal
    there)."""
    c, d = hi - _INVPHI * (hi - lo), lo + _INVPHI * (hi - lo)
    fc, fd = f(c), f(d)
    for _ in range(n):
        left = fc >= fd  # the maximum is in [lo, d]
        lo, hi = np.where(left, lo, c), np.where(left, d, hi)
        c_new, d_new = hi - _INVPHI * (hi - lo), lo + _INVPHI * (hi - lo)
        probe = np.where(left, c_new, d_new)
        fp = f(probe)
        c, d = np.where(left, c_new, d), np.where(left, c, d_new)
        fc, fd = np.where(left, fp, fd), np.where(left, fc, fp)
    return np.where(fc >= fd, c, d), np.maximum(fc, fd)


def feasible_self_motion(
    x: np.ndarray,
    params: Params,
    min_pull: float = 0.0,
    max_pull: float | None = None,
    model: SelfMotionModel | None = None,
    n_a: int | None = None,
) -> FeasibleSelfMotion:
    """The tension-feasible self-motion at pose x (module docstring); ``feasible_along`` of
    one pose."""
    return feasible_along(np.asarray(x, dtype=float)[None], params, min_pull, max_pull, model,
                          n_a)[0]  # fmt: skip


class BestPull(NamedTuple):
    """The largest min(c1, c2) over the admissible self-motion at each of P poses.

    Attributes:
        pull: The best min pull [N], shape (P,) (-inf where nothing is admissible).
        a: Where it is attained [m], shape (P,) (NaN where nothing is admissible).
    """

    pull: np.ndarray
    a: np.ndarray


def _grid(params: Params, P: int, n: int) -> np.ndarray:
    return np.broadcast_to(np.linspace(params.l0c, params.l0c + params.delta_ec, n), (P, n))


def _window(X: np.ndarray, params: Params, n: int) -> np.ndarray:
    """The loaded model's grid of a (P, n): over the free model's admissible range at each
    pose widened by ``_WIDEN`` on both sides (the load shifts the admissible window, which may
    be a few mm wide near the workspace's boundary), the whole range where the free model
    admits nothing."""
    lo_a, hi_a = params.l0c, params.l0c + params.delta_ec
    free = SelfMotionModel(params)
    a = _grid(params, len(X), 801)
    ok = free.evaluate(X, a)[2]
    lo = np.where(ok.any(axis=1), a[0, np.argmax(ok, axis=1)] - _WIDEN, lo_a)
    hi = np.where(ok.any(axis=1), a[0, 800 - np.argmax(ok[:, ::-1], axis=1)] + _WIDEN, hi_a)
    lo, hi = np.maximum(lo, lo_a), np.minimum(hi, hi_a)
    return lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, n)


def best_min_pulls(X: np.ndarray, params: Params, model: SelfMotionModel | None = None,
                   n_a: int | None = None, ends: bool = True) -> BestPull:  # fmt: skip
    """max over the admissible self-motion of min(c1, c2) at each pose (module docstring).

    The best grid point, refined by golden-section search between its neighbours, compared
    (``ends``) with the admissible intervals' ends, bisected (where a limit may cut the pulls'
    rise). Without ``ends`` (the loaded check's cheaper form) the golden section alone finds a
    maximum at a limit next to the best grid point.

    Args:
        X: Poses [x, y, phi] ([m], [m], [rad]), shape (P, 3).
        params: Robot parameters.
        model: The free or loaded model (``SelfMotionModel(params)`` by default).
        n_a: Grid points over a (801 for the free model, 41 for the loaded one by default).
        ends: Also evaluate the admissible intervals' ends.
    """
    model = model or SelfMotionModel(params)
    X = np.atleast_2d(np.asarray(X, dtype=float))
    P, n = len(X), n_a or (41 if model.loaded else 801)
    a = _window(X, params, n) if model.loaded else _grid(params, P, n)
    rows = np.arange(P)
    _, T, ok = model.evaluate(X, a)
    m = np.where(ok, np.min(np.nan_to_num(T, nan=-np.inf), axis=-1), -np.inf)
    j = np.argmax(m, axis=1)

    def min_pull_at(v, k=rows):  # min(c1, c2) at a = v[i] of pose k[i], -inf if inadmissible
        _, Tv, okv = model.evaluate(X[k], v[:, None])
        return np.where(okv[:, 0], Tv[:, 0].min(axis=-1), -np.inf)

    lo, hi = a[rows, np.maximum(j - 1, 0)], a[rows, np.minimum(j + 1, n - 1)]
    ag, tg = _golden(min_pull_at, lo, hi, 16 if model.loaded else _GOLDEN)
    best_a, best = np.where(tg > m[rows, j], ag, a[rows, j]), np.maximum(tg, m[rows, j])
    if ends:
        nb = _BISECTIONS_LOADED if model.loaded else _BISECTIONS
        adm = _intervals(lambda A, k: model.evaluate(X[k], A)[2], a, ok, nb)
        for i in range(P):
            e = np.array([v for iv in adm[i] for v in iv])
            if len(e):
                t = min_pull_at(e, np.full(len(e), i))
                if t.max() > best[i]:
                    best[i], best_a[i] = t.max(), e[np.argmax(t)]
    return BestPull(best, np.where(np.isfinite(best), best_a, np.nan))


def feasible_along(
    X: np.ndarray,
    params: Params,
    min_pull: float = 0.0,
    max_pull: float | None = None,
    model: SelfMotionModel | None = None,
    n_a: int | None = None,
) -> list[FeasibleSelfMotion]:
    """The tension-feasible self-motion at each of P poses (module docstring).

    Args:
        X: Poses [x, y, phi] ([m], [m], [rad]), shape (P, 3).
        params: Robot parameters.
        min_pull: T_min [N].
        max_pull: T_max [N], or None.
        model: The free or loaded model (``SelfMotionModel(params)`` by default).
        n_a: Grid points over a (801 for the free model, 41 for the loaded one by default).

    Returns:
        Per pose: the feasible intervals of a, and the best min pull with where it is attained.
    """
    model = model or SelfMotionModel(params)
    X = np.atleast_2d(np.asarray(X, dtype=float))
    P, n = len(X), n_a or (41 if model.loaded else 801)
    a = _window(X, params, n) if model.loaded else _grid(params, P, n)
    hi_T = math.inf if max_pull is None else max_pull

    def feasible(A, k=None):  # at A (P', m) of the poses k
        _, T, ok = model.evaluate(X if k is None else X[k], A)
        with np.errstate(invalid="ignore"):
            return ok & (T.min(axis=-1) >= min_pull) & (T.max(axis=-1) <= hi_T)

    nb = _BISECTIONS_LOADED if model.loaded else _BISECTIONS
    best = best_min_pulls(X, params, model, n)
    # the best point joins the grid: a feasible set narrower than a grid step about the
    # pulls' maximum (T_min just below the best) is then found too
    extra = np.where(np.isfinite(best.a), best.a, a[:, 0])
    a = np.sort(np.concatenate([a, extra[:, None]], axis=1), axis=1)
    feas = _intervals(feasible, a, feasible(a), nb)
    out = []
    for i in range(P):
        ab = best.a[i]
        q = model.evaluate(X[i : i + 1], np.array([[ab]]))[0][0, 0] if np.isfinite(ab) else None
        out.append(FeasibleSelfMotion(feas[i], float(best.pull[i]), float(ab),
                                      np.full(4, np.nan) if q is None else q))  # fmt: skip
    return out


def _intervals(pred, a: np.ndarray, inside: np.ndarray,
               n: int) -> list[tuple[tuple[float, float], ...]]:  # fmt: skip
    """Per pose (row), the runs of ``inside`` on the grid a, their ends bisected on
    ``pred(A, k)`` (A (r, 1) values of a at the poses k) with n halvings."""
    P, m = inside.shape
    ii, jj = np.nonzero(inside[:, 1:] != inside[:, :-1])
    ends: dict[tuple[int, int], float] = {}
    if len(ii):
        lo, hi = _bisect(lambda v: pred(v[:, None], ii)[:, 0], a[ii, jj], a[ii, jj + 1], n)
        for k, (i, j) in enumerate(zip(ii, jj, strict=True)):  # the side that is inside
            ends[i, j] = float(lo[k] if inside[i, j] else hi[k])
    out = []
    for i in range(P):
        runs, start = [], None
        for j in range(m):
            if inside[i, j] and start is None:
                start = float(a[i, 0]) if j == 0 else ends[i, j - 1]
            if inside[i, j] and (j == m - 1 or not inside[i, j + 1]):
                runs.append((start, float(a[i, j]) if j == m - 1 else ends[i, j]))
                start = None
        out.append(tuple(runs))
    return out
