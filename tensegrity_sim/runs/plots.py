"""Figures read only from result files (run folders and batch folders), never from memory.

The paper's conventions: k = 0 dotted red, k != 0 solid blue; mm and degrees on the axes.
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

import matplotlib

matplotlib.use("Agg")  # headless: figures are files
import matplotlib.pyplot as plt
import numpy as np

from controllers.errors import ConfigError
from controllers.model import kinematics, robots
from controllers.model.stack import Stack
from tensegrity_sim.config.path import pose_from_rcm
from tensegrity_sim.config.scenario import Scenario, load_scenario
from tensegrity_sim.io.store import atomic_write_bytes
from tensegrity_sim.plant.layout import layout_of
from tensegrity_sim.runs.results import read_timeseries

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "ComparedRun",
    "compare_figures",
    "figure_names",
    "load_runs",
    "register_figure",
    "sweep_figure",
    "variant_style",
]

_EXTRA = ["#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"]


_PAPER_STYLES = {
    "eq13": {"color": "#d62728", "linestyle": ":", "linewidth": 2.0},  # the paper's k = 0
    "eq14": {"color": "#1f77b4", "linestyle": "-", "linewidth": 1.5},  # k = 1e6 with h_a
}


def variant_style(scenario: Scenario, index: int) -> dict[str, Any]:
    """Line style of a variant: the paper's dotted red for Eq. 13 (k = 0), solid blue for
    Eq. 14 with h_a (the law's ``paper_curve()``); other controllers get other colours and
    dashes."""
    paper = _PAPER_STYLES.get(scenario.controller.paper_curve() or "")
    if paper is not None:
        return dict(paper)
    dash = ("--", "-.", (0, (5, 1, 1, 1)))[index % 3]
    return {"color": _EXTRA[index % len(_EXTRA)], "linestyle": dash, "linewidth": 1.4}


def _label(name: str, s: Scenario) -> str:
    """Legend text: the variant's name and its law's ``label()``."""
    return f"{name} ({s.controller.label()})"


def _save(fig, out: Path, stem: str) -> list[Path]:
    paths = []
    for ext in ("png", "svg"):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, dpi=150 if ext == "png" else None, bbox_inches="tight")
        path = out / f"{stem}.{ext}"
        atomic_write_bytes(path, buf.getvalue())
        paths.append(path)
    plt.close(fig)
    return paths


class ComparedRun(NamedTuple):
    """One run of a comparison, as a figure function receives it.

    Attributes:
        name: The variant's name (its folder).
        scenario: Its resolved scenario (``scenario.toml``).
        ts: Its ``timeseries.csv`` by column (SI units).
        style: Its matplotlib line style (``variant_style``).
    """

    name: str
    scenario: Scenario
    ts: dict[str, np.ndarray]
    style: dict[str, Any]


FigureFn = Callable[[Sequence[ComparedRun]], "Figure"]
_FIGURES: dict[str, FigureFn] = {}


def register_figure(stem: str, fn: FigureFn) -> FigureFn:
    """Add a figure to every comparison: ``fn(runs)`` returns a matplotlib Figure, which
    ``compare_figures`` writes as ``<stem>.png`` and ``<stem>.svg`` (in registration order).

    Raises:
        ConfigError: if another function already has that stem.
    """
    if _FIGURES.get(stem, fn) is not fn:
        raise ConfigError(f"figure {stem!r} is already registered (taken: {', '.join(_FIGURES)})")
    _FIGURES[stem] = fn
    return fn


def figure_names() -> tuple[str, ...]:
    """The registered figures' stems, in the order they are written."""
    return tuple(_FIGURES)


def load_runs(batch_dir: str | Path, names: Sequence[str]) -> list[ComparedRun]:
    """The finished runs of a comparison folder, in legend order (unfinished ones left out)."""
    runs = []
    for i, n in enumerate(names):
        d = Path(batch_dir) / n
        if not (d / "timeseries.csv").exists():
            continue
        s = load_scenario(d / "scenario.toml")
        runs.append(ComparedRun(n, s, read_timeseries(d / "timeseries.csv"), variant_style(s, i)))
    return runs


def compare_figures(batch_dir: str | Path, names: Sequence[str]) -> list[Path]:
    """Every registered figure (Fig. 3 top and bottom, actuators, springs, tensions, and any
    plug-in's) for the runs of a comparison, computed from the run folders alone.

    Args:
        batch_dir: Folder holding one run folder per name.
        names: Variant names, in legend order.

    Returns:
        The files written (PNG and SVG of each figure).
    """
    out = Path(batch_dir)
    runs = load_runs(out, names)
    if not runs:
        return []
    files: list[Path] = []
    for stem, fn in _FIGURES.items():
        files += _save(fn(runs), out, stem)
    return files


def _fig_paths(runs: Sequence[ComparedRun]) -> Figure:
    s0 = runs[0].scenario
    path = s0.path
    pts = path.points(5e-4)
    ref = pose_from_rcm(pts[:, 0], pts[:, 1], path.rcm, path.convention)
    fig, ax = plt.subplots(figsize=(6.4, 5.2))
    ax.plot(ref[:, 0] * 1e3, ref[:, 1] * 1e3, color="0.6", lw=5, alpha=0.5, label="reference")
    for name, s, ts, style in runs:
        ax.plot(ts["x"] * 1e3, ts["y"] * 1e3, label=_label(name, s), **style)
    for w in path.waypoints[:-1] if path.waypoints[0].name == path.waypoints[-1].name else \
            path.waypoints:  # fmt: skip
        p = pose_from_rcm(w.R0, w.phi, path.rcm, path.convention)
        ax.annotate(w.name, (p[0] * 1e3, p[1] * 1e3), textcoords="offset points",
                    xytext=(6, -12), fontsize=10, weight="bold")  # fmt: skip
    ax.plot(path.rcm[0] * 1e3, path.rcm[1] * 1e3, "k+", ms=12, mew=2)
    ax.annotate("RCM", (path.rcm[0] * 1e3, path.rcm[1] * 1e3), xytext=(6, 4),
                textcoords="offset points")  # fmt: skip
    for R0 in sorted({w.R0 for w in path.waypoints}):  # tool axes at the waypoints
        for w in path.waypoints:
            if w.R0 == R0:
                p = pose_from_rcm(w.R0, w.phi, path.rcm, path.convention)
                ax.plot([p[0] * 1e3, path.rcm[0] * 1e3], [p[1] * 1e3, path.rcm[1] * 1e3],
                        color="0.85", lw=0.8, zorder=0)  # fmt: skip
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_aspect("equal")
    ax.set_title(f"Cartesian paths of O_m — {s0.name} (convention '{path.convention}')")
    ax.legend(loc="center", fontsize=8)
    ax.grid(alpha=0.3)
    return fig


def _fig_errors(runs: Sequence[ComparedRun]) -> Figure:
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for name, s, ts, style in runs:
        a1.plot(ts["t"], ts["radius_error"] * 1e3, label=_label(name, s), **style)
        a2.plot(ts["t"], np.degrees(ts["angle_error"]), label=_label(name, s), **style)
    _waypoint_lines((a1, a2), runs[0].scenario)
    a1.set_ylabel("radius error [mm]")
    a2.set_ylabel("angle error [deg]")
    a2.set_xlabel("time [s]")
    a1.set_title("Errors on the RCM constraint: |‖O_m − O_RCM‖ − R0*| and |φ − φ*|")
    a1.legend(fontsize=8)
    for a in (a1, a2):
        a.grid(alpha=0.3)
    return fig


def _waypoint_lines(axes, s: Scenario) -> None:
    for t, w in zip(s.path.segment_times, s.path.waypoints, strict=True):
        for a in axes:
            a.axvline(t, color="0.8", lw=0.8, zorder=0)
        axes[0].annotate(w.name, (t, 1), xycoords=("data", "axes fraction"), xytext=(2, -10),
                         textcoords="offset points", fontsize=8, color="0.4")  # fmt: skip


def _fig_actuators(runs: Sequence[ComparedRun]) -> Figure:
    p = runs[0].scenario.params
    names = robots.actuator_names(p)  # a stack: one column of axes per stage
    cols = len(names) // 2
    fig, axes = plt.subplots(2, cols, figsize=(4.5 * cols, 5.5), sharex=True, squeeze=False)
    axes = axes.T if cols > 2 else axes  # a stack's stage k: column k (the paper's: 2 x 2)
    for ax, a, lo, hi in zip(axes.flat, names, p.q_min, p.q_max, strict=True):
        for name, s, ts, style in runs:
            if f"rho_{a}" in ts:  # runs of other robots have other actuators
                ax.plot(ts["t"], ts[f"rho_{a}"] * 1e3, label=_label(name, s), **style)
        for lim in (lo, hi):
            ax.axhline(lim * 1e3, color="k", lw=1, ls="--")
        ax.set_ylabel(f"ρ_{a} [mm]")
        ax.grid(alpha=0.3)
    for ax in axes[1] if cols <= 2 else axes[:, -1]:
        ax.set_xlabel("time [s]")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle("Actuator lengths (measured) and their limits (dashed)")
    return fig


def _stage_springs(p) -> list[tuple[str, tuple[float, float], str]]:
    """Each cross's bottom spring column, its range [m] and a title."""
    if not isinstance(p, Stack):
        r = kinematics.spring_ranges(p)
        return [("spring_b_bottom", r[0], "bar-actuated cross, side s (Eq. 1)"),
                ("spring_c_bottom", r[4], "cable-actuated cross, a = L_A3B3 (Eq. 2)")]  # fmt: skip
    return [(f"spring_stage{k}_bottom", (st.l0, st.l0 + st.delta),
             f"stage {k}: {st.actuation}, side {'a (Eq. 2)' if st.is_cables else 's (Eq. 1)'}")
            for k, st in enumerate(p.stages, start=1)]  # fmt: skip


def _fig_springs(runs: Sequence[ComparedRun]) -> Figure:
    stages = _stage_springs(runs[0].scenario.params)
    n = len(stages)
    fig, axes = plt.subplots(1, n, figsize=(4.5 * n, 3.6), sharex=True, squeeze=False)
    for ax, (spring, (lo, hi), title) in zip(axes[0], stages, strict=True):
        for name, s, ts, style in runs:
            if spring in ts:
                ax.plot(ts["t"], ts[spring] * 1e3, label=_label(name, s), **style)
        ax.axhspan(lo * 1e3, hi * 1e3, color="tab:green", alpha=0.08, label="[l0, l0 + δ]")
        for lim in (lo, hi):
            ax.axhline(lim * 1e3, color="k", lw=1, ls="--")
        ax.set_title(title, fontsize=9)
        ax.set_ylabel("spring length [mm]")
        ax.set_xlabel("time [s]")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    return fig


def _fig_tensions(runs: Sequence[ComparedRun]) -> Figure:
    fig, ax = plt.subplots(figsize=(8, 3.4))
    for name, s, ts, style in runs:
        cables = layout_of(s.params).groups["cable_tension"]
        for k, col in enumerate(cables):
            c = col.removeprefix("tension_")
            ax.plot(ts["t"], ts[col], label=f"{c}: {_label(name, s)}",
                    alpha=1.0 if k % 2 == 0 else 0.5, **style)  # fmt: skip
    ax.axhline(0, color="k", lw=1)
    t_mins = sorted({r.scenario.tension.min_pull for r in runs} - {0.0})
    for t_min in t_mins:  # the scenarios' T_min (tension.min_pull), where set
        ax.axhline(t_min, color="tab:red", lw=1, ls="--", label=f"T_min = {t_min:g} N")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("cable tension [N]")
    ax.set_title("Cable tensions (a cable must stay taut: > 0"
                 + (", and pull at least T_min)" if t_mins else ")"))  # fmt: skip
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    return fig


for _stem, _fn in (("fig3_paths", _fig_paths), ("fig3_errors", _fig_errors),
                   ("actuators", _fig_actuators), ("springs", _fig_springs),
                   ("tensions", _fig_tensions)):  # fmt: skip
    register_figure(_stem, _fn)


def sweep_figure(out_dir: str | Path, rows: Sequence[Mapping[str, Any]], x_key: str,
                 metric: str, other_keys: Sequence[str]) -> list[Path]:  # fmt: skip
    """A metric against one swept key, one line per combination of the other keys.

    A key whose values are not all numbers (a law's name, a gain vector) is placed on a
    categorical axis, one tick per value in the order of the grid.
    """
    numeric = all(_is_number(r.get(x_key)) for r in rows)
    cats: list[str] = []
    for r in rows:
        if not numeric and str(r.get(x_key)) not in cats:
            cats.append(str(r.get(x_key)))
    groups: dict[tuple, list[tuple[float, float]]] = {}
    for r in rows:
        if not _is_number(r.get(metric)):
            continue
        g = tuple(str(r[k]) for k in other_keys)  # str: list values are not hashable
        x = float(r[x_key]) if numeric else float(cats.index(str(r[x_key])))
        groups.setdefault(g, []).append((x, float(r[metric])))
    fig, ax = plt.subplots(figsize=(6.4, 4))
    for g, pts in sorted(groups.items(), key=lambda kv: str(kv[0])):
        pts.sort()
        xs, ys = zip(*pts, strict=True)
        label = ", ".join(f"{k} = {v}" for k, v in zip(other_keys, g, strict=True)) or metric
        ax.plot(xs, ys, "o-", label=label)
    xs_all = [float(r[x_key]) for r in rows if numeric]
    if not numeric:
        ax.set_xticks(range(len(cats)), cats)
    elif xs_all and min(xs_all) > 0 and max(xs_all) / min(xs_all) > 50:
        ax.set_xscale("log")
    elif (
        xs_all
        and min(xs_all) == 0
        and max(xs_all) > 0
        and max(xs_all) / max(min(x for x in xs_all if x > 0), 1e-300) > 50
    ):
        ax.set_xscale("symlog", linthresh=min(x for x in xs_all if x > 0))
    ax.set_xlabel(x_key)
    ax.set_ylabel(metric)
    ax.grid(alpha=0.3)
    if len(groups) > 1:
        ax.legend(fontsize=8)
    ax.set_title(f"{metric} against {x_key}")
    return _save(fig, Path(out_dir), f"sweep_{metric}")


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return "—" if math.isnan(v) else f"{v:.4g}"
    return str(v)
