"""The redundancy study (docs/redundancy-study.md): Eqs. 13/14, energy, global plan, SNS.

Runs the real closed loop (``loop.simulate``: MuJoCo plant, 250 Hz control) on the paper's
path in both RCM conventions, with every controller of ``controllers.redundancy.CONTROLLERS``,
and reduces each run to the same figures: RCM errors, saturation, distance to the actuator
limits, h_a and spring energy along the run, and (SNS) where the task had to be scaled.

Every case is a scenario plus dotted-key overrides (``controller.law``, ``controller.margin``,
``controller.cost``...), run by ``loop.simulate`` exactly as ``tensegrity-sim run`` would.

Command: ``python -m tensegrity_sim.study [--out DIR] [--only NAME ...]`` prints one line per
case and writes ``study.json`` (every figure) and ``study.md`` (the tables of
docs/redundancy-study.md).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from controllers import costs
from tensegrity_sim.runlog import RunLog
from tensegrity_sim.scenario import Scenario, load_scenario

__all__ = ["CASES", "case_scenario", "main", "markdown", "run_case", "run_metrics"]

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper_fig3.toml"
NORMAL = ROOT / "scenarios" / "fig3_normal_tool.toml"


def run_metrics(scenario: Scenario, log: RunLog) -> dict[str, Any]:
    """The study's figures of one run (mm, degrees, J, s), from the loop's log.

    Args:
        scenario: The scenario that was run.
        log: ``runlog.RunLog`` (its controller report and plan summary are included).
    """
    p = scenario.params
    t = log.column("t")
    q = log.group("q")
    sat = log.group("sat") > 0
    lo, hi = np.asarray(p.q_min), np.asarray(p.q_max)
    margin = np.min(np.minimum(q - lo, hi - q), axis=1)
    ha = costs.JointLimitCost(p, scenario.controller.p1, scenario.controller.p2).value(q)
    U = costs.SpringEnergyCost(p).value(q)
    w = np.zeros(len(t))
    d = np.diff(t)
    w[:-1] += 0.5 * d
    w[1:] += 0.5 * d
    rad, ang = log.column("radius_error"), log.column("angle_error")
    axis = log.column("axis_error")
    ten = log.group("cable_tension")
    any_sat = sat.any(axis=1)
    out: dict[str, Any] = {
        "status": log.status,
        "error": log.error,
        "sim_time_s": float(t[-1]) if len(t) else 0.0,
        "wall_time_s": log.wall_time,
        "mean_radius_error_mm": float(rad.mean() * 1e3),
        "max_radius_error_mm": float(rad.max() * 1e3),
        "mean_angle_error_deg": float(np.degrees(ang.mean())),
        "max_angle_error_deg": float(np.degrees(ang.max())),
        "mean_axis_error_deg": float(np.degrees(axis.mean())),
        "max_axis_error_deg": float(np.degrees(axis.max())),
        "saturation_fraction": [float(v) for v in sat.mean(axis=0)],
        "saturation_any_fraction": float(any_sat.mean()),
        "saturation_t_range_s": [float(t[any_sat].min()), float(t[any_sat].max())]
        if any_sat.any()
        else None,
        "min_joint_margin_mm": float(margin.min() * 1e3),
        "t_min_joint_margin_s": float(t[int(np.argmin(margin))]),
        "h_a_integral": float(np.sum(w * ha)),
        "mean_h_a": float(np.sum(w * ha) / (t[-1] - t[0])),
        "mean_spring_energy_J": float(np.sum(w * U) / (t[-1] - t[0])),
        "spring_energy_integral_Js": float(np.sum(w * U)),
        "min_cable_tension_N": float(ten.min()),
        "q0_mm": [float(v * 1e3) for v in log.q0],
    }
    if log.controller_report is not None:
        out["controller_report"] = log.controller_report
    if log.plan is not None:
        out["plan"] = log.plan
    return out


def case_scenario(case: dict[str, Any]) -> Scenario:
    """The scenario of a case: its file with the case's overrides (law, margin, cost, ...)."""
    over = dict(case.get("set", {}))
    if "law" in case:
        over["controller.law"] = case["law"]
    for key in ("margin", "cost", "k_q"):
        if key in case:
            over[f"controller.{key}"] = case[key]
    return load_scenario(case["scenario"], over)


