"""The integration study's tables (``physics.md``) and Pareto figures, from its case files.

``write_report(DIR)`` reads the ``DIR/<case>.json`` files present
(``tensegrity_sim.analyses.physics_study``) and writes ``DIR/physics.md`` (one table per
case) and ``DIR/pareto-<case>.png`` (each setting's error against its CPU cost per simulated
second, one line per integrator through its steps, the named settings marked).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from tensegrity_sim.config.physics import NAMED
from tensegrity_sim.io.store import atomic_write_text

__all__ = ["PARETO", "markdown", "write_report"]

Row = dict[str, Any]


def _f(v: Any, fmt: str = ".3g", scale: float = 1.0) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    return format(v * scale, fmt)


def _load(folder: Path) -> dict[str, list[Row]]:
    return {p.stem: json.loads(p.read_text()) for p in sorted(folder.glob("*.json"))}


def _table(head: list[str], rows: list[list[str]]) -> list[str]:
    return ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head),
            *("| " + " | ".join(r) + " |" for r in rows), ""]  # fmt: skip


def _name(r: Row) -> str:
    return f"{r['label']} (**{r['name']}**)" if r.get("name") else r["label"]


def _modes(rows: list[Row]) -> list[str]:
    return _table(
        ["setting", "slow modes at q [%]", f"max over {rows[0]['configurations']} [%]",
         "spurious slow modes", "spectral radius", "failure"],
        [[_name(r), _f(r["error_at_q"], ".3f", 100), _f(r["error_max"], ".3f", 100),
          str(r["spurious"]), _f(r["radius_max"], ".6f"), r["failure"][:60]] for r in rows],
    )  # fmt: skip


def _stability(rows: list[Row]) -> list[str]:
    out = _table(["setting", "stable", "unstable configurations", "spectral radius",
                  "first failure"],
                 [[_name(r), "yes" if r["stable"] else "**no**", f"{r['unstable']} of "
                   f"{r['configurations']}", _f(r["radius_max"], ".6f"), r["failure"][:70]]
                  for r in rows])  # fmt: skip
    best: dict[str, float] = {}
    for r in rows:
        if r["stable"]:
            best[r["integrator"]] = max(best.get(r["integrator"], 0.0), r["timestep"])
    return out + _table(["integrator", "largest stable step [ms]"],
                        [[k, _f(v, ".4g", 1e3)] for k, v in best.items()])  # fmt: skip


def _cost(rows: list[Row]) -> list[str]:
    base = next((r for r in rows if r["label"] == "implicitfast 0.5 ms"), rows[0])
    return _table(["setting", "µs per step", "ms CPU per simulated s", "× implicitfast 0.5 ms"],
                  [[_name(r), _f(r["us_per_step"], ".2f"), _f(r["ms_per_simulated_s"], ".2f"),
                    _f(r["ms_per_simulated_s"] / base["ms_per_simulated_s"], ".3f")]
                   for r in rows])  # fmt: skip


def _statics(rows: list[Row]) -> list[str]:
    return _table(["setting", "validate [µm]", "[mdeg]", "validate --gravity [µm]", "[mdeg]",
                   "pass"],
                  [[_name(r), _f(r["position_um"], ".3f"), _f(r["angle_mdeg"], ".3f"),
                    _f(r["gravity_position_um"], ".3f"), _f(r["gravity_angle_mdeg"], ".3f"),
                    "yes" if r["passed"] and r["gravity_passed"] else "**no**"]
                   for r in rows])  # fmt: skip


def _solver(rows: list[Row]) -> list[str]:
    return _table(["setting", "slow modes at q [%]", "validate [µm]", "validate --gravity [µm]",
                   "µs per step"],
                  [[_name(r), _f(r["error_at_q"], ".3f", 100), _f(r["position_um"], ".3f"),
                    _f(r["gravity_position_um"], ".3f"), _f(r["us_per_step"], ".2f")]
                   for r in rows])  # fmt: skip


def _sources(rows: list[Row]) -> list[str]:
    return _table(["what changed", "validate's largest pose error [µm]",
                   "largest closure violation [µm]", "servo deflection [mm]"],
                  [[r["source"], _f(r["position_um"], ".3f"), _f(r["closure_um"], ".3f"),
                    _f(r["tracking_mm"], ".3f")] for r in rows])  # fmt: skip


def _rel(r: Row, k: str) -> str:
    v = (r.get("relative") or {}).get(k)
    return "" if v is None else f" ({100 * v:+.2f} %)"


def _runs(rows: list[Row]) -> list[str]:
    cols = []
    for r in rows:
        if r.get("status") == "refused":
            cols.append([_name(r), r["variant"], "refused", *[""] * 6])
            continue
        cols.append([
            f"{r['case']}: {_name(r)}" if "case" in r else _name(r), r["variant"], r["status"],
            _f(r.get("mean_radius_error_mm"), ".4f") + _rel(r, "mean_radius_error_mm"),
            _f(r.get("mean_angle_error_deg"), ".4f") + _rel(r, "mean_angle_error_deg"),
            _f(r.get("min_cable_tension_N"), ".3f"),
            _f(r.get("saturation_any_fraction"), ".2f", 100),
            _f(r.get("deviation_max_mm"), ".2e"), _f(r.get("cpu_s_per_simulated_s"), ".4f"),
        ])  # fmt: skip
    return _table(
        [
            "setting",
            "variant",
            "status",
            "mean radius error [mm]",
            "mean angle error [deg]",
            "min pull [N]",
            "saturated [%]",
            "max deviation from the reference [mm]",
            "CPU s per simulated s",
        ],
        cols,
    )


TABLES: dict[str, Callable[[list[Row]], list[str]]] = {
    "modes": _modes, "stability": _stability, "cost": _cost, "solver": _solver,
    "statics": _statics, "statics_sources": _sources, "fig3": _runs, "fast": _runs,
    "gravity": _runs, "tissue": _runs, "finalists": _runs,
}  # fmt: skip


def _worst_by_label(rows: list[Row], error: Callable[[Row], float | None]) -> dict[str, Any]:
    """Per setting, its worst variant's error ("failed" for a run that did not finish, "—"
    for a refused one)."""
    out: dict[str, Any] = {}
    for r in rows:
        status = r.get("status", "ok")
        e = "—" if status == "refused" else error(r) if status in ("ok", "warnings") else "failed"
        prev = out.get(r["label"])
        if prev is None or isinstance(e, str) or (isinstance(prev, float) and e > prev):
            out[r["label"]] = e
    return out


_OVERVIEW = {
    "modes": "slow modes, worst [%]",
    "fig3": "Fig. 3 means, worst change [%]",
    "fast": "50 mm/s: deviation [mm]",
    "gravity": "payload: deviation [mm]",
    "tissue": "tissue: deviation [mm]",
    "statics": "validate [µm]",
}
"""The overview's error columns: case -> header."""


