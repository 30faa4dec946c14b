"""The redundancy study (docs/redundancy-study.md): Eqs. 13/14, energy, global plan, SNS.

The study's cases are the variants of two scenario files, ``scenarios/redundancy_paper.toml``
and ``scenarios/redundancy_normal.toml`` (the paper's path in both RCM conventions, every
controller and setting as a ``[[compare.variant]]``). They run through the batch runner
(``batch.run_points``: worker processes, resumable: a case whose run folder holds an ``ok``
summary of the same scenario hash is not run again) into ``DIR/<path>/<case>/``, each exactly
as ``tensegrity-sim run`` would, and ``DIR/<path>/`` gets the compare index and table
(``summary.json``, ``summary.md``) as ``tensegrity-sim compare`` writes them.

The study's tables are then written from the run folders alone: every figure of a run is in
its ``summary.json`` (``metrics.summary_metrics``), plus what only the study looks at: for a
global plan, the run's largest distance from its plan (the plan recomputed from the folder's
``scenario.toml``, the run from its ``timeseries.csv``); for SNS, where the task was scaled
(the controller's report) and where no configuration of the workspace keeps the margin.

Command: ``tensegrity-sim study [--out DIR] [--only NAME ...] [--jobs N]`` prints one line per
case and writes ``study.json`` (every figure) and ``study.md`` (the tables of
docs/redundancy-study.md).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from controllers.errors import ConfigError, TensegrityError
from tensegrity_sim.config.scenario import Scenario, load_scenario
from tensegrity_sim.io.store import atomic_write_text
from tensegrity_sim.runs.batch import (
    BatchResult,
    Point,
    run_points,
    variant_points,
    write_batch_index,
)
from tensegrity_sim.runs.health import finished
from tensegrity_sim.runs.results import read_summary, read_timeseries
from tensegrity_sim.runs.tables import summary_markdown

__all__ = [
    "STUDY",
    "case_figures",
    "case_line",
    "markdown",
    "run_study",
    "study",
    "study_points",
    "study_results",
    "write_study",
]

ROOT = Path(__file__).resolve().parents[2]
STUDY = {
    "paper": ROOT / "scenarios" / "redundancy_paper.toml",
    "normal": ROOT / "scenarios" / "redundancy_normal.toml",
}
"""The study's scenario files by path tag; a case is named "<tag>/<variant>"."""
ACT = ("b1", "b2", "c1", "c2")


def study_points(only: Sequence[str] | None = None) -> dict[str, tuple[Scenario, list[Point]]]:
    """The study's cases as batch points, by path tag (validated before anything runs).

    Args:
        only: Case names ("paper/eq13", ...) to keep; None keeps every case.

    Raises:
        ConfigError: for a name that is no case, listing the cases.
    """
    out = {}
    for tag, file in STUDY.items():
        base = load_scenario(file)
        out[tag] = (base, variant_points(base))
    names = [f"{tag}/{p.name}" for tag, (_, pts) in out.items() for p in pts]
    unknown = sorted(set(only or ()) - set(names))
    if unknown:
        raise ConfigError(f"--only {unknown[0]}: no such case; cases: {', '.join(names)}")
    if only is not None:
        keep = set(only)
        out = {tag: (base, [p for p in pts if f"{tag}/{p.name}" in keep])
               for tag, (base, pts) in out.items()}  # fmt: skip
    return {tag: v for tag, v in out.items() if v[1]}


