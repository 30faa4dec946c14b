"""Batches of runs: ``compare`` (a scenario's variants) and ``sweep`` (a grid of overrides).

Each point is one scenario run into its own folder exactly as ``run`` does. Points run in
worker processes (local process pool, or a Dask distributed cluster); a point whose folder
already holds an ``ok`` summary with the same scenario hash is not run again, so an interrupted
batch (Ctrl-C, a killed worker) resumes where it stopped. Workers receive the resolved scenario
as plain data and rebuild it, so nothing but data crosses process boundaries.

Workers never outlive the batch's process: a local worker asks the kernel for SIGTERM when its
parent dies (Linux ``prctl(PR_SET_PDEATHSIG)``) and also watches its parent's pid (every
platform, and Dask's local workers); on SIGTERM it stops the point it runs (its folder is
written, status ``interrupted``) and exits. Ctrl-C, SIGTERM or SIGHUP to the batch's process
(alone or with its group) stops the workers the same way; every point whose folder holds a
finished summary is then recorded as done, the others as missing, and a rerun does only those.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import itertools
import math
import multiprocessing as mp
import os
import re
import signal
import socket
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from controllers.errors import ConfigError, TensegrityError
from tensegrity_sim.config.scenario import Scenario, parse_override, scenario_from_dict
from tensegrity_sim.io.store import atomic_write_json, remove_stale_temps
from tensegrity_sim.runs.health import finished
from tensegrity_sim.runs.results import read_summary

__all__ = [
    "BACKENDS",
    "MAX_POINTS",
    "BatchResult",
    "Point",
    "check_scheduler",
    "grid_points",
    "parse_grid",
    "run_point",
    "run_points",
    "variant_points",
    "write_batch_index",
]

BACKENDS = ("local", "dask")
MAX_POINTS = 10_000
"""Most points one batch may have (a grid's product of value counts)."""
# Test hook: a worker asked to run the point of this folder name exits at once (a killed worker).
KILL_HOOK = "TENSEGRITY_SIM_KILL_POINT"
STOP_GRACE = 20.0
"""Time a stopped worker gets to write its interrupted point before it is killed [s]."""
_WATCH_PERIOD = 0.5  # how often a worker checks that its parent is alive [s]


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


def run_point(data: Mapping[str, Any], source: str, out_dir: str) -> dict[str, Any]:
    """Worker entry: rebuild the scenario from plain data, run it, write its folder.

    Returns:
        The summary written to ``out_dir/summary.json``.
    """
    from tensegrity_sim.runs.runwriter import run_to_folder

    if _WORKER.stop:  # this worker was told to stop: start nothing new
        raise KeyboardInterrupt
    if os.environ.get(KILL_HOOK) == Path(out_dir).name:
        os._exit(9)  # fault injection for tests: this worker dies as if killed by the OS
    remove_stale_temps(out_dir)  # left by a process killed while it wrote this point
    scenario = scenario_from_dict(data, source)
    _WORKER.phase = "simulating"
    try:
        summary = run_to_folder(scenario, out_dir, progress=False, on_simulated=_now_writing)
    finally:
        _WORKER.phase = "idle"
        if _WORKER.stop:  # stopped (SIGTERM, or the parent died) during the point: what could be
            os._exit(0)  # written is; the parent reads the folder back; nothing left to do
    if summary["status"] == "interrupted":  # Ctrl-C: the partial run is kept, the batch stops
        raise KeyboardInterrupt
    return summary


class _WorkerState:
    """What a worker process knows about itself (one per process; a plain stateful class)."""

    def __init__(self) -> None:
        self.parent: int | None = None  # pid of the batch's process, once guarded
        self.stop = False
        self.phase = "idle"  # or "simulating", "writing"


_WORKER = _WorkerState()


def _now_writing() -> None:
    _WORKER.phase = "writing"  # a stop now waits for the folder to be complete


def _on_stop(signum: int, _frame: object) -> None:
    """SIGTERM in a local worker: stop the running point (it is written) or exit if idle."""
    if _WORKER.phase == "idle":
        os._exit(0)
    first, _WORKER.stop = not _WORKER.stop, True
    if first and _WORKER.phase == "simulating":
        raise KeyboardInterrupt  # the loop ends the run as interrupted; its rows are written


def _set_parent_death_signal(sig: int) -> None:
    """Linux: ask the kernel to send ``sig`` to this process when its parent dies."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes

    with contextlib.suppress(OSError, AttributeError):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, sig, 0, 0, 0)  # 1 = PR_SET_PDEATHSIG


def _watch_parent(parent: int, on_orphan: Callable[[], None]) -> None:
    """A daemon thread calling ``on_orphan`` once ``parent`` is no longer this one's parent."""

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(_WATCH_PERIOD)
        on_orphan()

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def _local_worker_init(parent: int) -> None:
    """Initializer of a local pool worker: ends with its parent, SIGTERM stops it cleanly.

    Ctrl-C is ignored here: the parent coordinates it (it stops the workers with SIGTERM), so
    a Ctrl-C to the whole group does not interrupt a worker twice.
    """
    _WORKER.parent = parent
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _on_stop)
    _set_parent_death_signal(signal.SIGTERM)

    def orphaned() -> None:  # no prctl, or the parent died before it was set
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(STOP_GRACE)
        os._exit(1)

    _watch_parent(parent, orphaned)


