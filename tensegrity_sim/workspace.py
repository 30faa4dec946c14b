"""Reachability: which poses admit an admissible configuration (joint limits, spring ranges).

Uses the closed-form self-motion manifold ``kinematics.inverse``: every configuration reaching
a pose x is q(x, a) for a cable-cross spring length a in [l0c, l0c + delta_ec], so a pose is
reachable iff some a on a fine grid gives an admissible q.

Beyond single poses (``reach``, ``check_path_reachable``, used by scenario validation):

* ``workspace_map``: over a grid of (R0, phi) about the RCM, whether each pose is reachable and
  how much self-motion is left there (the admissible part of the 1-D manifold, as a range of a
  and as an arc length in q-space), and the best distance to the actuator limits;
* ``path_clearance``: the same along a path, plus the radial distance (in R0, at fixed phi) to
  the boundary of the reachable workspace;
* ``plot_workspace``: the figure (PNG/SVG), and ``add_workspace_parser`` / ``cmd_workspace``:
  the ``workspace`` sub-command writing workspace.png, workspace.svg and workspace.json.
"""

from __future__ import annotations

import argparse
import io
import itertools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from controllers import kinematics
from controllers.errors import ConfigError
from controllers.params import Params
from tensegrity_sim.path import CONVENTIONS, RcmPath, pose_from_rcm

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "PathClearance",
    "Reach",
    "SelfMotion",
    "WorkspaceMap",
    "add_workspace_parser",
    "check_path_reachable",
    "cmd_workspace",
    "joint_margin",
    "main",
    "manifold_stats",
    "map_to_json",
    "path_clearance",
    "plot_workspace",
    "reach",
    "violation",
    "workspace_map",
]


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


def _a_grid(params: Params, n: int) -> np.ndarray:
    return np.linspace(params.l0c, params.l0c + params.delta_ec, n)