def run_study(
    out: str | Path,
    only: Sequence[str] | None = None,
    *,
    jobs: int | None = None,
    on_event: Callable[[str, str, dict[str, Any] | None], None] | None = None,
) -> dict[str, BatchResult]:
    """Run the study's cases not already done into ``out/<tag>/<case>/`` (batch runner).

    When every case of a path is run, its folder also gets the compare index and table
    (summary.json, summary.md), as ``tensegrity-sim compare`` writes them.

    Args:
        out: The study folder.
        only: Case names to run (default: every case).
        jobs: Worker processes (default: one per core).
        on_event: Called with (event, case name "<tag>/<variant>", summary) for "skip",
            "done" and "error" (``batch.run_points``).

    Returns:
        The batch result of each path tag.
    """
    every = {tag: len(points) for tag, (_, points) in study_points().items()}
    results = {}
    for tag, (base, points) in study_points(only).items():
        folder = Path(out) / tag
        emit = None if on_event is None else (
            lambda event, name, s, tag=tag: on_event(event, f"{tag}/{name}", s)
        )  # fmt: skip
        result = run_points(points, folder, jobs=jobs, on_event=emit)
        if len(points) == every[tag]:  # a partial index would hide the other cases
            index = write_batch_index(folder, "compare", base, points, result)
            atomic_write_text(folder / "summary.md", summary_markdown(index))
        results[tag] = result
    return results


def case_figures(run_dir: str | Path) -> dict[str, Any]:
    """The study's figures of one case, from its run folder (mm, degrees, J, s).

    Args:
        run_dir: The case's run folder (summary.json, scenario.toml, timeseries.csv).

    Returns:
        The run's summary (without the resolved scenario, which is in scenario.toml) plus,
        for ``global_plan``, the plan's wall time and the run's largest distance from the plan,
        and for ``sns``, where the task was scaled and where the margin cannot be kept.
    """
    run_dir = Path(run_dir)
    m = {k: v for k, v in read_summary(run_dir).items() if k != "scenario"}
    s = load_scenario(run_dir / "scenario.toml")
    if m.get("plan"):  # a planned law: distance of the run from its plan
        from tensegrity_sim.preparation.global_plan import plan_scenario

        t1 = time.perf_counter()
        plan = plan_scenario(s)
        m["plan"] = dict(m.get("plan") or {}) | {"wall_time_s": time.perf_counter() - t1}
        ts = read_timeseries(run_dir / "timeseries.csv")
        qr = np.stack([ts[f"rho_{a}"] for a in ACT], 1)
        qp = np.stack([np.interp(ts["t"], plan.t, plan.q[:, i]) for i in range(4)], 1)
        m["max_plan_deviation_mm"] = float(np.abs(qr - qp).max() * 1e3)
    report = m.get("controller_report") or {}
    if "infeasible_intervals_s" in report:  # a hard-limit law: where the task was scaled
        iv = report["infeasible_intervals_s"]
        m["infeasible_where"] = _merged_intervals(s, iv)
        m["geometric_infeasible_where"] = _geometric_intervals(s, s.controller.margin)
    return m


def study_results(out: str | Path, only: Sequence[str] | None = None) -> dict[str, Any]:
    """Every case's figures from the study folder, by case name (in the study's order).

    A case without a finished run folder is left out (``run_study`` reports it missing).
    """
    results: dict[str, Any] = {}
    for tag, (_, points) in study_points(only).items():
        for p in points:
            d = Path(out) / tag / p.name
            try:
                figures = case_figures(d)
            except TensegrityError:  # no summary: the run did not finish
                continue
            file = STUDY[tag]
            file = file.relative_to(ROOT) if file.is_relative_to(ROOT) else file
            case = {"scenario": str(file), "variant": p.name, "set": dict(p.overrides),
                    "run_dir": str(d)}  # fmt: skip
            results[f"{tag}/{p.name}"] = {"case": case} | figures
    return results


def _mean_energy(r: dict[str, Any]) -> float:
    """Time average of U1 + U2 over a run [J]: its integral over the run's time (runs start at
    t = 0). The study's tables show this one; summary.json's ``mean_spring_energy_J`` is the
    mean over the control ticks (it differs by the trapezoid's end weights, < 1e-3 J here)."""
    return r["spring_energy_integral_Js"] / r["sim_time_s"]


def _saturation(r: dict[str, Any]) -> str:
    """The actuators' saturation [% of ticks] as "b1, b2, c1, c2"."""
    return ", ".join(f"{100 * v:.2f}" for v in r["saturation_fraction"])


def _task_scaling(r: dict[str, Any]) -> tuple[int, float] | None:
    """(infeasible ticks, min scale) of a law that scales the task (sns), else None."""
    rep = r.get("controller_report") or {}
    return (rep["infeasible_ticks"], rep["min_scale"]) if "infeasible_ticks" in rep else None


