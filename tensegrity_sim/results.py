"""Run folders: atomic writes of text, JSON and CSV, and reading them back."""

from __future__ import annotations

import io
import json
import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from tensegrity_sim.errors import TensegrityError

if TYPE_CHECKING:
    from tensegrity_sim.loop import RunLog
    from tensegrity_sim.scenario import Scenario

__all__ = [
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "csv_text",
    "read_summary",
    "read_timeseries",
    "write_run",
]


_UMASK = os.umask(0)
os.umask(_UMASK)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write data to path so that readers see the old file or the whole new one, never half."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the file normal permissions
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    """Atomic write of UTF-8 text."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | Path, obj: Any) -> None:
    """Atomic write of JSON (sorted keys, indented, NaN written as null is not allowed)."""
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n")


def csv_text(columns: tuple[str, ...], data: np.ndarray) -> str:
    """CSV with a header row; 12 significant digits (1e-12 relative: far below any error)."""
    buf = io.StringIO()
    np.savetxt(buf, data, fmt="%.12g", delimiter=",", header=",".join(columns), comments="")
    return buf.getvalue()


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
    from tensegrity_sim.loop import COLUMNS
    from tensegrity_sim.metrics import summary_metrics

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "scenario.toml", scenario.to_toml())
    atomic_write_text(out / "timeseries.csv", csv_text(COLUMNS, log.data))
    buf = io.BytesIO()
    np.save(buf, log.states, allow_pickle=False)
    atomic_write_bytes(out / "states.npy", buf.getvalue())

    col = {n: i for i, n in enumerate(COLUMNS)}
    D = log.data
    sim_time = float(D[-1, 0]) if len(D) else 0.0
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
        "controller_report": log.controller_report,
        "plan": log.plan,
        "scenario": scenario.to_dict(),
    }
    if len(D):
        sat = D[:, [col[f"sat_{a}"] for a in ("b1", "b2", "c1", "c2")]]
        springs = D[:, [col[c] for c in COLUMNS if c.startswith("spring_")]]
        summary |= summary_metrics(
            D[:, 1:4], D[:, col["R0_ref"]], D[:, col["phi_ref"]], sat,
            D[:, [col["tension_c1"], col["tension_c2"]]], springs, scenario.params,
            scenario.path.rcm, scenario.path.convention,
            q=D[:, [col[f"rho_{a}"] for a in ("b1", "b2", "c1", "c2")]],
        )  # fmt: skip
    atomic_write_json(out / "summary.json", summary)
    return summary


def read_summary(run_dir: str | Path) -> dict[str, Any]:
    """summary.json of a run folder."""
    path = Path(run_dir) / "summary.json"
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise TensegrityError(f"{path}: no summary (the run did not finish)") from None
