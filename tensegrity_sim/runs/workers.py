"""A batch's worker processes: what runs in them, how they start, how they are stopped.

A point runs in a worker as ``run`` runs it (``run_point``). Workers never outlive the batch's
process: a local worker asks the kernel for SIGTERM when its parent dies (Linux
``prctl(PR_SET_PDEATHSIG)``) and also watches its parent's pid (every platform, and Dask's
local workers); on SIGTERM it stops the point it runs (its folder is written, status
``interrupted``) and exits. The batch stops a local pool with ``stop_workers``.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from tensegrity_sim.config.scenario import scenario_from_dict
from tensegrity_sim.io.store import remove_stale_temps

__all__ = [
    "KILL_HOOK",
    "STOP_GRACE",
    "dask_worker_guard",
    "local_executor",
    "run_point",
    "stop_workers",
]

KILL_HOOK = "TENSEGRITY_SIM_KILL_POINT"
"""Test hook: a worker asked to run the point of this folder name exits at once (killed)."""
STOP_GRACE = 20.0
"""Time a stopped worker gets to write its interrupted point before it is killed [s]."""
_WATCH_PERIOD = 0.5  # how often a worker checks that its parent is alive [s]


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


def dask_worker_guard(parent: int) -> None:
    """Run on each Dask LocalCluster worker: exit when the batch's process is gone."""
    if _WORKER.parent is None:
        _WORKER.parent = parent
        _watch_parent(parent, lambda: os._exit(1))


def local_executor(jobs: int) -> cf.ProcessPoolExecutor:
    """A local pool of ``jobs`` guarded worker processes (``run_point`` runs in them).

    spawn: clean workers that inherit no MuJoCo/GL state from the parent; workers are reused
    across points (imports once per worker; docs/benchmarks.md: throughput).
    """
    return cf.ProcessPoolExecutor(
        jobs, mp_context=mp.get_context("spawn"), initializer=_local_worker_init,
        initargs=(os.getpid(),),
    )  # fmt: skip


def stop_workers(ex: cf.ProcessPoolExecutor, grace: float = STOP_GRACE) -> None:
    """Stop a local pool now: cancel what has not started, SIGTERM the workers (a running point
    is written as interrupted), wait up to ``grace`` [s] for them, SIGKILL what remains.

    The standard library has no public API for this before Python 3.14, and none to wait for
    the workers even there: ``terminate_workers`` (used when present) shuts the pool down and
    sends SIGTERM, after which the pool no longer knows its workers. Their handles
    (``multiprocessing.Process``) are therefore taken first from the pool's private
    ``_processes`` (pid -> Process, CPython 3.2 to 3.14): the one private attribute read, here
    only. Without it the pool is only shut down (and signalled from 3.14 on); its workers then
    end with the batch's process (they watch their parent).
    """
    procs = list((getattr(ex, "_processes", None) or {}).values())  # shutdown forgets them
    if hasattr(ex, "terminate_workers"):  # Python >= 3.14
        ex.terminate_workers()
    else:
        ex.shutdown(wait=False, cancel_futures=True)
        for proc in procs:
            with contextlib.suppress(OSError, ValueError, AttributeError):
                proc.terminate()
    deadline = time.monotonic() + grace
    for proc in procs:
        with contextlib.suppress(OSError, ValueError, AttributeError):
            proc.join(max(0.0, deadline - time.monotonic()))
            if proc.is_alive():
                proc.kill()
                proc.join(1.0)  # (SIGKILL is not refused: only the kernel's reaping is awaited)
