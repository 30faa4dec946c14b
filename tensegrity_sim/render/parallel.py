"""Rendering one video in several processes: frames dealt round-robin, encoded here in order.

Worker i of n (``python -m tensegrity_sim.render --worker JOB`` with ``stride = [i, n]``)
renders frames i, i + n, ... of the same job and writes them raw to a pipe; this process takes
frame k from worker k mod n, so the frames reach the one encoder in order and the video is the
same, frame for frame, as one rendered in a single process. Round-robin keeps the workers in
step: a few frames are buffered per worker (``_AHEAD``), never the whole video.

Why processes: a frame costs ~60-120 ms of Mesa (llvmpipe) rendering on the CPU, which runs
on the thread that calls it; the GL context and MuJoCo's scene are per process, and a worker's
start-up (imports, loading the run folders, a GL context) costs ~1-2 s, so short videos stay
in one process (``worker_count``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import queue
import subprocess
import tempfile
import threading
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from tensegrity_sim.render.job import (
    FramePlan,
    RenderJob,
    frame_shape,
    video_writer,
    worker_command,
)
from tensegrity_sim.render.replay import RenderError

if TYPE_CHECKING:
    from tensegrity_sim.render.overlays import Panel

__all__ = ["MIN_FRAMES_PER_WORKER", "available_cores", "render_parallel", "worker_count"]

MIN_FRAMES_PER_WORKER = 60
"""A worker is started only for this many frames or more (its start-up is worth ~10 frames)."""
_AHEAD = 4  # frames buffered per worker (a 1920x720 frame is 4 MB)


def available_cores() -> int:
    """The CPU cores this process may run on."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def worker_count(n_frames: int, requested: int | None) -> int:
    """How many processes render a video of n_frames.

    Args:
        n_frames: Frames of the video.
        requested: Processes asked for (``--jobs``), or None: one per available core, but at
            most one per ``MIN_FRAMES_PER_WORKER`` frames.
    """
    if requested is not None:
        return max(1, min(int(requested), n_frames))
    return max(1, min(available_cores(), n_frames // MIN_FRAMES_PER_WORKER))


def _read_frames(fd: int, nbytes: int, q: queue.Queue) -> None:
    """Put each raw frame read from fd into q; None at the end of the stream."""
    with open(fd, "rb") as f:
        while True:
            buf = f.read(nbytes)
            if len(buf) < nbytes:
                q.put(None)
                return
            q.put(buf)


def render_parallel(
    job: RenderJob,
    panels: list[Panel],
    plan: FramePlan,
    workers: int,
    env: dict[str, str],
) -> Path:
    """Render the job's video with ``workers`` processes and encode it here.

    Args:
        job: The job, checked (``job.check_job``).
        panels: Its panels (not opened: only their count and size are used here).
        plan: Its frames (``job.frame_plan``).
        workers: Rendering processes, >= 1.
        env: Their environment (the GL backend that works, the package on PYTHONPATH).

    Returns:
        The video's path.

    Raises:
        RenderError: when a worker fails (its message).
    """
    out = job.out
    shape = frame_shape(len(panels), panels[0].size)
    nbytes = math.prod(shape)
    n = len(plan.times)
    writer = video_writer(out, plan.fps, job.gif)
    procs: list[subprocess.Popen] = []
    queues: list[queue.Queue] = []
    errors: list[Path] = []
    try:
        for i in range(workers):
            fd, err = tempfile.mkstemp(prefix="tensegrity-render-", suffix=".txt")
            os.close(fd)
            errors.append(Path(err))
            r, w = os.pipe()
            wjob = dataclasses.replace(job, speed=plan.speed, stride=(i, workers), frame_fd=w,
                                       error_file=Path(err), progress=False)  # fmt: skip
            try:
                procs.append(subprocess.Popen(worker_command(wjob), env=env, pass_fds=(w,)))
            finally:
                os.close(w)  # the worker holds the write end; EOF when it exits
            q: queue.Queue = queue.Queue(maxsize=_AHEAD)
            threading.Thread(target=_read_frames, args=(r, nbytes, q), daemon=True).start()
            queues.append(q)
        from tensegrity_sim.io.progress import Progress

        label = f"render {out.name} (x{plan.speed:g}, {workers} processes)"
        with Progress(n, label, unit="frame", enabled=job.progress) as bar:
            for k in range(n):
                buf = queues[k % workers].get()
                if buf is None:
                    _raise_worker_error(procs[k % workers], errors[k % workers], k)
                writer.append(np.frombuffer(buf, dtype=np.uint8).reshape(shape))
                bar.update(k + 1)
        for p, err in zip(procs, errors, strict=True):
            if p.wait() != 0:
                _raise_worker_error(p, err, n)
        writer.finish()
    except BaseException:
        writer.abort()
        for p in procs:
            if p.poll() is None:
                p.kill()
            p.wait()
        raise
    finally:
        for err in errors:
            err.unlink(missing_ok=True)
    return out


def _raise_worker_error(proc: subprocess.Popen, err: Path, frame: int) -> None:
    code = proc.wait()
    if code == 130:
        raise KeyboardInterrupt
    msg = ""
    with contextlib.suppress(OSError):
        msg = err.read_text(encoding="utf-8").strip()
    raise RenderError(msg or f"a rendering process stopped at frame {frame} (exit code {code})")
