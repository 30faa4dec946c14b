"""Run folders: atomic writes of text, JSON and CSV, and reading them back."""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from controllers.errors import TensegrityError
from tensegrity_sim.runlog import COLUMNS, RunLog
from tensegrity_sim.store import atomic_write_bytes, atomic_write_json, atomic_write_text, csv_text

if TYPE_CHECKING:
    from tensegrity_sim.scenario import Scenario

__all__ = [
    "read_summary",
    "read_timeseries",
    "write_run",
]


def read_timeseries(path: str | Path) -> dict[str, np.ndarray]:
    """Read a timeseries.csv back as {column: array} (no eval, plain CSV parsing)."""
    path = Path(path)
    with path.open(encoding="utf-8") as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[1] != len(header):
        raise TensegrityError(f"{path}: {data.shape[1]} columns but {len(header)} names")
    return {name: data[:, i] for i, name in enumerate(header)}


def write_run(out_dir: str | Path, scenario: Scenario, log: RunLog) -> dict[str, Any]:
    """Write a run folder: timeseries.csv, states.npy, summary.json, scenario.toml.

    Every file is written atomically; summary.json is written last, so a folder with a
    summary whose ``status`` is ``ok`` is complete. A failed or interrupted run keeps what was
    logged, with the status and error in summary.json.

    Returns:
        The summary (as written).
    """
    from tensegrity_sim import __version__
    from tensegrity_sim.metrics import log_metrics

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "scenario.toml", scenario.to_toml())
    atomic_write_text(out / "timeseries.csv", csv_text(COLUMNS, log.data))
    buf = io.BytesIO()
    np.save(buf, log.states, allow_pickle=False)
    atomic_write_bytes(out / "states.npy", buf.getvalue())

    D = log.data
    sim_time = float(log.column("t")[-1]) if len(D) else 0.0
    summary: dict[str, Any] = {
        "status": log.status,
        "error": log.error,
        "scenario_name": scenario.name,
        "scenario_hash": scenario.hash(),
        "version": __version__,
        "rows": len(D),
        "sim_time_s": sim_time,
        "wall_time_s": log.wall_time,
        "real_time_factor": sim_time / log.wall_time if log.wall_time > 0 else None,
        "q0": log.q0.tolist(),
        "controller_label": scenario.controller.label(),
        "controller_report": log.controller_report,
        "plan": log.plan,
        "scenario": scenario.to_dict(),
    }
    if len(D):
        summary |= log_metrics(scenario, log)
    atomic_write_json(out / "summary.json", summary)
    return summary


def read_summary(run_dir: str | Path) -> dict[str, Any]:
    """summary.json of a run folder."""
    path = Path(run_dir) / "summary.json"
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise TensegrityError(f"{path}: no summary (the run did not finish)") from None