def case_line(name: str, r: dict[str, Any]) -> str:
    """One line of a case's figures (what the study prints per case)."""
    if "mean_radius_error_mm" not in r:
        return f"{name:28s} {r.get('status')!s:8s} {r.get('error') or ''}"
    sat, sc = _saturation(r), _task_scaling(r)
    inf = f"  infeasible {sc[0]} ticks (min scale {sc[1]:.3f})" if sc else ""
    return (
        f"{name:28s} {r['status']:8s} radius {r['mean_radius_error_mm']:.3f}/"
        f"{r['max_radius_error_mm']:.3f} mm  angle {r['mean_angle_error_deg']:.4f}/"
        f"{r['max_angle_error_deg']:.3f} deg  axis {r['mean_axis_error_deg']:.3f}/"
        f"{r['max_axis_error_deg']:.3f} deg  sat [{sat}] %  margin "
        f"{r['min_joint_margin_mm']:.2f} mm  h_a int {r['h_a_integral_s']:.2f}  U "
        f"{_mean_energy(r):.3f} J{inf}"
    )


def _where(s: Scenario, t: float) -> str:
    """'A->B, R0 = 235.0 mm, phi = -24.7 deg' for the reference at time t [s]."""
    ts = s.path.segment_times
    names = [w.name for w in s.path.waypoints]
    i = min(max(int(np.searchsorted(ts, t, side="right")) - 1, 0), len(ts) - 2)
    R0, phi = s.path.polar(t)[:2]
    return f"{names[i]}->{names[i + 1]}, R0 = {R0 * 1e3:.1f} mm, phi = {math.degrees(phi):+.1f} deg"


def _merged_intervals(s: Scenario, intervals: list, gap: float = 0.5) -> list[dict[str, Any]]:
    """Infeasible-tick intervals [s] merged across gaps < ``gap``, with where they are."""
    merged: list[list[float]] = []
    for t0, t1 in intervals:
        if merged and t0 - merged[-1][1] < gap:
            merged[-1][1] = t1
        else:
            merged.append([t0, t1])
    return [{"t_s": [a, b], "from": _where(s, a), "to": _where(s, b)} for a, b in merged]


def _geometric_intervals(s: Scenario, margin: float) -> list[dict[str, Any]]:
    """Where on the path no admissible configuration keeps ``margin`` from every actuator
    limit (workspace.path_clearance, 1 mm steps), as time intervals of the reference."""
    from tensegrity_sim.analyses.workspace import path_clearance

    pc = path_clearance(s.path, s.params, step=1e-3, radial_span=0.0)
    t = s.path.start_time + pc.s / s.path.speed
    bad = ~(pc.stats.best_margin >= margin)
    edges = np.flatnonzero(np.diff(np.r_[0, bad.astype(int), 0]))
    out = []
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        out.append({"t_s": [float(t[a]), float(t[b - 1])], "from": _where(s, float(t[a])),
                    "to": _where(s, float(t[b - 1]))})  # fmt: skip
    return out


def _jsonable(o: Any) -> Any:
    if isinstance(o, dict):
        return {k: _jsonable(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_jsonable(v) for v in o]
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, Path):
        return str(o)
    return o