def run_case(case: dict[str, Any]) -> dict[str, Any]:
    """Run one case of ``CASES`` through ``loop.simulate`` and reduce it to its figures."""
    from tensegrity_sim.loop import simulate

    s = case_scenario(case)
    t0 = time.perf_counter()
    log = simulate(s, progress=False)
    m = run_metrics(s, log) | {"wall_time_total_s": time.perf_counter() - t0}
    if s.controller.law == "global_plan":  # distance of the run from its plan
        from tensegrity_sim.plan import plan_scenario

        t1 = time.perf_counter()
        plan = plan_scenario(s)
        m["plan"] = dict(m.get("plan") or {}) | {"wall_time_s": time.perf_counter() - t1}
        qr, t = log.group("q"), log.column("t")
        qp = np.stack([np.interp(t, plan.t, plan.q[:, i]) for i in range(4)], 1)
        m["max_plan_deviation_mm"] = float(np.abs(qr - qp).max() * 1e3)
    if s.controller.law == "sns":
        iv = (log.controller_report or {}).get("infeasible_intervals_s", [])
        m["infeasible_where"] = _merged_intervals(s, iv)
        m["geometric_infeasible_where"] = _geometric_intervals(s, s.controller.margin)
    return m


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
    from tensegrity_sim.workspace import path_clearance

    pc = path_clearance(s.path, s.params, step=1e-3, radial_span=0.0)
    t = s.path.start_time + pc.s / s.path.speed
    bad = ~(pc.stats.best_margin >= margin)
    edges = np.flatnonzero(np.diff(np.r_[0, bad.astype(int), 0]))
    out = []
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        out.append({"t_s": [float(t[a]), float(t[b - 1])], "from": _where(s, float(t[a])),
                    "to": _where(s, float(t[b - 1]))})  # fmt: skip
    return out


K_ENERGY_PAPER = (0.1, 1.0, 10.0, 100.0, 300.0)
"""k for h = U1 + U2 in the paper's units [mm/(N s)] (``units.k_from_paper``: x 1e-3 -> SI).
300 gives the null-space time constant of the paper's k = 1e6 with h_a (about 23 ms): along
the self-motion manifold U'' ~ 140 N/m against h_a'' ~ 44 1/m^2."""

K_SNS_ENERGY_PAPER = 10.0  # [mm/(N s)]: SNS with U1 + U2 (results do not change above ~10)
INFEASIBLE_MARGINS = {"paper": (9e-3, 10e-3), "normal": (5e-3, 6e-3)}  # [m], around the
# best margin the workspace allows on each path (9.4 mm and 5.3 mm): feasible, infeasible


def _cases() -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for tag, scen in (("paper", PAPER), ("normal", NORMAL)):
        ff = {"controller.feedforward": True}
        energy = {"controller.cost": "spring_energy"}
        out[f"{tag}/eq13"] = {"scenario": scen, "set": {"controller.k": 0.0}}
        out[f"{tag}/eq14_h_a"] = {"scenario": scen, "set": {}}
        out[f"{tag}/eq14_h_a_ff"] = {"scenario": scen, "set": ff}
        for k in K_ENERGY_PAPER:
            out[f"{tag}/eq14_energy_k{k:g}"] = {
                "scenario": scen,
                "set": energy | {"controller.k": k},
            }
        out[f"{tag}/sns_h_a"] = {"scenario": scen, "law": "sns", "margin": 1e-3}
        out[f"{tag}/sns_h_a_ff"] = {"scenario": scen, "law": "sns", "margin": 1e-3, "set": ff}
        out[f"{tag}/sns_energy_k{K_SNS_ENERGY_PAPER:g}"] = {
            "scenario": scen,
            "law": "sns",
            "margin": 1e-3,
            "set": energy | {"controller.k": K_SNS_ENERGY_PAPER},
        }
        for m in INFEASIBLE_MARGINS[tag]:
            out[f"{tag}/sns_h_a_margin{m * 1e3:g}"] = {"scenario": scen, "law": "sns", "margin": m}
        m = INFEASIBLE_MARGINS[tag][1]  # the infeasible one, without the lag of Eq. 13's P
        out[f"{tag}/sns_h_a_margin{m * 1e3:g}_ff"] = {
            "scenario": scen,
            "law": "sns",
            "margin": m,
            "set": ff,
        }
        out[f"{tag}/plan_h_a"] = {"scenario": scen, "law": "global_plan", "margin": 0.0}
        out[f"{tag}/plan_h_a_margin2"] = {"scenario": scen, "law": "global_plan", "margin": 2e-3}
        out[f"{tag}/plan_h_a_margin2_ff"] = {
            "scenario": scen,
            "law": "global_plan",
            "margin": 2e-3,
            "set": ff,
        }
        out[f"{tag}/plan_distance"] = {
            "scenario": scen,
            "law": "global_plan",
            "cost": "distance_to_limits",
            "margin": 0.0,
        }
        out[f"{tag}/plan_energy_margin2"] = {
            "scenario": scen,
            "law": "global_plan",
            "cost": "spring_energy",
            "margin": 2e-3,
        }
    return out