def _dask_worker_guard(parent: int) -> None:
    """Run on each Dask LocalCluster worker: exit when the batch's process is gone."""
    if _WORKER.parent is None:
        _WORKER.parent = parent
        _watch_parent(parent, lambda: os._exit(1))


def _done(out: Path, scenario: Scenario) -> dict[str, Any] | None:
    try:
        s = read_summary(out)
    except (TensegrityError, ValueError):
        return None
    if finished(s.get("status")) and s.get("scenario_hash") == scenario.hash():
        return s
    return None


def _local_executor(jobs: int) -> cf.ProcessPoolExecutor:
    # spawn: clean workers that inherit no MuJoCo/GL state from the parent; workers are
    # reused across points (imports once per worker, docs/benchmarks.md: throughput)
    return cf.ProcessPoolExecutor(
        jobs, mp_context=mp.get_context("spawn"), initializer=_local_worker_init,
        initargs=(os.getpid(),),
    )  # fmt: skip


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
        submit_all = _submit_dask if backend == "dask" else _submit_local
        try:
            submit_all(todo, out, jobs, scheduler, summaries, errors, emit)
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


def _args(p: Point, out: Path) -> tuple[dict[str, Any], str, str]:
    return p.scenario.to_dict(), p.scenario.source, str(out / p.name)


def _submit_local(todo, out, jobs, scheduler, summaries, errors, emit) -> None:
    if jobs == 1:  # in-process: simplest to debug, and no pool start-up
        for p in todo:
            _collect(p, lambda p=p: run_point(*_args(p, out)), summaries, errors, emit)
        return
    ex = _local_executor(min(jobs, len(todo)))
    futures: dict[cf.Future, Point] = {}
    try:
        for p in todo:
            futures[ex.submit(run_point, *_args(p, out))] = p
        for f in cf.as_completed(futures):
            _collect(futures[f], f.result, summaries, errors, emit)
    except BrokenProcessPool:
        pass  # a worker died: what finished is kept, the rest is reported missing
    except KeyboardInterrupt:
        _stop_pool(ex)  # Ctrl-C, SIGTERM: running points are written as interrupted
        raise
    finally:
        ex.shutdown(wait=False, cancel_futures=True)


def _stop_pool(ex: cf.ProcessPoolExecutor) -> None:
    """Cancel what has not started, SIGTERM the workers, wait for them, kill what remains."""
    procs = list((getattr(ex, "_processes", None) or {}).values())  # shutdown forgets them
    ex.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        with contextlib.suppress(OSError, ValueError, AttributeError):
            proc.terminate()
    deadline = time.monotonic() + STOP_GRACE
    for proc in procs:
        with contextlib.suppress(OSError, ValueError, AttributeError):
            proc.join(max(0.0, deadline - time.monotonic()))
            if proc.is_alive():
                proc.kill()


def _submit_dask(todo, out, jobs, scheduler, summaries, errors, emit) -> None:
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
    try:
        if cluster is not None:  # our own workers end with this process
            client.run(_dask_worker_guard, os.getpid())
        futures = {client.submit(run_point, *_args(p, out), pure=False, retries=0): p
                   for p in todo}  # fmt: skip
        for f in as_completed(list(futures)):
            _collect(futures[f], f.result, summaries, errors, emit)
    except KeyboardInterrupt:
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


def _collect(p: Point, result: Callable[[], dict], summaries, errors, emit) -> None:
    try:
        s = result()
    except (KeyboardInterrupt, BrokenProcessPool):
        raise
    except Exception as e:  # a point that raised is reported; the others go on
        errors[p.name] = f"{type(e).__name__}: {e}"
        emit("error", p.name, {"error": errors[p.name], "traceback": traceback.format_exc()})
        return
    summaries[p.name] = s
    emit("done", p.name, s)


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