def reach(x: np.ndarray, params: Params, n_a: int = 801) -> Reach:
    """Whether pose x is reachable, with the self-motion range and a witness configuration.

    Args:
        x: Pose [x, y, phi] ([m], [m], [rad]), shape (3,).
        params: Robot parameters.
        n_a: Grid points over a in [l0c, l0c + delta_ec] (801: 0.125 mm steps for Table 1).
    """
    a = _a_grid(params, n_a)
    q = kinematics.inverse(x, a, params)
    ok = kinematics.is_admissible(np.nan_to_num(q, nan=-1.0), params)
    if ok.any():
        mid = np.flatnonzero(ok)
        return Reach(True, (float(a[mid[0]]), float(a[mid[-1]])), q[mid[len(mid) // 2]])
    v = violation(q, params)
    i = int(np.argmin(v))
    return Reach(False, (math.nan, math.nan), q[i])


def check_path_reachable(path: RcmPath, params: Params, where: str, step: float = 2e-3) -> None:
    """Raise ConfigError if any waypoint, or any point every ``step`` [m] of the path, is out of
    reach; the message names the waypoint (or segment), the pose and the violated limits."""
    names = [w.name or f"W{i}" for i, w in enumerate(path.waypoints)]
    for i, w in enumerate(path.waypoints):
        _check_point(path, params, w.R0, w.phi, f"path waypoint {names[i]!r}", where)
    for (i, a), b in zip(enumerate(path.waypoints), path.waypoints[1:], strict=False):
        length = abs(b.R0 - a.R0) + a.R0 * abs(b.phi - a.phi)
        for f in np.linspace(0, 1, max(2, math.ceil(length / step) + 1))[1:-1]:
            R0, phi = a.R0 + f * (b.R0 - a.R0), a.phi + f * (b.phi - a.phi)
            label = f"path segment {names[i]!r} -> {names[i + 1]!r}"
            _check_point(path, params, R0, phi, label, where)


def _check_point(path, params, R0, phi, label, where) -> None:
    x = pose_from_rcm(R0, phi, path.rcm, path.convention)
    r = reach(x, params)
    if r.ok:
        return
    if np.all(np.isfinite(r.q_closest)):
        why = "; ".join(kinematics.admissibility(r.q_closest, params))
    else:
        why = "no closed configuration (the pose is beyond the crosses' reach)"
    raise ConfigError(
        f"{where}: {label} at R0 = {R0 * 1e3:.2f} mm, phi = {math.degrees(phi):.2f} deg "
        f"(convention {path.convention!r}) is outside the reachable workspace: the closest "
        f"configuration violates: {why}"
    )


# --- self-motion range over many poses ---------------------------------------------------------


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


class SelfMotion(NamedTuple):
    """The admissible part of the self-motion manifold at each of P poses (all shape (P,)).

    The manifold is sampled at n_a values of a (the cable-cross spring length) in
    [l0c, l0c + delta_ec]; lengths are resolved to one grid step (delta_ec / (n_a - 1)).

    Attributes:
        reachable: Some grid point is admissible (``kinematics.is_admissible``).
        a_min: Smallest admissible a [m] (NaN if unreachable).
        a_max: Largest admissible a [m] (NaN if unreachable).
        a_length: Total length of the admissible a-intervals [m] (0 for a single point).
        arc_length: Arc length of the admissible part in q-space, sum |q(a_j+1) - q(a_j)|
            over consecutive admissible grid points [m].
        components: Number of disjoint admissible intervals.
        best_margin: Largest distance to the actuator limits on the admissible part,
            max_a joint_margin(q(x, a)) [m] (NaN if unreachable), refined around the best
            grid point to 1/100 of a grid step.
        a_best: The a where best_margin is attained [m] (NaN if unreachable).
    """

    reachable: np.ndarray
    a_min: np.ndarray
    a_max: np.ndarray
    a_length: np.ndarray
    arc_length: np.ndarray
    components: np.ndarray
    best_margin: np.ndarray
    a_best: np.ndarray


def manifold_stats(x: np.ndarray, params: Params, n_a: int = 401) -> SelfMotion:
    """Self-motion range left at each pose: admissible a-range, q-space arc, best margin.

    For each pose x_p, q_pj = kinematics.inverse(x_p, a_j) on the grid a_j (vectorised over j),
    admissible_pj = kinematics.is_admissible(q_pj) (joint limits, springs in [l0, l0 + delta],
    taut cables), then reductions over j (see ``SelfMotion``).

    Args:
        x: Poses [x, y, phi] ([m], [m], [rad]), shape (P, 3) or (3,).
        params: Robot parameters.
        n_a: Grid points over a (401: 0.25 mm steps for Table 1).

    Returns:
        ``SelfMotion`` with arrays of shape (P,).
    """
    X = np.atleast_2d(np.asarray(x, dtype=float))
    a = _a_grid(params, n_a)
    P = len(X)
    Q = np.stack([kinematics.inverse(xp, a, params) for xp in X]) if P else np.zeros((0, n_a, 4))
    ok = kinematics.is_admissible(np.nan_to_num(Q.reshape(-1, 4), nan=-1.0), params)
    ok = np.asarray(ok).reshape(P, n_a)
    seg = ok[:, 1:] & ok[:, :-1]
    dq = np.linalg.norm(np.diff(np.nan_to_num(Q), axis=1), axis=-1)
    arc = np.sum(np.where(seg, dq, 0.0), axis=1)
    a_len = seg.sum(axis=1) * (a[1] - a[0])
    comps = np.sum(ok[:, 1:] & ~ok[:, :-1], axis=1) + ok[:, 0]
    reach_ = ok.any(axis=1)
    first = np.argmax(ok, axis=1)
    last = n_a - 1 - np.argmax(ok[:, ::-1], axis=1)
    nan = np.full(P, np.nan)
    m = np.where(ok, joint_margin(Q, params), -np.inf)
    j_best = np.argmax(m, axis=1)
    best, a_best = m[np.arange(P), j_best], a[j_best]
    # The margin peaks where two joints' distances to their limits cross (a kink), so the
    # grid misses up to |dq/da| da / 2 (0.75 mm for Table 1 at n_a = 401): refine twice
    # on 21 points between the best grid point's neighbours.
    lo_a, hi_a = a[np.maximum(j_best - 1, 0)], a[np.minimum(j_best + 1, n_a - 1)]
    idx = np.flatnonzero(reach_)
    for _ in range(_REFINE_PASSES if len(idx) else 0):
        A = np.linspace(lo_a[idx], hi_a[idx], _REFINE_POINTS, axis=1)  # (r, 21)
        Qr = np.stack([kinematics.inverse(X[i], A[k], params) for k, i in enumerate(idx)])
        okr = kinematics.is_admissible(np.nan_to_num(Qr.reshape(-1, 4), nan=-1.0), params)
        mr = np.where(np.asarray(okr).reshape(A.shape), joint_margin(Qr, params), -np.inf)
        kb = np.argmax(mr, axis=1)
        better = mr[np.arange(len(idx)), kb] > best[idx]
        best[idx[better]] = mr[np.arange(len(idx)), kb][better]
        a_best[idx[better]] = A[np.arange(len(idx)), kb][better]
        lo_a[idx] = A[np.arange(len(idx)), np.maximum(kb - 1, 0)]
        hi_a[idx] = A[np.arange(len(idx)), np.minimum(kb + 1, _REFINE_POINTS - 1)]
    return SelfMotion(
        reachable=reach_,
        a_min=np.where(reach_, a[first], nan),
        a_max=np.where(reach_, a[last], nan),
        a_length=a_len,
        arc_length=arc,
        components=comps.astype(int),
        best_margin=np.where(reach_, best, nan),
        a_best=np.where(reach_, a_best, nan),
    )


_REFINE_PASSES = 2  # local refinement of the best margin (resolution da / 100)
_REFINE_POINTS = 21


class WorkspaceMap(NamedTuple):
    """Reachability and self-motion range over a grid of (R0, phi) about the RCM.

    Arrays are indexed [i, j] for (R0[i], phi[j]), shape (n_R0, n_phi); see ``SelfMotion``
    for the meaning of each field.

    Attributes:
        R0: Tool distances [m], shape (n_R0,).
        phi: Orientations [rad], shape (n_phi,).
        convention: RCM convention, ``"paper"`` or ``"normal"``.
        rcm: O_RCM [m].
        n_a: Grid points over a per pose.
        reachable: Admissible configuration exists (bool).
        a_min: Smallest admissible a [m].
        a_max: Largest admissible a [m].
        a_length: Admissible length of a [m].
        arc_length: Admissible arc length of the self-motion manifold in q-space [m].
        components: Number of admissible intervals of the manifold.
        best_margin: Best distance to the actuator limits reachable by self-motion [m].
    """

    R0: np.ndarray
    phi: np.ndarray
    convention: str
    rcm: tuple[float, float]
    n_a: int
    reachable: np.ndarray
    a_min: np.ndarray
    a_max: np.ndarray
    a_length: np.ndarray
    arc_length: np.ndarray
    components: np.ndarray
    best_margin: np.ndarray

    @property
    def fraction_reachable(self) -> float:
        """Fraction of the grid's poses that are reachable [-]."""
        return float(np.mean(self.reachable))


def workspace_map(
    params: Params,
    rcm: Sequence[float],
    convention: str,
    R0_grid: np.ndarray,
    phi_grid: np.ndarray,
    n_a: int = 401,
) -> WorkspaceMap:
    """Map of the reachable workspace about the RCM and of the self-motion range left.

    For every (R0_i, phi_j): x = pose_from_rcm(R0_i, phi_j, rcm, convention), then
    ``manifold_stats`` (q = inverse(x, a) on n_a values of a in [l0c, l0c + delta_ec];
    reachable iff some q is admissible: actuators in their limits, every spring in
    [l0, l0 + delta], cables taut). Computed one R0 row at a time (memory n_phi x n_a x 4).

    Args:
        params: Robot parameters.
        rcm: O_RCM [m], shape (2,).
        convention: ``"paper"`` or ``"normal"`` (see ``tensegrity_sim.path``).
        R0_grid: Tool distances [m], shape (n_R0,), > 0.
        phi_grid: Orientations [rad], shape (n_phi,).
        n_a: Grid points over a per pose.

    Returns:
        The map; arrays of shape (n_R0, n_phi).
    """
    if convention not in CONVENTIONS:
        raise ConfigError(f"convention = {convention!r}: allowed {', '.join(CONVENTIONS)}")
    R0 = np.asarray(R0_grid, dtype=float).ravel()
    phi = np.asarray(phi_grid, dtype=float).ravel()
    rcm_t = (float(rcm[0]), float(rcm[1]))
    rows = [
        manifold_stats(pose_from_rcm(np.full_like(phi, r), phi, rcm_t, convention), params, n_a)
        for r in R0
    ]
    f = {k: np.stack([getattr(s, k) for s in rows]) for k in SelfMotion._fields}
    return WorkspaceMap(
        R0,
        phi,
        convention,
        rcm_t,
        int(n_a),
        f["reachable"],
        f["a_min"],
        f["a_max"],
        f["a_length"],
        f["arc_length"],
        f["components"],
        f["best_margin"],
    )


def _nan_to_none(a: np.ndarray, scale: float = 1.0, digits: int = 6) -> list:
    """Nested lists with NaN -> None (JSON has no NaN), values scaled and rounded."""
    a = np.asarray(a, dtype=float) * scale
    out = np.round(a, digits).astype(object)
    out[~np.isfinite(a)] = None
    return out.tolist()


def map_to_json(m: WorkspaceMap) -> dict[str, Any]:
    """The map as plain JSON data: grids in mm and degrees, lengths in mm, NaN as null."""
    return {
        "convention": m.convention,
        "rcm_mm": [m.rcm[0] * 1e3, m.rcm[1] * 1e3],
        "n_a": m.n_a,
        "R0_mm": _nan_to_none(m.R0, 1e3),
        "phi_deg": _nan_to_none(np.degrees(m.phi)),
        "index": "[i][j] for (R0_mm[i], phi_deg[j])",
        "fraction_reachable": m.fraction_reachable,
        "reachable": m.reachable.astype(bool).tolist(),
        "a_min_mm": _nan_to_none(m.a_min, 1e3, 4),
        "a_max_mm": _nan_to_none(m.a_max, 1e3, 4),
        "a_length_mm": _nan_to_none(m.a_length, 1e3, 4),
        "arc_length_mm": _nan_to_none(m.arc_length, 1e3, 4),
        "components": m.components.astype(int).tolist(),
        "best_joint_margin_mm": _nan_to_none(m.best_margin, 1e3, 4),
    }


# --- along a path --------------------------------------------------------------------------------


_RADIAL_SPAN = 0.06  # [m] largest R0 change scanned by path_clearance


class PathClearance(NamedTuple):
    """Self-motion range and distance to the workspace boundary along a path.

    Attributes:
        s: Distance along the path [m], shape (n,).
        R0: Tool distance [m], shape (n,).
        phi: Orientation [rad], shape (n,).
        segment: Index of the path segment (waypoint i -> i + 1), shape (n,).
        labels: "A->B" label of each segment.
        stats: ``SelfMotion`` at each point (arrays of shape (n,)).
        clearance_out: How much R0 can grow at fixed phi before the pose is unreachable [m]
            (inf beyond the scanned span), shape (n,).
        clearance_in: How much R0 can shrink likewise [m], shape (n,).
    """

    s: np.ndarray
    R0: np.ndarray
    phi: np.ndarray
    segment: np.ndarray
    labels: tuple[str, ...]
    stats: SelfMotion
    clearance_out: np.ndarray
    clearance_in: np.ndarray

    def closest(self) -> dict[str, Any]:
        """Where the path comes closest to the boundary, by each measure (mm, deg)."""
        out: dict[str, Any] = {}
        measures = {
            "self_motion_arc_mm": self.stats.arc_length,
            "best_joint_margin_mm": self.stats.best_margin,
            "radial_clearance_out_mm": self.clearance_out,
            "radial_clearance_in_mm": self.clearance_in,
        }
        for name, v in measures.items():
            vv = np.where(np.isnan(v), -np.inf, v)
            i = int(np.argmin(vv))
            if np.isposinf(vv[i]):  # never closer than the scanned span
                out[name] = {
                    "value": None,
                    "R0_mm": None,
                    "phi_deg": None,
                    "s_mm": None,
                    "segment": None,
                }
                continue
            out[name] = {
                "value": float(v[i] * 1e3) if np.isfinite(v[i]) else None,
                "R0_mm": float(self.R0[i] * 1e3),
                "phi_deg": float(np.degrees(self.phi[i])),
                "s_mm": float(self.s[i] * 1e3),
                "segment": self.labels[int(self.segment[i])],
            }
        return out


def _reachable(x: np.ndarray, params: Params, n_a: int) -> np.ndarray:
    """Whether each pose of x (shape (P, 3)) is reachable: the first field of manifold_stats."""
    a = _a_grid(params, n_a)
    Q = np.stack([kinematics.inverse(xp, a, params) for xp in np.atleast_2d(x)])
    ok = kinematics.is_admissible(np.nan_to_num(Q.reshape(-1, 4), nan=-1.0), params)
    return np.asarray(ok).reshape(len(Q), n_a).any(axis=1)


def path_clearance(
    path: RcmPath,
    params: Params,
    step: float = 2e-3,
    n_a: int = 401,
    radial_span: float = _RADIAL_SPAN,
    radial_step: float = 4e-3,
) -> PathClearance:
    """Self-motion range along a path and its radial distance to the workspace boundary.

    Points every ``step`` metres of path (``RcmPath.points``); at each, ``manifold_stats``.
    The radial clearance is found by scanning R0 +- k radial_step at fixed phi (k = 1, 2, ...,
    up to radial_span) until the first unreachable pose, then bisecting 10 times (resolution
    radial_step / 1024).

    Args:
        path: The RCM path (its rcm and convention are used).
        params: Robot parameters.
        step: Spacing of the points along the path [m].
        n_a: Grid points over a per pose.
        radial_span: Largest R0 change scanned [m].
        radial_step: Scan step in R0 [m].
    """
    pts = path.points(step)
    R0, phi = pts[:, 0], pts[:, 1]
    ds = np.abs(np.diff(R0)) + 0.5 * (R0[1:] + R0[:-1]) * np.abs(np.diff(phi))
    s = np.concatenate([[0.0], np.cumsum(ds)])
    wp = path.waypoints
    names = [w.name or f"W{i}" for i, w in enumerate(wp)]
    labels = tuple(f"{a}->{b}" for a, b in itertools.pairwise(names))
    seg_len = [abs(b.R0 - a.R0) + a.R0 * abs(b.phi - a.phi) for a, b in itertools.pairwise(wp)]
    seg = np.clip(np.searchsorted(np.cumsum(seg_len), s - 1e-12, side="left"), 0, len(labels) - 1)
    poses = pose_from_rcm(R0, phi, path.rcm, path.convention)
    stats = manifold_stats(poses, params, n_a)

    def radial(sign: float) -> np.ndarray:
        n = len(R0)
        good = np.zeros(n)  # last reachable offset
        bad = np.full(n, np.inf)  # first unreachable offset
        todo = np.flatnonzero(stats.reachable)
        for k in range(1, round(radial_span / radial_step) + 1):
            if not len(todo):
                break
            d = k * radial_step
            r = R0[todo] + sign * d
            valid = r > 0
            ok = np.zeros(len(todo), bool)
            if valid.any():
                x = pose_from_rcm(r[valid], phi[todo][valid], path.rcm, path.convention)
                ok[valid] = _reachable(x, params, n_a)
            good[todo[ok]] = d
            bad[todo[~ok]] = d
            todo = todo[ok]
        fin = np.flatnonzero(np.isfinite(bad))
        lo, hi = good[fin], bad[fin]
        for _ in range(10):
            mid = 0.5 * (lo + hi)
            r = R0[fin] + sign * mid
            ok = np.zeros(len(fin), bool)
            valid = r > 0
            if valid.any():
                x = pose_from_rcm(r[valid], phi[fin][valid], path.rcm, path.convention)
                ok[valid] = _reachable(x, params, n_a)
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        out = np.where(stats.reachable, np.inf, 0.0)
        out[fin] = 0.5 * (lo + hi)
        return out

    return PathClearance(s, R0, phi, seg, labels, stats, radial(1.0), radial(-1.0))


# --- figure --------------------------------------------------------------------------------------


def _save_figure(fig: Figure, out: str | Path) -> Path:
    """Render fig by the file's suffix (png/svg/pdf) and write it atomically."""
    from tensegrity_sim.store import atomic_write_bytes

    out = Path(out)
    fmt = out.suffix.lstrip(".").lower() or "png"
    meta = {"Software": None} if fmt == "png" else {"Date": None} if fmt == "svg" else {}
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=150, metadata=meta)
    atomic_write_bytes(out, buf.getvalue())
    return out


def plot_workspace(
    map: WorkspaceMap | Sequence[WorkspaceMap],
    path: RcmPath | None = None,
    out: str | Path | Sequence[str | Path] | None = None,
    *,
    clearance: PathClearance | None = None,
    title: str | None = None,
) -> Figure:
    """Figure of the reachable workspace and of the self-motion range left (one panel per map).

    Colour: the admissible arc length of the self-motion manifold in q-space [mm] (0: a
    single admissible configuration; grey: unreachable); black line: the boundary of the
    reachable set; the path (R0, phi) drawn with its waypoint names, and the point where it has
    the least self-motion left (``clearance``, computed for the first map's convention).

    Args:
        map: A map, or several (e.g. the scenario's convention and the other one).
        path: The path to draw (its convention should be the first map's).
        out: File(s) to write (.png, .svg, .pdf), atomically; None: only return the figure.
        clearance: ``path_clearance`` of the path (to mark its closest approach); optional.
        title: Figure title.

    Returns:
        The matplotlib Figure (Agg canvas; no pyplot state is touched).
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    maps = [map] if isinstance(map, WorkspaceMap) else list(map)
    fig = Figure(figsize=(5.6 * len(maps) + 1.0, 4.8), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(maps), squeeze=False)[0]
    vmax = max(float(np.nanmax(np.where(m.reachable, m.arc_length, 0.0))) for m in maps) * 1e3
    mesh = None
    for k, (ax, m) in enumerate(zip(axes, maps, strict=True)):
        ph, r0 = np.degrees(m.phi), m.R0 * 1e3
        c = np.ma.masked_where(~m.reachable, m.arc_length * 1e3)
        ax.set_facecolor("0.85")
        mesh = ax.pcolormesh(
            ph,
            r0,
            c,
            shading="nearest",
            cmap="viridis",
            vmin=0.0,
            vmax=max(vmax, 1e-9),
            rasterized=True,
        )
        if m.reachable.any() and not m.reachable.all():
            ax.contour(ph, r0, m.reachable.astype(float), levels=[0.5], colors="k", linewidths=0.9)
        if path is not None:
            pts = path.points(1e-3)
            ax.plot(np.degrees(pts[:, 1]), pts[:, 0] * 1e3, color="tab:red", lw=1.6, label="path")
            seen: set[tuple[float, float]] = set()
            for w in path.waypoints:
                key = (round(w.R0, 9), round(w.phi, 9))
                if key in seen:
                    continue
                seen.add(key)
                ax.plot(np.degrees(w.phi), w.R0 * 1e3, "o", color="tab:red", ms=4)
                ax.annotate(
                    w.name,
                    (np.degrees(w.phi), w.R0 * 1e3),
                    textcoords="offset points",
                    xytext=(4, 4),
                    color="tab:red",
                    fontsize=10,
                    fontweight="bold",
                )
            if clearance is not None and k == 0:
                i = int(
                    np.argmin(np.where(clearance.stats.reachable, clearance.stats.arc_length, -1.0))
                )
                ax.plot(
                    np.degrees(clearance.phi[i]),
                    clearance.R0[i] * 1e3,
                    "X",
                    ms=9,
                    color="white",
                    mec="k",
                    label=f"least self-motion on the path "
                    f"({clearance.stats.arc_length[i] * 1e3:.1f} mm)",
                )
            ax.legend(loc="lower center", fontsize=8, framealpha=0.85)
        ax.set_xlabel("tool angle φ [deg]")
        ax.set_ylabel("tool distance R0 from the RCM [mm]")
        ax.set_title(
            f"convention '{m.convention}'{' (scenario)' if k == 0 and len(maps) > 1 else ''}: "
            f"{100 * m.fraction_reachable:.1f} % reachable",
            fontsize=10,
        )
    if mesh is not None:
        fig.colorbar(
            mesh,
            ax=list(axes),
            label="self-motion range left: admissible arc length in q-space [mm]",
        )
    if title:
        fig.suptitle(title, fontsize=11)
    outs = [] if out is None else [out] if isinstance(out, str | Path) else list(out)
    for o in outs:
        _save_figure(fig, o)
    return fig


# --- the ``workspace`` sub-command -------------------------------------------------------------


def add_workspace_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add ``workspace SCENARIO [--out DIR] [--n-R0 N] [--n-phi N] ...`` to a CLI.

    Args:
        subparsers: The object returned by ``ArgumentParser.add_subparsers``.

    Returns:
        The sub-command's parser (its ``func`` default is ``cmd_workspace``).
    """
    p = subparsers.add_parser(
        "workspace",
        help="map the reachable workspace and the self-motion range about the RCM",
        description="Writes workspace.png, workspace.svg and workspace.json for the "
        "scenario's robot, RCM and convention (and the other convention for comparison), and "
        "prints where the scenario's path comes closest to the workspace boundary.",
    )
    p.add_argument("scenario", metavar="SCENARIO", help="scenario TOML (or a run folder)")
    p.add_argument("--out", metavar="DIR", help="output folder (default results/<name>-workspace)")
    p.add_argument("--n-R0", type=int, default=121, help="grid points over R0 (default 121)")
    p.add_argument("--n-phi", type=int, default=121, help="grid points over phi (default 121)")
    p.add_argument(
        "--n-a",
        type=int,
        default=401,
        help="grid points over the self-motion parameter a (default 401)",
    )
    p.add_argument(
        "--R0-range",
        type=float,
        nargs=2,
        metavar=("MIN", "MAX"),
        default=(20.0, 320.0),
        help="R0 range [mm] (default 20 320)",
    )
    p.add_argument(
        "--phi-range",
        type=float,
        nargs=2,
        metavar=("MIN", "MAX"),
        default=(-50.0, 50.0),
        help="phi range [deg] (default -50 50)",
    )
    p.add_argument("--no-compare", action="store_true", help="do not map the other RCM convention")
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a dotted scenario key (repeatable)",
    )
    p.set_defaults(func=cmd_workspace)
    return p


def cmd_workspace(args: argparse.Namespace) -> int:
    """Run the ``workspace`` sub-command (see ``add_workspace_parser``); returns 0."""
    from tensegrity_sim.scenario import load_scenario, parse_override
    from tensegrity_sim.store import atomic_write_json

    src = Path(args.scenario)
    src = src / "scenario.toml" if src.is_dir() else src
    scenario = load_scenario(src, dict(parse_override(s) for s in args.set or []))
    if args.n_R0 < 2 or args.n_phi < 2 or args.n_a < 3:
        raise ConfigError("--n-R0 and --n-phi must be >= 2, --n-a >= 3")
    lo_r, hi_r = args.R0_range
    if not 0 < lo_r < hi_r:
        raise ConfigError(f"--R0-range {lo_r} {hi_r}: expected 0 < MIN < MAX [mm]")
    out = Path(args.out) if args.out else Path("results") / f"{scenario.name}-workspace"
    path, p = scenario.path, scenario.params
    R0 = np.linspace(lo_r, hi_r, args.n_R0) * 1e-3
    phi = np.radians(np.linspace(args.phi_range[0], args.phi_range[1], args.n_phi))
    conv = path.convention
    convs = [conv] + ([] if args.no_compare else [c for c in CONVENTIONS if c != conv])
    maps = [workspace_map(p, path.rcm, c, R0, phi, args.n_a) for c in convs]
    pc = path_clearance(path, p, n_a=args.n_a)
    plot_workspace(
        maps,
        path,
        [out / "workspace.png", out / "workspace.svg"],
        clearance=pc,
        title=f"{scenario.name}: reachable workspace about the RCM",
    )
    closest = pc.closest()
    data = {
        "scenario": scenario.name,
        "source": str(src),
        "params": p.to_dict(),
        "maps": [map_to_json(m) for m in maps],
        "path": {
            "convention": conv,
            "s_mm": _nan_to_none(pc.s, 1e3, 3),
            "R0_mm": _nan_to_none(pc.R0, 1e3, 4),
            "phi_deg": _nan_to_none(np.degrees(pc.phi), 1.0, 4),
            "segment": [pc.labels[i] for i in pc.segment],
            "reachable": pc.stats.reachable.tolist(),
            "arc_length_mm": _nan_to_none(pc.stats.arc_length, 1e3, 4),
            "a_min_mm": _nan_to_none(pc.stats.a_min, 1e3, 4),
            "a_max_mm": _nan_to_none(pc.stats.a_max, 1e3, 4),
            "best_joint_margin_mm": _nan_to_none(pc.stats.best_margin, 1e3, 4),
            "radial_clearance_out_mm": _nan_to_none(pc.clearance_out, 1e3, 4),
            "radial_clearance_in_mm": _nan_to_none(pc.clearance_in, 1e3, 4),
            "closest": closest,
        },
    }
    atomic_write_json(out / "workspace.json", data)
    print(
        f"workspace {scenario.name}: R0 {lo_r:g}..{hi_r:g} mm x phi {args.phi_range[0]:g}.."
        f"{args.phi_range[1]:g} deg, {args.n_R0} x {args.n_phi} poses, {args.n_a} values of a"
    )
    for m in maps:
        tag = " (scenario)" if m.convention == conv else ""
        print(f"  convention {m.convention!r}{tag}: {100 * m.fraction_reachable:.1f} % reachable")
    print(f"  path ({path.length * 1e3:.0f} mm, convention {conv!r}), closest to the boundary:")
    what = {
        "self_motion_arc_mm": "least self-motion left (q-space arc)",
        "best_joint_margin_mm": "least best-case distance to an actuator limit",
        "radial_clearance_out_mm": "least room to increase R0",
        "radial_clearance_in_mm": "least room to decrease R0",
    }
    for k, label in what.items():
        c = closest[k]
        if c["value"] is None:
            print(f"    {label:46s} > {1e3 * _RADIAL_SPAN:g} mm everywhere on the path")
            continue
        v = f"{c['value']:.2f} mm"
        print(
            f"    {label:46s} {v:>10s} at R0 = {c['R0_mm']:.1f} mm, phi = "
            f"{c['phi_deg']:+.1f} deg ({c['segment']})"
        )
    print(f"wrote {out}/workspace.png, workspace.svg, workspace.json")
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m tensegrity_sim.workspace SCENARIO [options]``: the sub-command on its own
    (until it is wired into ``tensegrity-sim``); returns the exit code."""
    import sys

    from controllers.errors import TensegrityError

    ap = argparse.ArgumentParser(prog="python -m tensegrity_sim.workspace")
    add_workspace_parser(ap.add_subparsers(dest="command", required=True))
    args = ap.parse_args(["workspace", *(sys.argv[1:] if argv is None else argv)])
    try:
        return int(args.func(args))
    except TensegrityError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
