"""Workspace analysis: the self-motion range left over many poses and along a path.

Builds on ``tensegrity_sim.analyses.self_motion`` (``manifold_stats``: at each pose, the
admissible part of the 1-D self-motion manifold, as a range of a and as an arc length in
q-space, and the best distance to the actuator limits):

* ``workspace_map``: the same over a grid of (R0, phi) about the RCM;
* ``path_clearance``: the same along a path, plus the radial distance (in R0, at fixed phi) to
  the boundary of the reachable workspace;
* ``map_to_json``, ``clearance_to_json``: plain JSON data (mm, degrees, NaN as null).

A stack of crosses (``Stack``) is mapped by ``tensegrity_sim.analyses.stack_self_motion`` (its
reachability, margin and self-motion extent; no a-range) on the same grids.

Numpy only; the figure is ``tensegrity_sim.analyses.workspace_figures.plot_workspace`` and the
``workspace`` sub-command is ``tensegrity_sim.cli.workspace``.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np

from controllers.errors import ConfigError
from controllers.model.stack import Robot, Stack
from tensegrity_sim.analyses.self_motion import SelfMotion, manifold_stats, reachable
from tensegrity_sim.analyses.stack_self_motion import stack_manifold_stats, stack_reachable
from tensegrity_sim.config.path import CONVENTIONS, RcmPath, pose_from_rcm

__all__ = [
    "RADIAL_SPAN",
    "PathClearance",
    "WorkspaceMap",
    "clearance_to_json",
    "map_to_json",
    "path_clearance",
    "workspace_map",
]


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


def _stats(x: np.ndarray, params: Robot, n_a: int) -> SelfMotion:
    if isinstance(params, Stack):
        return stack_manifold_stats(x, params)
    return manifold_stats(x, params, n_a)


def workspace_map(
    params: Robot,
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
        convention: ``"paper"`` or ``"normal"`` (see ``tensegrity_sim.config.path``).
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
        _stats(pose_from_rcm(np.full_like(phi, r), phi, rcm_t, convention), params, n_a) for r in R0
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


RADIAL_SPAN = 0.06  # [m] largest R0 change scanned by path_clearance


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


def path_clearance(
    path: RcmPath,
    params: Robot,
    step: float = 2e-3,
    n_a: int = 401,
    radial_span: float = RADIAL_SPAN,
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
    stats = _stats(poses, params, n_a)

    def reach_at(idx: np.ndarray, sign: float, offset) -> np.ndarray:
        """Whether the points idx are reachable with R0 moved by sign * offset (R0 > 0)."""
        r = R0[idx] + sign * offset
        valid = r > 0
        ok = np.zeros(len(idx), bool)
        if valid.any():
            x = pose_from_rcm(r[valid], phi[idx][valid], path.rcm, path.convention)
            if isinstance(params, Stack):
                ok[valid] = stack_reachable(x, params)
            else:
                ok[valid] = reachable(x, params, n_a)
        return ok

    def radial(sign: float) -> np.ndarray:
        n = len(R0)
        good = np.zeros(n)  # last reachable offset
        bad = np.full(n, np.inf)  # first unreachable offset
        todo = np.flatnonzero(stats.reachable)
        for k in range(1, round(radial_span / radial_step) + 1):
            if not len(todo):
                break
            d = k * radial_step
            ok = reach_at(todo, sign, d)
            good[todo[ok]] = d
            bad[todo[~ok]] = d
            todo = todo[ok]
        fin = np.flatnonzero(np.isfinite(bad))
        lo, hi = good[fin], bad[fin]
        for _ in range(10):
            mid = 0.5 * (lo + hi)
            ok = reach_at(fin, sign, mid)
            lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
        out = np.where(stats.reachable, np.inf, 0.0)
        out[fin] = 0.5 * (lo + hi)
        return out

    return PathClearance(s, R0, phi, seg, labels, stats, radial(1.0), radial(-1.0))


def clearance_to_json(pc: PathClearance, convention: str) -> dict[str, Any]:
    """The path's clearance as plain JSON data: lengths in mm, angles in degrees, NaN as null.

    Args:
        pc: ``path_clearance`` of the path.
        convention: The path's RCM convention (recorded with the data).
    """
    return {
        "convention": convention,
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
        "closest": pc.closest(),
    }