def overview(cases: dict[str, list[Row]]) -> list[str]:
    """One row per setting of the cost case: stable, CPU, every case's worst error."""
    if not cases.get("cost"):
        return []
    names = [name for name in _OVERVIEW if cases.get(name)]
    errs = {name: _worst_by_label(cases[name], PARETO[name][1]) for name in names}
    stable = {r["label"]: r["stable"] for r in cases.get("stability", [])}
    head = ["setting", "stable", "ms CPU per simulated s", *(_OVERVIEW[n] for n in names)]
    rows = []
    for r in cases["cost"]:
        s = stable.get(r["label"])
        cells = [_name(r), "" if s is None else "yes" if s else "**no**"]
        cells.append(_f(r["ms_per_simulated_s"], ".2f"))
        for name in names:
            v = errs[name].get(r["label"])
            cells.append(v if isinstance(v, str) else _f(v, ".3g"))
        rows.append(cells)
    return ["## overview", "", *_table(head, rows)]


def markdown(cases: dict[str, list[Row]]) -> str:
    """The overview, then the tables of the cases present, in ``TABLES``' order."""
    lines = ["# Integration study", "", *overview(cases)]
    for name, table in TABLES.items():
        if cases.get(name):
            lines += [f"## {name}", "", *table(cases[name])]
    return "\n".join(lines)


