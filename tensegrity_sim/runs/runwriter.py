"""A run streamed to its folder: rows appended in chunks, files made whole and atomic at the end.

Memory does not grow with the duration: the closed loop hands over every ``loop.CHUNK_ROWS`` ticks
and the writer appends them to temporary files in the run folder, combining each chunk's
``metrics.summary_metrics`` into the run's (``metrics.combine_metrics``, each metric by its
declared rule, ``metrics.COMBINE``). ``finish`` renames the
temporaries into timeseries.csv and states.npy (byte for byte what ``np.savetxt`` and
``np.save`` write for the whole run) and writes summary.json last, with the status, the reason
and the health checks; a run that stops early (failure, Ctrl-C) keeps the rows logged so far.
A process killed half-way leaves temporaries (``.*.tmp``) and no summary: the folder is then
not a finished run, and the next run into it removes them (``store.remove_stale_temps``).

A run of at most ``loop.CHUNK_ROWS`` rows is one chunk: its summary is exactly the whole-run
one.
"""

from __future__ import annotations

import functools
import math
import os
import shutil
import tempfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, NamedTuple

import numpy as np

from controllers.errors import ConfigError
from controllers.model.stack import Robot, Stack
from tensegrity_sim.plant.layout import layout_of
from tensegrity_sim.plant.runlog import RunLog
from tensegrity_sim.runs.health import count_chunk, health_of_counts, status_with_health
from tensegrity_sim.runs.metrics import combine_metrics, log_metrics

if TYPE_CHECKING:
    from tensegrity_sim.config.scenario import Scenario

__all__ = [
    "MAX_CSV_CELL",
    "RunWriter",
    "check_budget",
    "check_disk",
    "chunk_metrics",
    "estimate_bytes",
    "rows_for",
    "run_budget",
    "run_entries",
    "run_to_folder",
    "size_text",
    "write_log",
]

MAX_CSV_CELL = 20
"""Most characters of one timeseries.csv cell, comma included (``%.12g``: -1.23456789012e-05)."""


def estimate_bytes(rows: int, n_columns: int, n_state: int) -> int:
    """Upper bound of the disk a run folder needs while it is written [bytes].

    timeseries.csv (at most ``MAX_CSV_CELL`` characters a cell), states.npy and its temporary
    (8 bytes a number, both on disk while the .npy is assembled).

    Args:
        rows: Ticks of the run.
        n_columns: Columns of timeseries.csv.
        n_state: Numbers of one states.npy row (1 + nq).
    """
    return rows * (MAX_CSV_CELL * n_columns + 2 * 8 * n_state) + 64 * 1024


def check_disk(folder: str | Path, need: int, what: str) -> None:
    """Raise ConfigError, before anything runs, if ``folder``'s disk has less than ``need`` free.

    Args:
        folder: An existing folder on the disk to check.
        need: Bytes needed (``estimate_bytes``).
        what: The run, for the message (e.g. "paper_fig3: 30001 rows").
    """
    free = shutil.disk_usage(folder).free
    if need > free:
        raise ConfigError(
            f"{what} needs up to {_size(need)} in {folder}, which has {_size(free)} free: "
            "shorten sim.duration (or the path), lower sim.control_rate, or write elsewhere (--out)"
        )