CASES: dict[str, dict[str, Any]] = _cases()
"""Every case of the study by name ("<path>/<controller>")."""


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
            sat = ", ".join(f"{100 * v:.2f}" for v in r["saturation_fraction"])
            rep = r.get("controller_report", {})
            scaled = (
                f"{rep['infeasible_ticks']}, {rep['min_scale']:.3f}"
                if "infeasible_ticks" in rep
                else "n/a"
            )
            lines.append(
                f"| {name.split('/', 1)[1]} | {r['mean_radius_error_mm']:.3f} / "
                f"{r['max_radius_error_mm']:.3f} | {r['mean_angle_error_deg']:.4f} / "
                f"{r['max_angle_error_deg']:.3f} | {r['mean_axis_error_deg']:.3f} | {sat} | "
                f"{r['min_joint_margin_mm']:.2f} | {r['h_a_integral']:.3f} | "
                f"{r['mean_spring_energy_J']:.3f} | {r['min_cable_tension_N']:.2f} | {scaled} |"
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


def main(argv: list[str] | None = None) -> int:
    """Run the study's cases, print one line per case and write study.json."""
    ap = argparse.ArgumentParser(prog="python -m tensegrity_sim.study", description=__doc__)
    ap.add_argument("--out", default="results/redundancy-study", help="output folder")
    ap.add_argument("--only", nargs="*", help="case names (default: all)")
    args = ap.parse_args(argv)
    names = args.only or list(CASES)
    results: dict[str, Any] = {}
    for name in names:
        r = run_case(CASES[name])
        results[name] = {"case": CASES[name]} | r
        sat = ", ".join(f"{100 * v:.2f}" for v in r["saturation_fraction"])
        rep = r.get("controller_report", {})
        inf = (
            f"  infeasible {rep['infeasible_ticks']} ticks (min scale {rep['min_scale']:.3f})"
            if "infeasible_ticks" in rep
            else ""
        )
        print(
            f"{name:28s} {r['status']:6s} radius {r['mean_radius_error_mm']:.3f}/"
            f"{r['max_radius_error_mm']:.3f} mm  angle {r['mean_angle_error_deg']:.4f}/"
            f"{r['max_angle_error_deg']:.3f} deg  axis {r['mean_axis_error_deg']:.3f}/"
            f"{r['max_axis_error_deg']:.3f} deg  sat [{sat}] %  margin "
            f"{r['min_joint_margin_mm']:.2f} mm  h_a int {r['h_a_integral']:.2f}  U "
            f"{r['mean_spring_energy_J']:.3f} J{inf}",
            flush=True,
        )
    out = Path(args.out)
    from tensegrity_sim.store import atomic_write_text

    atomic_write_text(out / "study.json", json.dumps(_jsonable(results), indent=2) + "\n")
    atomic_write_text(out / "study.md", markdown(results))
    print(f"wrote {out / 'study.json'} and {out / 'study.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
