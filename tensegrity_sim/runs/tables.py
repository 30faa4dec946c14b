"""Tables of a batch: the summary metrics by name, ``summary.md`` and ``sweep.csv``.

Read from a batch's index (``summary.json``) only, so every table can be recomputed from the
files a batch wrote.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from typing import Any

from tensegrity_sim.runs.health import finished

__all__ = [
    "METRICS",
    "PLOT_METRICS",
    "TENSION_METRICS",
    "flat_metrics",
    "rows_csv",
    "summary_markdown",
    "sweep_rows",
    "tension_metrics",
]

METRICS = (
    ("mean_radius_error_mm", "mean radius error [mm]"),
    ("max_radius_error_mm", "max radius error [mm]"),
    ("mean_angle_error_deg", "mean angle error [deg]"),
    ("max_angle_error_deg", "max angle error [deg]"),
    ("mean_axis_error_deg", "mean tool-axis error [deg]"),
    ("min_cable_tension_N", "min cable tension [N]"),
    ("min_cable_tension_after_1s_N", "min cable tension after 1 s [N]"),
    ("mean_dynamic_deviation_mm", "mean dynamic deviation |x - forward(q)| [mm]"),
    ("max_dynamic_deviation_mm", "max dynamic deviation [mm]"),
    ("min_joint_margin_mm", "min distance to a joint limit [mm]"),
    ("mean_h_a", "mean h_a (Eq. 15)"),
    ("mean_spring_energy_J", "mean spring energy U1 + U2 [J]"),
)


def tension_metrics(cables: Sequence[str] = ("c1", "c2")) -> tuple[tuple[str, str], ...]:
    """The rows on the cables' pulls, (key, label), per cable of the robot (the paper's c1,
    c2; a stack's indexed names), in the order summary.md shows them."""
    return (
        ("min_pull_setting_N", "T_min (tension.min_pull) [N]"),
        *((f"min_pull_after_1s_{c}_N", f"min pull {c} after 1 s [N]") for c in cables),
        ("tension_margin_N", "tension margin: min pull after 1 s - T_min [N]"),
        *((f"time_below_min_pull_{c}_s", f"time {c} below T_min (slack if T_min = 0) [s]")
          for c in cables),
        ("qp_infeasible_ticks", "tension_qp: task infeasible, least-violating [ticks]"),
        ("qp_pull_relaxed_ticks", "tension_qp: pulls relaxed [ticks]"),
        ("qp_fallback_ticks", "tension_qp: solver fallback [ticks]"),
    )  # fmt: skip


TENSION_METRICS = tension_metrics()
"""The rows on the cables' pulls (summary.md shows them after the saturation rows)."""

PLOT_METRICS = (
    *(k for k, _ in METRICS),
    *(k for k, _ in TENSION_METRICS),
    *(f"saturation_{a}" for a in ("b1", "b2", "c1", "c2")),
    "spring_violation_fraction",
    "task_infeasible_fraction",
    "sim_time_s",
    "wall_time_s",
    "real_time_factor",
)
"""The numeric columns of ``flat_metrics`` (what ``sweep --metric`` may plot)."""


def actuator_names(summary: Mapping[str, Any]) -> tuple[str, ...]:
    """The actuators of a run summary's robot: b1, b2, c1, c2 (the paper's), or a stack's
    ``stage<k>_bar_<i>`` / ``stage<k>_cable_<i>`` (its summary's ``actuators``)."""
    return tuple(summary.get("actuators") or ("b1", "b2", "c1", "c2"))


def flat_metrics(summary: Mapping[str, Any]) -> dict[str, Any]:
    """The scalar metrics of a run summary, saturation and spring violations flattened."""
    row: dict[str, Any] = {"status": summary.get("status")}
    for k, _ in METRICS:
        row[k] = summary.get(k)
    names = actuator_names(summary)
    for a, v in zip(names, summary.get("saturation_fraction") or [None] * len(names),
                    strict=True):  # fmt: skip
        row[f"saturation_{a}"] = v
    if len(names) != 4:  # a stack: also any actuator (stacks of different N compare on it)
        row["saturation_any"] = summary.get("saturation_any_fraction")
    row["spring_violation_fraction"] = (summary.get("spring_range_violations") or {}).get(
        "any_fraction"
    )
    report = summary.get("controller_report") or {}
    row["task_infeasible_fraction"] = report.get("infeasible_fraction")
    row |= _tension_row(summary, report)
    for k in ("sim_time_s", "wall_time_s", "real_time_factor"):
        row[k] = summary.get(k)
    return row


