"""The global plan's dynamic programming over the self-motion parameter a.

Candidates a_kj at samples t_k, each evaluated once (``evaluate``: q on the manifold,
admissibility with a joint margin, the cost h); the rate bound between consecutive samples
(``RateBound``: on the joints' self-motion displacement, or uniform on a); the Bellman
recursion V_k(j) = w_k h_kj + min_i V_(k-1)(i) over the allowed transitions, banded on a shared
grid (``banded_dp``) or dense in a corridor of candidates per sample (``corridor_dp``), then
backtracking. ``tensegrity_sim.preparation.global_plan.plan_path`` combines the passes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from controllers.errors import ConfigError, InadmissibleError
from controllers.laws import costs
from controllers.model import kinematics
from controllers.model.manifold import manifold_grid
from controllers.model.params import Params
from tensegrity_sim.config.path import RcmPath
from tensegrity_sim.config.reachability import joint_margin

__all__ = [
    "RateBound",
    "banded_dp",
    "check_alive",
    "corridor_dp",
    "evaluate",
    "iterative_dp",
]

N_REFINE = 41  # candidates per sample in a refinement pass (odd: the centre is kept)


def evaluate(X: np.ndarray, A: np.ndarray, params: Params, h: costs.Cost, margin: float):
    """q, admissibility with the joint margin [m], and h on candidates A [m] at the poses X.

    Args:
        X: Poses, shape (n, 3).
        A: Candidates of a [m], shape (m,) shared by every pose, or (n, m).

    Returns:
        (Q [m] shape (n, m, 4); admissible, shape (n, m); H, inf where not admissible).
    """
    Q, ok = manifold_grid(X, A, params)
    ok &= joint_margin(Q, params) >= margin
    H = np.full(ok.shape, np.inf)
    H[ok] = h.value(Q[ok])
    return Q, ok, H


@dataclass(frozen=True)
class RateBound:
    """How far the self-motion may go between two samples.

    Attributes:
        lim: The joints' bound: max_i |q_i(x_k, a_k) - q_i(x_k, a_(k-1))| <= lim [m] (the
            joint-speed limit times the sample period; NaN with a uniform bound).
        da_max: The uniform bound |a_k - a_(k-1)| <= da_max [m] instead, or None.
    """

    lim: float
    da_max: float | None

    def grid_masks(self, Q: np.ndarray, da: float, step: float) -> list[np.ndarray | None]:
        """masks[d - 1][k, i]: whether a_i <-> a_(i+d) is allowed at sample k on a shared grid.

        With the joints' bound it is max_l |q_l(x_k, a_(i+d)) - q_l(x_k, a_i)| <= lim: a local
        a-rate bound (|dq/da| grows tenfold towards the cable stroke's lower end, so one global
        bound would freeze the middle of the manifold); None: allowed at every sample (the
        uniform bound). The list ends at the first step d allowed nowhere.

        Args:
            Q: q on the grid [m], shape (n, n_a, 4) (NaN where no cross closes).
            da: The grid step [m].
            step: The sample period [s] (for the message).

        Raises:
            ConfigError: if not even one grid step is allowed.
        """
        masks: list[np.ndarray | None] = []
        for d in range(1, Q.shape[1]):
            if self.da_max is not None:
                if d * da > self.da_max:
                    break
                masks.append(None)
                continue
            with np.errstate(invalid="ignore"):
                m_d = np.max(np.abs(Q[:, d:] - Q[:, :-d]), axis=-1) <= self.lim  # NaN -> False
            if not m_d.any():
                break
            masks.append(m_d)
        if not masks:
            raise ConfigError(
                f"the rate bound allows no self-motion of one grid step ({da * 1e3:.3g} mm of "
                f"a) in dt = {step:g} s: raise n_a, dt or the speed limit"
            )
        return masks

    def allowed(self, x_k, a_prev, q_k, a_k, params: Params) -> np.ndarray:
        """[i, j]: whether a_prev[i] -> a_k[j] is allowed, the self-motion taken at pose x_k.

        Args:
            x_k: The pose of sample k, shape (3,).
            a_prev: Candidates at sample k - 1 [m], shape (m,).
            q_k: q(x_k, a_k) [m], shape (m, 4).
            a_k: Candidates at sample k [m], shape (m,).
            params: Robot parameters.
        """
        if self.da_max is not None:
            return np.abs(a_k[None, :] - a_prev[:, None]) <= self.da_max
        Qp = kinematics.inverse(x_k, a_prev, params)
        with np.errstate(invalid="ignore"):
            D = np.max(np.abs(q_k[None, :, :] - Qp[:, None, :]), axis=-1)
        return self.lim >= D


def _backtrack(back: np.ndarray, V: np.ndarray) -> np.ndarray:
    j = np.empty(len(back), dtype=np.int64)
    j[-1] = int(np.argmin(V))
    for k in range(len(back) - 1, 0, -1):
        j[k - 1] = back[k, j[k]]
    return j


def _start(V0: np.ndarray, start: int | None) -> np.ndarray:
    """The first sample's values, only candidate ``start`` kept if one is imposed."""
    return V0 if start is None else np.where(np.arange(len(V0)) == start, V0, np.inf)