def _size(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if n < 1000 or unit == "PB":
            return f"{n:.3g} {unit}"
        n /= 1000
    return f"{n:.3g} PB"


# --- the writer --------------------------------------------------------------------------
class RunWriter:
    """The run folder of one run, written while the run goes (a plain stateful class).

    Args:
        out_dir: The run folder (created; stale temporaries of a killed run removed).
        scenario: The scenario run (scenario.toml, metrics).
        columns: The names of timeseries.csv's columns.
        metrics: ``metrics(scenario, data, t_start)`` -> the summary metrics of rows ``data``
            of a run that began at ``t_start`` [s] (``chunk_metrics``).

    Attributes:
        rows: Rows written so far.
    """

    def __init__(self, out_dir: str | Path, scenario: Scenario, columns: Sequence[str],
                 metrics: Any) -> None:  # fmt: skip
        from tensegrity_sim.io.store import remove_stale_temps

        self.out = Path(out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        remove_stale_temps(self.out)
        self.scenario, self.columns, self._metrics = scenario, tuple(columns), metrics
        self.rows, self._n_state = 0, None
        index = {c: i for i, c in enumerate(self.columns)}
        self._tension = [index[c] for c in layout_of(scenario.params).groups["cable_tension"]]
        self._springs = [i for c, i in index.items() if c.startswith("spring_")]
        self._radius = index["radius_error"]
        self._counts = np.zeros(4)  # health.count_chunk, summed
        self._metrics_so_far: tuple[int, dict[str, Any]] | None = None  # folded chunk by chunk
        self._t_start: float | None = None  # the run's first time (metrics relative to it)
        self._last: np.ndarray | None = None
        self._csv, self._csv_path = self._temp("timeseries.csv", "w")
        self._raw, self._raw_path = self._temp("states.npy", "wb")
        self._csv.write(",".join(self.columns) + "\n")

    def _temp(self, name: str, mode: str) -> tuple[IO, Path]:
        fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=self.out)
        return os.fdopen(fd, mode), Path(tmp)

    def append(self, data: np.ndarray, states: np.ndarray) -> None:
        """Append rows: ``data`` shape (k, len(columns)), ``states`` shape (k, 1 + nq)."""
        if not len(data):
            return
        _write_csv(self._csv, data)
        self._raw.write(np.ascontiguousarray(states, dtype=float).tobytes())
        self._n_state = states.shape[1]
        # a diverged run's numbers may overflow: they become null in the summary (``_finite``),
        # numpy's warnings about them would only be noise on the user's terminal
        with np.errstate(all="ignore"):
            if self._t_start is None:
                self._t_start = float(data[0, self.columns.index("t")])
            part = (len(data), self._metrics(self.scenario, data, self._t_start))
            if self._metrics_so_far is None:
                self._metrics_so_far = part
            else:  # fold: what is kept does not grow with the number of chunks
                seam = self._metrics(self.scenario, np.vstack([self._last, data[:1]]),
                                     self._t_start)  # fmt: skip
                n0, m0 = self._metrics_so_far
                self._metrics_so_far = (n0 + part[0], combine_metrics([(n0, m0), part], [seam]))
            self._counts += count_chunk(self.scenario, data[:, self._tension],
                                        data[:, self._springs], data[:, self._radius])  # fmt: skip
        self._last = data[-1:].copy()
        self.rows += len(data)

    def finish(self, summary: dict[str, Any], n_state: int) -> dict[str, Any]:
        """Make the files whole and atomic; write summary.json last (with the run's metrics).

        Args:
            summary: The run's own entries (status, error, times, reports); the metrics of the
                rows written are added to it.
            n_state: Numbers of one states.npy row (for a run without rows).

        Returns:
            The summary as written.
        """
        from tensegrity_sim.io.store import atomic_write_json, atomic_write_text

        self._csv.flush()
        os.fsync(self._csv.fileno())
        self._csv.close()
        self._raw.close()
        width = self._n_state or n_state
        npy, npy_path = self._temp("states.npy", "wb")
        with npy, self._raw_path.open("rb") as raw:
            header = {"descr": np.lib.format.dtype_to_descr(np.dtype(float)),
                      "fortran_order": False, "shape": (self.rows, width)}  # fmt: skip
            np.lib.format.write_array_header_1_0(npy, header)
            shutil.copyfileobj(raw, npy, 2**16)  # (the buffer is all it holds in memory)
            npy.flush()
            os.fsync(npy.fileno())
        self._raw_path.unlink()
        atomic_write_text(self.out / "scenario.toml", self.scenario.to_toml())
        for tmp, name in ((self._csv_path, "timeseries.csv"), (npy_path, "states.npy")):
            os.chmod(tmp, 0o666 & ~_umask())
            os.replace(tmp, self.out / name)
        summary = dict(summary, rows=self.rows)
        if self._last is not None:  # the log was streamed: its time is the last row's
            t = float(self._last[0, self.columns.index("t")])
            wall = summary.get("wall_time_s")
            summary["sim_time_s"] = t
            summary["real_time_factor"] = t / wall if wall else None
        if self._metrics_so_far is not None:
            summary |= self._metrics_so_far[1]
        ticks, slack, out, radius = self._counts
        health = health_of_counts(self.scenario, int(ticks), int(slack), int(out), radius)
        summary["health"] = health.to_dict()
        summary["warnings"] = list(health.warnings)
        summary, bad = _finite(summary)
        if bad:
            summary["non_finite_metrics"] = bad  # written as null
        if bad and summary["status"] == "ok":  # e.g. robot.K = 1e308: the metrics overflow
            summary["status"] = "failed"
            summary["error"] = (f"non-finite metrics ({', '.join(bad[:4])}"
                                f"{', ...' if len(bad) > 4 else ''}): the run diverged "
                                "numerically")  # fmt: skip
        summary["status"] = status_with_health(summary["status"], health)
        atomic_write_json(self.out / "summary.json", summary)
        return summary

    def abort(self) -> None:
        """Remove the temporaries (nothing of this run is kept)."""
        for f in (self._csv, self._raw):
            f.close()
        for p in (self._csv_path, self._raw_path):
            p.unlink(missing_ok=True)


_CSV_BLOCK = 512  # rows formatted by one % (a few hundred kB of text)


def _write_csv(f: IO, data: np.ndarray) -> None:
    """Rows of ``data`` as ``np.savetxt(f, data, fmt="%.12g", delimiter=",")`` writes them,
    byte for byte, at three quarters of its cost: one ``%`` formats a block of rows (savetxt
    formats row by row, from numpy scalars)."""
    row = ",".join(["%.12g"] * data.shape[1]) + "\n"
    for i in range(0, len(data), _CSV_BLOCK):
        block = data[i : i + _CSV_BLOCK]
        f.write((row * len(block)) % tuple(block.ravel().tolist()))


def _finite(obj: Any, key: str = "") -> tuple[Any, list[str]]:
    """obj with every NaN or infinity replaced by None, and the dotted keys where they were."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None, [key]
    if isinstance(obj, Mapping):
        out, bad = {}, []
        for k, v in obj.items():
            out[k], b = _finite(v, f"{key}.{k}" if key else str(k))
            bad += b
        return out, bad
    if isinstance(obj, list | tuple):
        items = [_finite(v, f"{key}[{i}]") for i, v in enumerate(obj)]
        return [v for v, _ in items], [b for _, bs in items for b in bs]
    return obj, []


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def rows_for(duration: float, control_period: float) -> int:
    """Ticks of a run of ``duration`` [s] at one tick per ``control_period`` [s]."""
    return math.floor(duration / control_period + 1e-9) + 1


def run_to_folder(scenario: Scenario, out_dir: str | Path, *, progress: bool | None = None,
                  on_simulated: Callable[[], None] | None = None,
                  on_tick: Callable[..., None] | None = None) -> dict[str, Any]:  # fmt: skip
    """Run a scenario's closed loop into its run folder, streaming; the summary as written.

    Memory stays bounded whatever the duration (``loop.CHUNK_ROWS`` rows at a time). Whatever stops
    the run, its folder is written with the rows logged so far and a status: ``ok`` or
    ``warnings`` (to the end), ``failed`` (diverged; or an exception, re-raised after the
    folder is written: a bug), ``interrupted`` (Ctrl-C, SIGTERM).

    Args:
        scenario: The scenario.
        out_dir: The run folder.
        progress: Show a progress bar (default: when stderr is a terminal).
        on_simulated: Called when the simulation is over and the last writes begin.
        on_tick: ``simulate``'s per-tick observer (``loop.TickObserver``; the live viewer).
    """
    from tensegrity_sim.runs.loop import simulate

    w = RunWriter(out_dir, scenario, layout_of(scenario.params).columns, chunk_metrics)
    try:
        log = simulate(scenario, progress=progress, sink=w.append, on_tick=on_tick)
    except Exception as e:
        w.finish(_entries(scenario, "failed", f"{type(e).__name__}: {e}"), 1)
        raise
    except BaseException:  # Ctrl-C before the loop began (set-up, plan): nothing to keep
        w.abort()
        raise
    if on_simulated is not None:
        on_simulated()
    return w.finish(run_entries(scenario, log), log.states.shape[1])


def _entries(scenario: Scenario, status: str, error: str) -> dict[str, Any]:
    """The summary's own entries of a run that returned no log."""
    from tensegrity_sim import __version__

    return {"status": status, "error": error, "scenario_name": scenario.name,
            "scenario_hash": scenario.hash(), "version": __version__, "rows": 0,
            "sim_time_s": 0.0, "wall_time_s": None, "real_time_factor": None,
            "scenario": scenario.to_dict()}  # fmt: skip


def write_log(out_dir: str | Path, scenario: Scenario, log: RunLog) -> dict[str, Any]:
    """Write a run folder from a log in memory (``results.write_run``); the summary."""
    from tensegrity_sim.runs.loop import CHUNK_ROWS

    w = RunWriter(out_dir, scenario, layout_of(scenario.params).columns, chunk_metrics)
    try:
        for i in range(0, len(log.data), CHUNK_ROWS):
            w.append(log.data[i : i + CHUNK_ROWS], log.states[i : i + CHUNK_ROWS])
        return w.finish(run_entries(scenario, log), log.states.shape[1])
    except BaseException:
        w.abort()
        raise


def run_entries(scenario: Scenario, log: RunLog) -> dict[str, Any]:
    """The summary's entries that are not metrics of the rows (status, times, reports); a
    stack's also name its actuators (``actuators``, the order of ``saturation_fraction``)."""
    from tensegrity_sim import __version__

    robot = scenario.params
    named = {"actuators": list(robot.actuator_names)} if isinstance(robot, Stack) else {}
    return named | {
        "status": log.status,
        "error": log.error,
        "scenario_name": scenario.name,
        "scenario_hash": scenario.hash(),
        "version": __version__,
        "rows": len(log.data),
        "sim_time_s": 0.0,  # the writer sets it (and real_time_factor) from the rows written
        "wall_time_s": log.wall_time,
        "real_time_factor": 0.0 if log.wall_time > 0 else None,
        "q0": log.q0.tolist(),
        "controller_label": scenario.controller.label(),
        "controller_report": log.controller_report,
        "plan": log.plan,
        "scenario": scenario.to_dict(),
    }


class _Rows(NamedTuple):
    """Rows of a run's time series (what ``metrics.log_metrics`` reads of a ``RunLog``)."""

    data: np.ndarray


def chunk_metrics(scenario: Scenario, data: np.ndarray, t_start: float) -> dict[str, Any]:
    """``metrics.log_metrics`` of some consecutive rows of a run that began at ``t_start``."""
    return log_metrics(scenario, _Rows(data), t_start)  # type: ignore[arg-type]


def run_budget(scenario: Scenario) -> tuple[int, int]:
    """(rows, upper bound of the bytes its run folder needs) of a scenario's run."""
    sim = scenario.sim
    rows = rows_for(scenario.duration, sim.substeps * sim.timestep)
    columns = len(layout_of(scenario.params).columns)
    return rows, estimate_bytes(rows, columns, 1 + _nq(scenario.params))


def check_budget(scenarios: Sequence[Scenario], out_dir: str | Path) -> tuple[int, int]:
    """Check, before anything runs, that the runs' folders fit on ``out_dir``'s disk.

    Returns:
        (rows, bytes) summed over the runs (for the message announcing them).

    Raises:
        ConfigError: when they need more than the disk has free.
    """
    rows = need = 0
    for s in scenarios:
        r, b = run_budget(s)
        rows, need = rows + r, need + b
    what = f"{len(scenarios)} runs ({rows} rows)" if len(scenarios) > 1 else f"{rows} rows"
    check_disk(out_dir, need, f"{scenarios[0].name}: {what}" if scenarios else what)
    return rows, need


def size_text(n: float) -> str:
    """Bytes for people: "33.1 MB"."""
    return _size(n)


@functools.lru_cache(maxsize=16)
def _nq(robot: Robot) -> int:
    """Generalised coordinates of the robot's model (the paper's: the same for every
    parameter set; a stack's: its own)."""
    import mujoco

    from tensegrity_sim.plant.mjcf import robot_xml

    return mujoco.MjModel.from_xml_string(robot_xml(robot if isinstance(robot, Stack) else None)).nq