def _tension_row(summary: Mapping[str, Any], report: Mapping[str, Any]) -> dict[str, Any]:
    """The ``TENSION_METRICS`` of a run summary (None where a run lacks them)."""
    after = summary.get("cable_min_pull_after_1s_N") or {}
    below = summary.get("cable_time_below_min_pull_s") or {}
    margins = [v for v in (summary.get("tension_margin_N") or {}).values() if v is not None]
    qp = "qp_ticks" in report  # a tension_qp run's report
    cables = tuple(after) or ("c1", "c2")  # the robot's cables (a stack's indexed names)
    return {
        "min_pull_setting_N": summary.get("min_pull_setting_N"),
        **{f"min_pull_after_1s_{c}_N": after.get(c) for c in cables},
        "tension_margin_N": min(margins) if margins else None,
        **{f"time_below_min_pull_{c}_s": below.get(c) for c in cables},
        **{f"qp_{k}": report.get(f"{k}") if qp else None
           for k in ("infeasible_ticks", "pull_relaxed_ticks", "fallback_ticks")},
    }  # fmt: skip


def _cell(v: Any, pct: bool = False) -> str:
    if v is None:
        return "—"
    if pct:
        return f"{100 * v:.2f} %"
    # + 0.0 turns -0.0 (a slack cable's pull, minus a servo force of 0) into 0
    return f"{v + 0.0:.4g}" if isinstance(v, float) else str(v)


def summary_markdown(index: Mapping[str, Any]) -> str:
    """The comparison as a Markdown table, side by side with the published figures."""
    names = index["variants"]
    runs, pub = index["runs"], index.get("published", {})
    head = ["metric"]
    for n in names:
        head.append(f"{n} (ours)")
        if n in pub:
            head.append(f"{n} (paper)")
    lines = [f"# Comparison: {index['scenario']}", "",
             "| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]  # fmt: skip
    rows = [(k, label, False) for k, label in METRICS]
    flat = {n: flat_metrics(runs[n]) for n in names if n in runs}
    acts = list(dict.fromkeys(a for n in names if n in runs for a in actuator_names(runs[n])))
    if not acts:
        acts = ["b1", "b2", "c1", "c2"]
    rows += [(f"saturation_{a}", f"saturation {a} [% of ticks]", True) for a in acts]
    if any("saturation_any" in f for f in flat.values()):
        rows += [("saturation_any", "saturation of any actuator [% of ticks]", True)]
    pulls = [runs[n].get("cable_min_pull_after_1s_N") or {} for n in names if n in runs]
    cables = list(dict.fromkeys(c for p in pulls for c in p))  # the robots' cables, in order
    rows += [(k, label, False) for k, label in tension_metrics(cables or ("c1", "c2"))]
    rows += [("spring_violation_fraction", "spring-range violations [% of ticks]", True),
             ("task_infeasible_fraction", "task infeasible, scaled (sns) [% of ticks]", True),
             ("status", "status", False), ("wall_time_s", "wall time [s]", False)]  # fmt: skip
    # the QP's rows only where some run is a QP law's (no rows of dashes elsewhere)
    rows = [r for r in rows if not r[0].startswith("qp_")
            or any(f.get(r[0]) is not None for f in flat.values())]  # fmt: skip
    for key, label, pct in rows:
        cells = [label]
        for n in names:
            cells.append(_cell(flat[n].get(key), pct) if n in flat else "missing")
            if n in pub:
                cells.append(_cell(pub[n].get(key)) if key in pub[n] else "")
        lines.append("| " + " | ".join(cells) + " |")
    if index.get("errors"):
        lines += ["", "Errors:"] + [f"- {k}: {v}" for k, v in index["errors"].items()]
    if index.get("missing"):
        lines += [
            "",
            "Missing (rerun the same command to complete): " + ", ".join(index["missing"]),
        ]
    failed = [n for n in names if n in runs and not finished(runs[n].get("status"))]
    for n in failed:
        lines.append(f"- {n}: {runs[n].get('status')}: {runs[n].get('error')}")
    warned = [(n, w) for n in names if n in runs for w in runs[n].get("warnings") or ()]
    if warned:
        lines += ["", "Warnings (the run finished, but):"] + [f"- {n}: {w}" for n, w in warned]
    return "\n".join(lines) + "\n"


def sweep_rows(index: Mapping[str, Any], grid_keys: Sequence[str]) -> list[dict[str, Any]]:
    """One row per sweep point: the grid values and every scalar metric."""
    rows = []
    for n in index["variants"]:
        row: dict[str, Any] = {"point": n}
        row |= {k: index["overrides"][n].get(k) for k in grid_keys}
        if n in index["runs"]:
            row |= flat_metrics(index["runs"][n])
        else:
            row["status"] = "error" if n in index.get("errors", {}) else "missing"
        rows.append(row)
    return rows


def rows_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    """CSV text of dict rows (union of keys, first-seen order; empty cells for missing)."""

    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in keys})
    return buf.getvalue()