def banded_dp(
    w: np.ndarray,
    H: np.ndarray,
    masks: list[np.ndarray | None],
    start: int | None,
    alive: Callable[[np.ndarray, int], None],
) -> np.ndarray:
    """The optimal grid index at each sample, transitions i -> j with |i - j| <= len(masks).

    Args:
        w: Trapezoid weights [s], shape (n,).
        H: Cost of each grid candidate, inf where not admissible, shape (n, n_a).
        masks: ``RateBound.grid_masks``.
        start: Grid index imposed at the first sample, or None (free start).
        alive: Called with (V_k, k) after each sample (raises when nothing is reachable).

    Returns:
        Indices into the grid, shape (n,).
    """
    n, n_a = H.shape
    V = _start(w[0] * H[0], start)
    alive(V, 0)
    back = np.zeros((n, n_a), dtype=np.int32)
    idx = np.arange(n_a)
    for k in range(1, n):
        best, arg = V.copy(), idx.copy()  # staying put wins ties: no needless self-motion
        for d, m_d in enumerate(masks, start=1):  # min of V over the allowed i = j -+ d
            allow = None if m_d is None else m_d[k]
            up, b = V[:-d], best[d:]  # from i = j - d (views: assignments write into best)
            better = up < b if allow is None else (up < b) & allow
            b[better] = up[better]
            arg[d:][better] = idx[:-d][better]
            down, b = V[d:], best[:-d]  # from i = j + d
            better = down < b if allow is None else (down < b) & allow
            b[better] = down[better]
            arg[:-d][better] = idx[d:][better]
        V = best + w[k] * H[k]
        back[k] = arg
        alive(V, k)
    return _backtrack(back, V)


def corridor_dp(
    w: np.ndarray,
    H: np.ndarray,
    allowed: Callable[[int], np.ndarray],
    start: int | None,
) -> np.ndarray:
    """The optimal candidate index at each sample, every transition tested (``allowed(k)``:
    the [i, j] matrix from sample k - 1 to k); H and the result as ``banded_dp``'s."""
    n, m = H.shape
    V = _start(w[0] * H[0], start)
    back = np.zeros((n, m), dtype=np.int32)
    for k in range(1, n):
        C = np.where(allowed(k), V[:, None], np.inf)
        i_best = np.argmin(C, axis=0)
        V = C[i_best, np.arange(m)] + w[k] * H[k]
        back[k] = i_best
    return _backtrack(back, V)


def iterative_dp(
    passes: int,
    a_k: np.ndarray,
    a_range: tuple[float, float],
    half: float,
    X: np.ndarray,
    w: np.ndarray,
    rate: RateBound,
    a_start: float | None,
    evaluate_at: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]],
    params: Params,
    best_pointwise: np.ndarray,
):
    """Iterative dynamic programming (Luus): ``passes`` times, the DP over N_REFINE candidates
    per sample in a corridor of +-half around the last solution a_k [m], the corridor shrinking
    tenfold per pass; it contains the last solution, so the cost never increases.

    Args:
        passes: Refinement passes (>= 1).
        a_k: The last solution [m], shape (n,).
        a_range: (min, max) of a [m]: candidates are clipped to it.
        half: Half width of the first corridor [m].
        X: The path's poses at the samples, shape (n, 3).
        w: Trapezoid weights [s], shape (n,).
        rate: The rate bound.
        a_start: Start at the candidate nearest to this [m], or None.
        evaluate_at: Candidates A (n, m) -> (Q, admissible, H) as ``evaluate``'s.
        params: Robot parameters.
        best_pointwise: min over every candidate evaluated so far of h at each sample.

    Returns:
        (a_k [m], q [m] shape (n, 4), h at them, best_pointwise), refined.
    """
    n = len(a_k)
    rows = np.arange(n)
    for _ in range(passes):
        offs = np.linspace(-half, half, N_REFINE)  # contains 0: the last solution
        A = np.clip(a_k[:, None] + offs, a_range[0], a_range[1])
        QA, _, HA = evaluate_at(A)
        best_pointwise = np.minimum(best_pointwise, HA.min(axis=1))
        start = None if a_start is None else int(np.argmin(np.abs(A[0] - a_start)))

        def allowed(k, A=A, QA=QA):
            return rate.allowed(X[k], A[k - 1], QA[k], A[k], params)

        jj = corridor_dp(w, HA, allowed, start)
        a_k, q, hk = A[rows, jj], QA[rows, jj], HA[rows, jj]
        half = 2.0 * (offs[1] - offs[0])
    return a_k, q, hk, best_pointwise


def check_alive(V: np.ndarray, k: int, t, X, ok, path: RcmPath) -> None:
    """Raise InadmissibleError when no grid point is reachable at sample k."""
    if np.isfinite(V).any():
        return
    R0, phi = path.polar(float(t[k]))[:2]
    why = (
        "no admissible configuration with the required margin at this pose"
        if not ok[k].any()
        else "the admissible configurations cannot be reached from the previous sample "
        "within the rate bound"
    )
    raise InadmissibleError(
        f"no admissible plan: at t = {t[k]:.2f} s (R0 = {R0 * 1e3:.2f} mm, phi = "
        f"{math.degrees(phi):.2f} deg, x* = {np.round(X[k, :2] * 1e3, 3).tolist()} mm) {why}"
    )
