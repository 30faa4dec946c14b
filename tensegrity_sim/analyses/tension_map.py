"""Where some self-motion keeps every cable pulling at least T_min: about the RCM and on a path.

Builds on ``controllers.model.feasible`` (at each pose, the largest min(c1, c2) over the
admissible self-motion: the joints within their strokes, the springs in their ranges), with the
scenario's gravity and loads when it has any (then on the loaded equilibrium, which costs about
1.5 s a pose: coarser grids):

* ``tension_map``: the best min pull over a grid of (R0, phi); the tension-feasible region is
  where it is >= ``tension.min_pull``;
* ``path_tension``: the same along the scenario's path, with the feasible intervals of the
  self-motion at T_min at each point and the least of them per segment (which goals are
  feasible at all: docs/tension-study.md);
* ``plot_tension``: the map as a figure with the path and the T_min contour.

On a stack of crosses (a (2N - 3)-dimensional self-motion) both are sampled, seeded
(``controllers.laws.stack_feasible``, the scenario's seed): the best least pull found (a lower
bound) and the share of the sampled admissible self-motion that holds T_min, per pose, every
10 mm along the path.

The ``workspace`` sub-command writes them beside the workspace map.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from controllers.laws.stack_feasible import SAMPLES, sample_self_motion
from controllers.model.feasible import SelfMotionModel, best_min_pulls, feasible_along
from controllers.model.stack import Stack
from tensegrity_sim.analyses.workspace import _nan_to_none
from tensegrity_sim.config.path import pose_from_rcm

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from tensegrity_sim.config.scenario import Scenario

__all__ = [
    "LOADED_N_A",
    "PathTension",
    "TensionMap",
    "path_tension",
    "path_tension_to_json",
    "plot_tension",
    "tension_map",
    "tension_map_to_json",
]

LOADED_N_A = 11
"""Values of a per pose on the loaded equilibrium (then golden-section refinement)."""
STACK_STEP = 1e-2
"""[m] of path between a stack's sampled points."""