def _fig3_error(r: Row) -> float | None:
    rel = r.get("relative") or {}
    v = [abs(rel[k]) for k in ("mean_radius_error_mm", "mean_angle_error_deg") if rel.get(k)]
    return 100 * max(v) if v else None


PARETO: dict[str, tuple[str, Callable[[Row], float | None], str]] = {
    "modes": ("largest slow-mode error [%]",
              lambda r: None if r["error_max"] is None else 100 * r["error_max"], "cost"),
    "statics": ("validate: largest position error [µm]", lambda r: r["position_um"], "cost"),
    "fig3": ("largest change of a Fig. 3 mean [%]", _fig3_error, "cost"),
    "fast": ("largest deviation from the reference [mm]", lambda r: r.get("deviation_max_mm"),
             "cost"),
    "gravity": ("largest deviation from the reference [mm]",
                lambda r: r.get("deviation_max_mm"), "cost"),
    "tissue": ("largest deviation from the reference [mm]",
               lambda r: r.get("deviation_max_mm"), "cost"),
}  # fmt: skip
"""Per case: the error's axis label, the error of a row, and where the cost comes from
("cost": the cost case's bare physics, measured alternately; "run": the run's own CPU time,
which the controller and the machine's load add to)."""
COLOURS = {"euler": "C1", "implicitfast": "C2", "implicit": "C3", "rk4": "C4", "discrete": "C0"}


def _unstable(r: Row) -> bool:
    """A setting that diverged, failed a run or has a spectral radius >= 1."""
    return (
        bool(r.get("failure"))
        or r.get("radius_max", 0.0) >= 1.0
        or r.get("status", "ok") not in ("ok", "warnings")
    )


def _pareto(name: str, rows: list[Row], cost: dict[str, float], path: Path) -> None:
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    label, error, source = PARETO[name]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    lines: dict[str, list[tuple[float, float]]] = {}
    unstable: list[tuple[float, float]] = []
    worst: dict[str, tuple[float, Row]] = {}  # per setting: its worst variant
    for r in rows:
        e = error(r) if r.get("status", "ok") != "refused" else None
        if e is not None and (r["label"] not in worst or e > worst[r["label"]][0]):
            worst[r["label"]] = (e, r)
    for e, r in worst.values():
        c = cost.get(r["label"]) if source == "cost" else r.get("cpu_s_per_simulated_s")
        if e is None or c is None or e <= 0:
            continue
        c = c if source == "cost" else 1e3 * c
        if _unstable(r):
            unstable.append((c, e))
            continue
        if not r.get("extra"):  # the grid's lines; a setting with other keys stands alone
            lines.setdefault(r["integrator"], []).append((c, e))
        if r.get("name") in NAMED:
            ax.annotate(r["name"], (c, e), textcoords="offset points", xytext=(4, 4), fontsize=8)
            ax.plot(c, e, "s", ms=7, mfc="none", color="k")
    for integ in COLOURS:
        pts = sorted(lines.get(integ, []))
        if pts:
            ax.plot(*zip(*pts, strict=True), "o-", label=integ, ms=4, color=COLOURS[integ])
    if unstable:
        ax.plot(*zip(*unstable, strict=True), "x", color="0.5", label="unstable or failed")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("CPU per simulated second [ms]" + (" (bare mj_step)" if source == "cost"
                                                      else " (closed loop)"))  # fmt: skip
    ax.set_ylabel(label)
    ax.set_title(f"{name}: error against cost (steps 0.125-4 ms)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_report(folder: str | Path) -> list[Path]:
    """Write ``physics.md`` and the Pareto figures of the case files in ``folder``."""
    folder = Path(folder)
    cases = _load(folder)
    atomic_write_text(folder / "physics.md", markdown(cases))
    cost = {r["label"]: r["ms_per_simulated_s"] for r in cases.get("cost", [])}
    written = [folder / "physics.md"]
    for name in PARETO:
        if cases.get(name):
            _pareto(name, cases[name], cost, folder / f"pareto-{name}.png")
            written.append(folder / f"pareto-{name}.png")
    return written