def markdown(results: dict[str, Any]) -> str:
    """The study's tables (one per path, plus the plans), as Markdown."""
    lines: list[str] = []
    for tag in ("paper", "normal"):
        lines += [
            f"### Path ABCDEA, RCM convention '{tag}'",
            "",
            "| case | radius error mean / max [mm] | angle error mean / max [deg] | axis error "
            "mean [deg] | saturation b1, b2, c1, c2 [%] | min joint margin [mm] | int h_a dt "
            "[s] | mean U1+U2 [J] | min cable tension [N] | task scaled (ticks, min scale) |",
            "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        ]
        for name, r in results.items():
            if not name.startswith(tag + "/"):
                continue
            sat, sc = _saturation(r), _task_scaling(r)
            scaled = f"{sc[0]}, {sc[1]:.3f}" if sc else "n/a"
            lines.append(
                f"| {name.split('/', 1)[1]} | {r['mean_radius_error_mm']:.3f} / "
                f"{r['max_radius_error_mm']:.3f} | {r['mean_angle_error_deg']:.4f} / "
                f"{r['max_angle_error_deg']:.3f} | {r['mean_axis_error_deg']:.3f} | {sat} | "
                f"{r['min_joint_margin_mm']:.2f} | {r['h_a_integral_s']:.3f} | "
                f"{_mean_energy(r):.3f} | {r['min_cable_tension_N']:.2f} | {scaled} |"
            )
        lines.append("")
    lines += [
        "### Plans (offline, 0.1 s samples)",
        "",
        "| case | cost | integral of h dt (plan) | pointwise optimum | plan min margin [mm] | "
        "max self-motion speed [mm/s] | max joint speed [mm/s] | plan wall time [s] | run's "
        "max deviation from plan [mm] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, r in results.items():
        pl = r.get("plan")
        if pl is None:
            continue
        lines.append(
            f"| {name} | {pl['cost']} | {pl['cost_integral']:.4f} | "
            f"{pl['pointwise_integral']:.4f} | {pl['min_joint_margin_mm']:.3f} | "
            f"{pl['max_self_motion_speed_mm_s']:.2f} | {pl['max_joint_speed_mm_s']:.2f} | "
            f"{pl['wall_time_s']:.2f} | {r['max_plan_deviation_mm']:.2f} |"
        )
    lines += [
        "",
        "### Where the task is infeasible (SNS, intervals merged across gaps < 0.5 s)",
        "",
        "| case | task scaled by the controller (reference time: place) | workspace: no "
        "configuration keeps the margin (reference time: place) |",
        "| --- | --- | --- |",
    ]

    def fmt(ivs: list[dict[str, Any]]) -> str:
        if not ivs:
            return "nowhere"
        return "; ".join(
            f"{iv['t_s'][0]:.1f}-{iv['t_s'][1]:.1f} s: {iv['from']} to {iv['to']}" for iv in ivs
        )

    for name, r in results.items():
        if "infeasible_where" in r:
            lines.append(
                f"| {name} | {fmt(r['infeasible_where'])} | "
                f"{fmt(r['geometric_infeasible_where'])} |"
            )
    return "\n".join(lines) + "\n"


def write_study(out: str | Path, results: dict[str, Any]) -> tuple[Path, Path]:
    """Write ``out/study.json`` (every figure) and ``out/study.md`` (the tables)."""
    out = Path(out)
    atomic_write_text(out / "study.json", json.dumps(_jsonable(results), indent=2) + "\n")
    atomic_write_text(out / "study.md", markdown(results))
    return out / "study.json", out / "study.md"


def study(out: str | Path, only: Sequence[str] | None = None, jobs: int | None = None) -> int:
    """The study's command: run what is missing (printing each case as it finishes), then
    write study.json and study.md from the run folders.

    Args:
        out: The study folder (rerunning into it redoes only what is missing or changed).
        only: Case names to run and tabulate (default: every case).
        jobs: Worker processes (default: one per core).

    Returns:
        The exit status: 0 when every case finished (``ok`` or ``warnings``), 1 otherwise.
    """

    def on_event(event: str, name: str, s: dict[str, Any] | None) -> None:
        if event == "error":
            print(f"{name:28s} ERROR {s['error'] if s else ''}", flush=True)
        else:  # "done", or "skip": already done (same scenario hash), kept
            print(case_line(name, s or {}) + ("  (kept)" if event == "skip" else ""), flush=True)

    batches = run_study(out, only, jobs=jobs, on_event=on_event)
    results = study_results(out, only)
    json_path, md_path = write_study(out, results)
    print(f"wrote {json_path} and {md_path}")
    incomplete = [f"{tag}/{n}" for tag, b in batches.items() for n in [*b.missing, *b.errors]]
    if incomplete:
        print(f"not finished (rerun the same command to do only these): {', '.join(incomplete)}")
    ok = all(finished(r.get("status")) for r in results.values())
    return 0 if ok and not incomplete else 1