def _sampled(scenario: Scenario, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A stack's sampled best least pull [N] and feasible share [-] at each pose of X, shape
    (P, 3) (``sample_self_motion``, warm-started pose to pose; seeded by the scenario)."""
    best, share, hint = np.full(len(X), -np.inf), np.zeros(len(X)), None
    t = scenario.tension
    for i, x in enumerate(X):
        r = sample_self_motion(x, scenario.params, t.min_pull, t.max_pull, seed=scenario.seed,
                               q_hint=hint)  # fmt: skip
        best[i], share[i] = r.best_min_pull, r.fraction_feasible
        hint = r.q_best if np.isfinite(r.best_min_pull) else hint
    return best, share


def _model(scenario: Scenario, springs: bool = True) -> SelfMotionModel:
    if scenario.has_load():
        return SelfMotionModel(scenario.params, scenario.load(), scenario.mass_model(), springs)
    return SelfMotionModel(scenario.params)


class TensionMap(NamedTuple):
    """The best min pull over (R0, phi) about the RCM, [i, j] for (R0[i], phi[j]).

    Attributes:
        R0: Tool distances [m], shape (n_R0,).
        phi: Orientations [rad], shape (n_phi,).
        best_pull: max over the admissible self-motion of min(c1, c2) [N] (-inf: unreachable).
        min_pull: T_min [N] of the scenario.
        loaded: Whether the loaded equilibrium was used.
        share: A stack's sampled share of the admissible self-motion holding T_min [-], same
            shape as best_pull (None: the exact one-dimensional map).
    """

    R0: np.ndarray
    phi: np.ndarray
    best_pull: np.ndarray
    min_pull: float
    loaded: bool
    share: np.ndarray | None = None

    @property
    def fraction_feasible(self) -> float:
        """Fraction of the grid's poses where some self-motion holds T_min [-]."""
        return float(np.mean(self.best_pull >= self.min_pull))


def tension_map(scenario: Scenario, R0: np.ndarray, phi: np.ndarray,
                n_a: int | None = None) -> TensionMap:  # fmt: skip
    """The best min pull on the grid R0 x phi [m, rad] with the scenario's robot, RCM,
    convention and loads (one R0 row at a time)."""
    stack = isinstance(scenario.params, Stack)
    model = None if stack else _model(scenario)
    n = n_a or (LOADED_N_A if model and model.loaded else 401)
    path = scenario.path
    rows, shares = [], []
    for r in np.asarray(R0, dtype=float):
        X = np.atleast_2d(pose_from_rcm(np.full(len(phi), r), np.asarray(phi), path.rcm,
                                        path.convention))  # fmt: skip
        if stack:
            best, share = _sampled(scenario, X)
            rows.append(best)
            shares.append(share)
        else:
            rows.append(best_min_pulls(X, scenario.params, model, n, ends=not model.loaded).pull)
    return TensionMap(np.asarray(R0, float), np.asarray(phi, float), np.stack(rows),
                      scenario.tension.min_pull, bool(model and model.loaded),
                      np.stack(shares) if stack else None)  # fmt: skip


class PathTension(NamedTuple):
    """The tension-feasible self-motion along a path.

    Attributes:
        R0: Tool distance of each point [m], shape (n,).
        phi: Orientation of each point [rad], shape (n,).
        segment: The segment of each point ("A->B").
        best_pull: The best min pull at each point [N], shape (n,).
        intervals: The feasible intervals of a at T_min at each point [m].
        min_pull: T_min [N].
        loaded: Whether the loaded equilibrium was used.
        share: A stack's sampled share of the admissible self-motion holding T_min at each
            point [-] (None: the exact intervals; a stack's intervals are empty).
    """

    R0: np.ndarray
    phi: np.ndarray
    segment: tuple[str, ...]
    best_pull: np.ndarray
    intervals: tuple[tuple[tuple[float, float], ...], ...]
    min_pull: float
    loaded: bool
    share: np.ndarray | None = None

    def worst(self) -> dict[str, Any]:
        """The point with the least best min pull (the largest T_min the path admits) and the
        first point where T_min is not feasible (None when it is everywhere)."""
        i = int(np.argmin(self.best_pull))
        bad = np.flatnonzero(~(self.best_pull >= self.min_pull))
        first = None if not len(bad) else _point(self, int(bad[0]))
        return {"largest_feasible_min_pull_N": _finite(self.best_pull[i]),
                "at": _point(self, i), "first_infeasible": first}  # fmt: skip

    def by_segment(self) -> dict[str, dict[str, Any]]:
        """Per segment, the least best min pull and where."""
        out = {}
        for seg in dict.fromkeys(self.segment):
            idx = [i for i, s in enumerate(self.segment) if s == seg]
            i = idx[int(np.argmin(self.best_pull[idx]))]
            out[seg] = {"best_min_pull_N": _finite(self.best_pull[i]), **_point(self, i)}
        return out


def _finite(v: float) -> float | None:
    """v as a float, None when not finite (no admissible self-motion: JSON has no -inf)."""
    return float(v) if np.isfinite(v) else None


def _point(pt: PathTension, i: int) -> dict[str, Any]:
    return {"R0_mm": float(pt.R0[i] * 1e3), "phi_deg": float(math.degrees(pt.phi[i])),
            "segment": pt.segment[i]}  # fmt: skip


def path_tension(scenario: Scenario, step: float | None = None,
                 springs: bool = True) -> PathTension:  # fmt: skip
    """The tension-feasible self-motion every ``step`` [m] of the scenario's path (2 mm free,
    20 mm loaded, 10 mm sampled on a stack by default); ``springs`` False: under a load, the
    springs' ranges set aside (only the strokes and a stable equilibrium)."""
    stack = isinstance(scenario.params, Stack)
    model = None if stack else _model(scenario, springs)
    step = step or (STACK_STEP if stack else 2e-2 if model.loaded else 2e-3)
    path, ws = scenario.path, scenario.path.waypoints
    names = [w.name or f"W{i}" for i, w in enumerate(ws)]
    R0, phi, seg = [], [], []
    for i, (a, b) in enumerate(itertools.pairwise(ws)):
        length = abs(b.R0 - a.R0) + a.R0 * abs(b.phi - a.phi)
        for f in np.linspace(0, 1, max(2, math.ceil(length / step) + 1))[:-1]:
            R0.append(a.R0 + f * (b.R0 - a.R0))
            phi.append(a.phi + f * (b.phi - a.phi))
            seg.append(f"{names[i]}->{names[i + 1]}")
    R0, phi = np.array(R0), np.array(phi)
    X = np.atleast_2d(pose_from_rcm(R0, phi, path.rcm, path.convention))
    t = scenario.tension
    if stack:
        best, share = _sampled(scenario, X)
        return PathTension(R0, phi, tuple(seg), best, tuple(() for _ in R0), t.min_pull,
                           False, share)  # fmt: skip
    n = LOADED_N_A if model.loaded else None
    if model.loaded:  # intervals would cost minutes: the best pull only
        best = best_min_pulls(X, scenario.params, model, n, ends=False).pull
        intervals: tuple = tuple(() for _ in R0)
    else:
        res = feasible_along(X, scenario.params, t.min_pull, t.max_pull, model, n)
        best = np.array([r.best_min_pull for r in res])
        intervals = tuple(r.intervals for r in res)
    return PathTension(R0, phi, tuple(seg), best, intervals, t.min_pull, model.loaded)


def tension_map_to_json(m: TensionMap) -> dict[str, Any]:
    """The map as plain JSON data (mm, degrees, N; -inf and NaN as null)."""
    return {"R0_mm": _nan_to_none(m.R0, 1e3), "phi_deg": _nan_to_none(np.degrees(m.phi)),
            "index": "[i][j] for (R0_mm[i], phi_deg[j])", "loaded_model": m.loaded,
            "min_pull_N": m.min_pull, "fraction_feasible": m.fraction_feasible,
            "best_min_pull_N": _nan_to_none(m.best_pull, 1.0, 4), **_sampling(m.share)}  # fmt: skip


def _sampling(share: np.ndarray | None) -> dict[str, Any]:
    """A stack's sampling fields (none for the exact one-dimensional map)."""
    if share is None:
        return {}
    return {"sampled": {"draws_per_pose": SAMPLES, "module": "controllers.laws.stack_feasible",
                        "best_min_pull": "the best found: a lower bound"},
            "share_feasible": _nan_to_none(share, 1.0, 4)}  # fmt: skip


def path_tension_to_json(pt: PathTension) -> dict[str, Any]:
    """The path's tension feasibility as plain JSON data (mm, degrees, N)."""
    return {"R0_mm": _nan_to_none(pt.R0, 1e3, 4), "phi_deg": _nan_to_none(np.degrees(pt.phi)),
            "segment": list(pt.segment), "best_min_pull_N": _nan_to_none(pt.best_pull, 1.0, 4),
            "feasible_a_mm": [[[a * 1e3, b * 1e3] for a, b in iv] for iv in pt.intervals],
            "loaded_model": pt.loaded, "min_pull_N": pt.min_pull, "worst": pt.worst(),
            "by_segment": pt.by_segment(), **_sampling(pt.share)}  # fmt: skip


def plot_tension(m: TensionMap, path_pt: PathTension | None, out: Sequence[str | Path],
                 title: str) -> Figure:  # fmt: skip
    """The best min pull about the RCM [N] with the T_min contour and the path, written to
    ``out`` (.png, .svg)."""
    import matplotlib.pyplot as plt

    from tensegrity_sim.analyses.workspace_figures import _save_figure

    fig, ax = plt.subplots(figsize=(7, 4.6))
    P, R = np.degrees(m.phi), m.R0 * 1e3
    val = np.where(np.isfinite(m.best_pull), m.best_pull, np.nan)
    im = ax.pcolormesh(P, R, val, shading="auto", cmap="viridis")
    fig.colorbar(im, ax=ax, label="best min cable pull over the self-motion [N]")
    if np.nanmax(val) > m.min_pull > 0 and len(R) > 1 and len(P) > 1:
        ax.contour(P, R, np.nan_to_num(val, nan=-1.0), levels=[m.min_pull], colors="tab:red")
        ax.plot([], [], color="tab:red", label=f"T_min = {m.min_pull:g} N")
    if path_pt is not None:
        ax.plot(np.degrees(path_pt.phi), path_pt.R0 * 1e3, "w-", lw=1.5, label="path")
        w = path_pt.worst()["at"]
        ax.plot(w["phi_deg"], w["R0_mm"], "r*", ms=10, label="least best pull on the path")
    ax.set_xlabel("phi [deg]")
    ax.set_ylabel("R0 [mm]")
    ax.set_title(title + (" (loaded model)" if m.loaded else ""), fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    for f in out:
        _save_figure(fig, f)
    return fig
