"""Run folders: atomic writes of text, JSON and CSV, and reading them back."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from controllers.errors import TensegrityError

if TYPE_CHECKING:
    from tensegrity_sim.config.scenario import Scenario
    from tensegrity_sim.plant.runlog import RunLog

__all__ = [
    "read_states",
    "read_summary",
    "read_timeseries",
    "write_run",
]


def read_timeseries(path: str | Path) -> dict[str, np.ndarray]:
    """Read a timeseries.csv back as {column: array} (no eval, plain CSV parsing).

    A header without rows (a run that stopped before its first tick) gives empty columns.

    Raises:
        TensegrityError: the file is missing, not UTF-8, or not a header and rows of numbers
            of the header's width (the message names the file and the first bad line).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise TensegrityError(f"{path}: no such file (not a run folder?)") from None
    except (OSError, UnicodeDecodeError) as e:
        raise TensegrityError(f"{path}: cannot read it as UTF-8 CSV text: {e}") from None
    lines = text.splitlines()
    header = lines[0].strip().split(",") if lines else []
    if not header or not all(h.strip() for h in header) or _is_numeric_row(header):
        raise TensegrityError(f"{path}: no header row of column names (t, x, y, ...)")
    rows = [ln for ln in lines[1:] if ln.strip()]
    try:
        data = np.loadtxt(rows, delimiter=",", ndmin=2) if rows else np.zeros((0, len(header)))
    except ValueError:
        data = None
    if data is None or data.shape[1] != len(header):
        bad = next((i for i, ln in enumerate(rows) if not _is_row(ln, len(header))), 0)
        raise TensegrityError(f"{path}: line {bad + 2}: expected {len(header)} numbers, as "
                              "many as the header names")  # fmt: skip
    return {name: data[:, i] for i, name in enumerate(header)}


def _is_row(line: str, n: int) -> bool:
    cells = line.split(",")
    return len(cells) == n and _is_numeric_row(cells)


def _is_numeric_row(cells: list[str]) -> bool:
    try:
        [float(c) for c in cells]
    except ValueError:
        return False
    return True


def read_states(path: str | Path) -> np.ndarray:
    """states.npy of a run folder: rows [t, qpos...] of finite numbers, shape (n, 1 + nq).

    Raises:
        TensegrityError: the file is missing, not a .npy array (no pickles are ever loaded),
            not 2-D numbers, or holds NaN or infinity.
    """
    path = Path(path)
    try:
        with path.open("rb") as f:
            if f.read(6) != b"\x93NUMPY":
                raise TensegrityError(f"{path}: not a .npy file (no NUMPY header)")
            f.seek(0)
            states = np.load(f, allow_pickle=False)
    except FileNotFoundError:
        raise TensegrityError(f"{path}: no such file (not a run folder?)") from None
    except (OSError, ValueError, EOFError) as e:
        raise TensegrityError(f"{path}: not a readable .npy array ({e})") from None
    if (
        states.ndim != 2
        or not np.issubdtype(states.dtype, np.number)
        or not np.isfinite(states).all()
    ):
        raise TensegrityError(f"{path}: expected rows [t, qpos...] of finite numbers, got an "
                              f"array of shape {states.shape} and type {states.dtype}")  # fmt: skip
    return states


def write_run(out_dir: str | Path, scenario: Scenario, log: RunLog) -> dict[str, Any]:
    """Write a run folder: timeseries.csv, states.npy, summary.json, scenario.toml.

    Every file is written atomically; summary.json is written last, so a folder with a
    summary whose ``status`` is ``ok`` or ``warnings`` is complete. A failed or interrupted
    run keeps what was logged, with the status and error in summary.json; the health checks
    (``tensegrity_sim.runs.health``) add their warnings. ``runwriter.run_to_folder`` streams a run
    instead (memory bounded whatever the duration); this writes a log already in memory
    (``runwriter.write_log``).

    Returns:
        The summary (as written).
    """
    from tensegrity_sim.runs.runwriter import write_log

    return write_log(out_dir, scenario, log)


def read_summary(run_dir: str | Path) -> dict[str, Any]:
    """summary.json of a run folder.

    Raises:
        TensegrityError: the summary is missing, or not a JSON object (a damaged file).
    """
    path = Path(run_dir) / "summary.json"
    try:
        s = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise TensegrityError(f"{path}: no summary (the run did not finish)") from None
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise TensegrityError(f"{path}: not a readable JSON summary ({e})") from None
    if not isinstance(s, dict):
        raise TensegrityError(f"{path}: not a JSON object (a damaged summary)")
    return s
