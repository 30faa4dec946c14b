"""Batches of runs: ``compare`` (a scenario's variants) and ``sweep`` (a grid of overrides).

Each point is one scenario run into its own folder exactly as ``run`` does. Points run in
worker processes (local process pool, or a Dask distributed cluster; ``runs.workers``); a point
whose folder already holds an ``ok`` summary with the same scenario hash is not run again, so an
interrupted batch (Ctrl-C, a killed worker) resumes where it stopped. Workers receive the
resolved scenario as plain data and rebuild it, so nothing but data crosses process boundaries.

Workers never outlive the batch's process (``runs.workers``). Ctrl-C, SIGTERM or SIGHUP to the
batch's process (alone or with its group) stops the workers (``workers.stop_workers``); every
point whose folder holds a finished summary is then recorded as done, the others as missing,
and a rerun does only those.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import itertools
import math
import os
import re
import signal
import socket
import time
import traceback
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

from controllers.errors import ConfigError, TensegrityError
from tensegrity_sim.config.scenario import Scenario, parse_override
from tensegrity_sim.io.store import atomic_write_json, remove_stale_temps
from tensegrity_sim.runs.health import finished
from tensegrity_sim.runs.results import read_summary
from tensegrity_sim.runs.workers import dask_worker_guard, local_executor, run_point, stop_workers

__all__ = [
    "BACKENDS",
    "MAX_POINTS",
    "BatchResult",
    "Outcome",
    "Point",
    "check_scheduler",
    "grid_points",
    "parse_grid",
    "run_points",
    "variant_points",
    "write_batch_index",
]

BACKENDS = ("local", "dask")
MAX_POINTS = 10_000
"""Most points one batch may have (a grid's product of value counts)."""


@dataclass(frozen=True)
class Point:
    """One run of a batch.

    Attributes:
        name: Folder name inside the batch's output folder.
        scenario: The resolved scenario of this point.
        overrides: The dotted-key overrides that made it from the base scenario.
    """

    name: str
    scenario: Scenario
    overrides: Mapping[str, Any]

    def worker_args(self, out_dir: Path) -> tuple[dict[str, Any], str, str]:
        """``workers.run_point``'s arguments: the scenario as plain data, its source file and
        the point's folder in the batch folder ``out_dir``."""
        return self.scenario.to_dict(), self.scenario.source, str(out_dir / self.name)


class Outcome(NamedTuple):
    """What became of one point that was run.

    Attributes:
        name: The point's name.
        summary: Its summary (a run that finished, ok or failed), or None when it raised.
        error: Why it raised (``"TypeError: ..."``), or None.
        traceback: The traceback of that exception ("" without one).
    """

    name: str
    summary: dict[str, Any] | None
    error: str | None = None
    traceback: str = ""


@dataclass(frozen=True)
class BatchResult:
    """Outcome of a batch.

    Attributes:
        summaries: Summary of every finished point (ok or failed run), by point name.
        errors: Points that raised (not a diverged run: an exception), name -> message.
        missing: Points not run (interrupted batch, killed worker).
        skipped: Points reused from an earlier batch (same scenario hash, status ok).
        wall_time: Wall time of the batch [s].
        stopped_by: The signal that stopped the batch (SIGINT for Ctrl-C, SIGTERM, SIGHUP),
            0 if none did.
    """

    summaries: dict[str, dict[str, Any]]
    errors: dict[str, str]
    missing: list[str]
    skipped: list[str]
    wall_time: float
    stopped_by: int = 0

    @property
    def complete(self) -> bool:
        """Every point has a summary (none missing, none raised)."""
        return not self.missing and not self.errors


def _done(out: Path, scenario: Scenario) -> dict[str, Any] | None:
    try:
        s = read_summary(out)
    except (TensegrityError, ValueError):
        return None
    if finished(s.get("status")) and s.get("scenario_hash") == scenario.hash():
        return s
    return None


def run_points(
    points: Sequence[Point],
    out_dir: str | Path,
    *,
    jobs: int | None = None,
    backend: str = "local",
    scheduler: str | None = None,
    on_event: Callable[[str, str, dict[str, Any] | None], None] | None = None,
) -> BatchResult:
    """Run the points not already done into ``out_dir/<point.name>/``.

    Args:
        points: The batch.
        out_dir: The batch folder.
        jobs: Worker processes (default: one per core).
        backend: ``"local"`` (process pool) or ``"dask"`` (dask.distributed; a LocalCluster of
            ``jobs`` single-threaded worker processes unless ``scheduler`` is given).
        scheduler: Address of a running Dask scheduler (e.g. ``tcp://host:8786``).
        on_event: Called with (event, point name, summary) for "skip", "done", "error".

    Returns:
        The summaries, errors and missing points. Ctrl-C stops the batch, keeping what finished.
    """
    if backend not in BACKENDS:
        raise ConfigError(f"--backend {backend!r}: allowed {', '.join(BACKENDS)}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    remove_stale_temps(out)  # an index write killed half-way (kill -9 of an earlier batch)
    names = [p.name for p in points]
    if len(set(names)) != len(names):
        raise ConfigError("batch point names must be unique")
    jobs = max(1, jobs or os.cpu_count() or 1)
    emit = on_event or (lambda *_: None)
    t0 = time.perf_counter()
    summaries: dict[str, dict[str, Any]] = {}
    errors: dict[str, str] = {}
    skipped: list[str] = []
    todo: list[Point] = []
    for p in points:
        s = _done(out / p.name, p.scenario)
        if s is None:
            todo.append(p)
        else:
            summaries[p.name], _ = s, skipped.append(p.name)
            emit("skip", p.name, s)
    stopped_by = 0
    if todo:
        run = _run_dask if backend == "dask" else _run_local
        try:
            # closing: a Ctrl-C while an outcome is handled here stops the workers too
            with contextlib.closing(run(todo, out, jobs, scheduler)) as outcomes:
                for o in outcomes:
                    if o.summary is not None:
                        summaries[o.name] = o.summary
                        emit("done", o.name, o.summary)
                    else:
                        errors[o.name] = str(o.error)
                        emit("error", o.name, {"error": o.error, "traceback": o.traceback})
        except KeyboardInterrupt as e:  # Ctrl-C, SIGTERM (cli.Terminated): keep what finished
            stopped_by = int(getattr(e, "signum", signal.SIGINT))
        # A point can finish without its result reaching us (Ctrl-C, a worker killed after
        # its last write): its folder says so.
        for p in todo:
            if p.name not in summaries and p.name not in errors:
                s = _done(out / p.name, p.scenario)
                if s is not None:
                    summaries[p.name] = s
                    emit("done", p.name, s)
    missing = [p.name for p in points if p.name not in summaries and p.name not in errors]
    return BatchResult(summaries, errors, missing, skipped, time.perf_counter() - t0, stopped_by)


def _outcome(p: Point, result: Callable[[], dict[str, Any]]) -> Outcome:
    """The outcome of a point from its result (a call that returns its summary or raises)."""
    try:
        return Outcome(p.name, result())
    except (KeyboardInterrupt, BrokenProcessPool):
        raise
    except Exception as e:  # a point that raised is reported; the others go on
        return Outcome(p.name, None, f"{type(e).__name__}: {e}", traceback.format_exc())


def _run_local(todo: Sequence[Point], out: Path, jobs: int, _scheduler: str | None,
               ) -> Iterator[Outcome]:  # fmt: skip
    """Run the points in a local pool of ``jobs`` processes; their outcomes as they finish.

    A worker that dies (killed) ends the batch quietly: the points not finished are missing.
    Stopped early (Ctrl-C, SIGTERM, or closed by the caller) it stops the workers
    (``workers.stop_workers``: running points are written as interrupted).
    """
    if jobs == 1:  # in-process: simplest to debug, and no pool start-up
        for p in todo:
            yield _outcome(p, lambda p=p: run_point(*p.worker_args(out)))
        return
    ex = local_executor(min(jobs, len(todo)))
    try:
        futures = {ex.submit(run_point, *p.worker_args(out)): p for p in todo}
        for f in cf.as_completed(futures):
            yield _outcome(futures[f], f.result)
    except BrokenProcessPool:
        pass  # a worker died: what finished is kept, the rest is reported missing
    except (KeyboardInterrupt, GeneratorExit):
        stop_workers(ex)
        raise
    finally:
        ex.shutdown(wait=False, cancel_futures=True)


def _run_dask(todo: Sequence[Point], out: Path, jobs: int, scheduler: str | None,
              ) -> Iterator[Outcome]:  # fmt: skip
    """Run the points on a Dask cluster (a LocalCluster of ``jobs`` workers unless
    ``scheduler`` is given); their outcomes as they finish. Stopped early, it cancels them."""
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ConfigError(
            "--backend dask needs the optional extra: pip install -e '.[dask]'"
        ) from None
    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                               dashboard_address=None)  # fmt: skip
    else:
        check_scheduler(scheduler)
    try:
        client = Client(scheduler or cluster, timeout=_CONNECT_TIMEOUT)
    except (OSError, TimeoutError) as e:
        if cluster is not None:
            cluster.close()
        raise ConfigError(f"--scheduler {scheduler}: cannot connect: {e}") from None
    futures: dict[Any, Point] = {}
    try:
        if cluster is not None:  # our own workers end with this process
            client.run(dask_worker_guard, os.getpid())
        futures = {client.submit(run_point, *p.worker_args(out), pure=False, retries=0): p
                   for p in todo}  # fmt: skip
        for f in as_completed(list(futures)):
            yield _outcome(futures[f], f.result)
    except (KeyboardInterrupt, GeneratorExit):
        with contextlib.suppress(Exception):
            client.cancel(list(futures))
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


_CONNECT_TIMEOUT = 5.0  # [s] to reach a Dask scheduler (distributed's default is 30 s)


def check_scheduler(address: str, timeout: float = _CONNECT_TIMEOUT) -> None:
    """Check that something listens at a Dask scheduler address, quickly (before any run).

    Args:
        address: ``tcp://HOST:PORT`` (or ``tls://``, or bare ``HOST:PORT``).
        timeout: Time allowed to connect [s].

    Raises:
        ConfigError: if the address is malformed or nothing answers there.
    """
    m = re.fullmatch(r"(?:(?:tcp|tls)://)?(\[[^\]]+\]|[^\s:/\[\]]+):(\d{1,5})/?", address.strip())
    if not m or not 0 < int(m[2]) < 65536:
        raise ConfigError(f"--scheduler {address!r}: allowed tcp://HOST:PORT, e.g. "
                          "tcp://127.0.0.1:8786")  # fmt: skip
    host, port = m[1].strip("[]"), int(m[2])
    try:
        with socket.create_connection((host, port), timeout=timeout):
            pass
    except OSError as e:
        why = e.strerror or str(e) or type(e).__name__
        raise ConfigError(
            f"--scheduler {address}: no Dask scheduler answers at {host}:{port} ({why}); start "
            "one (`dask scheduler`) or omit --scheduler for a local cluster"
        ) from None


# --- sweep grids -------------------------------------------------------------------------
def _split_values(text: str) -> list[str]:
    """Split on commas outside brackets: "1,2,[3, 4]" -> ["1", "2", "[3, 4]"]."""
    out, depth, cur = [], 0, ""
    for ch in text:
        if ch == "," and depth == 0:
            out.append(cur)
            cur = ""
            continue
        depth += (ch == "[") - (ch == "]")
        cur += ch
    out.append(cur)
    return [s.strip() for s in out if s.strip()]


def parse_grid(specs: Iterable[str]) -> dict[str, list[Any]]:
    """``["controller.k=0,1e4", "path.speed=0.005,0.01"]`` -> {key: [values]} (TOML values)."""
    grid: dict[str, list[Any]] = {}
    for spec in specs:
        if "=" not in spec:
            raise ConfigError(f"--grid {spec!r}: expected KEY=V1,V2,... e.g. controller.k=0,1e6")
        key, raw = spec.split("=", 1)
        values = [parse_override(f"{key}={v}")[1] for v in _split_values(raw)]
        if not values:
            raise ConfigError(f"--grid {spec!r}: no values")
        if key.strip() in grid:
            raise ConfigError(f"--grid {key.strip()}: given twice")
        grid[key.strip()] = values
    return grid


def grid_points(base: Scenario, grid: Mapping[str, Sequence[Any]]) -> list[Point]:
    """The Cartesian product of the grid applied to the base scenario (validated up front).

    Raises:
        ConfigError: a point is not a valid scenario, or the grid has more than MAX_POINTS.
    """
    keys = list(grid)
    size = math.prod(len(grid[k]) for k in keys)
    if size > MAX_POINTS:
        raise ConfigError(f"--grid: {size} points ({' x '.join(str(len(grid[k])) for k in keys)}"
                          f"); allowed at most {MAX_POINTS} in one sweep")  # fmt: skip
    points = []
    for i, combo in enumerate(itertools.product(*(grid[k] for k in keys))):
        over = dict(zip(keys, combo, strict=True))
        points.append(Point(f"p{i:04d}", base.with_overrides(over), over))
    return points


def variant_points(base: Scenario) -> list[Point]:
    """The scenario's compare variants as batch points."""
    return [Point(v.name, base.with_overrides(v.set), dict(v.set)) for v in base.variants]


def write_batch_index(out_dir: str | Path, kind: str, base: Scenario, points: Sequence[Point],
                      result: BatchResult) -> dict[str, Any]:  # fmt: skip
    """Write ``out_dir/summary.json``: every point's summary keyed by name, plus what's missing."""
    index = {
        "kind": kind,
        "scenario": base.name,
        "scenario_hash": base.hash(),
        "variants": [p.name for p in points],
        "overrides": {p.name: dict(p.overrides) for p in points},
        "runs": {
            p.name: {k: v for k, v in result.summaries[p.name].items() if k != "scenario"}
            for p in points
            if p.name in result.summaries
        },
        "errors": result.errors,
        "missing": result.missing,
        "published": {k: dict(v) for k, v in base.published.items()},
        "complete": result.complete,
    }
    atomic_write_json(Path(out_dir) / "summary.json", index)
    return index
