"""A render job: what to render, a frozen value that crosses to worker processes as plain data.

``RenderJob`` is the job (``to_data`` / ``from_data`` for the subprocess hop), ``check_job``
checks every input that needs no GL, ``execute`` renders it in this process: for each video
frame at simulated time ``t = frame / fps * speed`` the nearest logged state of each run is
drawn, captioned, the panels laid out in a grid, and the frame appended to the writer. A job
with a ``stride`` (i, n) renders only frames i, i + n, ... and writes them raw to the file
descriptor ``frame_fd`` (a worker of ``render.parallel``).
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from tensegrity_sim.render.captions import annotate
from tensegrity_sim.render.encode import GifWriter, Mp4Writer
from tensegrity_sim.render.overlays import Panel, draw_panel
from tensegrity_sim.render.panels import make_panels
from tensegrity_sim.render.replay import RenderError, auto_speed, check_size, check_timing

__all__ = [
    "FramePlan",
    "RenderJob",
    "check_job",
    "execute",
    "frame_plan",
    "frame_shape",
    "grid_shape",
    "render_frames",
    "side_by_side",
    "video_writer",
    "worker_command",
]


@dataclass(frozen=True, kw_only=True)
class RenderJob:
    """One video to render: its runs and settings, by keyword (checked by ``check_job``).

    Attributes:
        runs: (name shown, or None for the folder's, run folder) per panel, in order.
        out: The video file (.mp4 or .gif).
        fps: Frames per second of the video [1/s].
        size: (width, height) of each panel [px].
        speed: Simulated seconds per second of video; None: ``auto_speed``.
        camera: A named camera of the scene, or ``panels.FIT``.
        progress: Show a progress bar over the frames.
        gif: Write a looping GIF (else MP4).
        shadows: Shadows and the floor reflection.
        workers: Rendering processes; None: one per core, fewer for short videos
            (``render.parallel.worker_count``).
        stride: (i, n): render only frames i, i + n, ..., raw to ``frame_fd`` (a worker of
            ``render.parallel``); None: every frame, encoded to ``out``.
        frame_fd: The file descriptor such a worker writes its frames to.
        error_file: Where a worker subprocess writes why it failed.
    """

    runs: tuple[tuple[str | None, Path], ...]
    out: Path
    fps: float
    size: tuple[int, int]
    speed: float | None = None
    camera: str = "front"
    progress: bool = False
    gif: bool = False
    shadows: bool = False
    workers: int | None = 1
    stride: tuple[int, int] | None = None
    frame_fd: int | None = None
    error_file: Path | None = None

    def to_data(self) -> dict[str, Any]:
        """The job as JSON-ready plain data (paths as strings, tuples as lists)."""
        d = asdict(self)
        d["runs"] = [[name, str(folder)] for name, folder in self.runs]
        d["out"] = str(self.out)
        d["error_file"] = None if self.error_file is None else str(self.error_file)
        return d

    @classmethod
    def from_data(cls, data: Mapping[str, Any]) -> RenderJob:
        """The job from ``to_data``'s plain data."""
        d = dict(data)
        d["runs"] = tuple((name, Path(folder)) for name, folder in d["runs"])
        d["out"] = Path(d["out"])
        d["size"] = tuple(d["size"])
        d["stride"] = None if d.get("stride") is None else tuple(d["stride"])
        d["error_file"] = None if d.get("error_file") is None else Path(d["error_file"])
        return cls(**d)


class FramePlan(NamedTuple):
    """Which logged rows each video frame shows.

    Attributes:
        times: Simulated time of each frame [s], shape (n,).
        rows: Per panel, (states rows, timeseries rows) of every frame, each shape (n,).
        fps: Frame rate [1/s] (a GIF's rounded to whole centiseconds).
        speed: Simulated seconds per video second (``auto`` resolved).
        legend: Whether the legend is drawn (from 300 px panel height).
    """

    times: np.ndarray
    rows: list[tuple[np.ndarray, np.ndarray]]
    fps: float
    speed: float
    legend: bool


def frame_plan(job: RenderJob, panels: list[Panel]) -> FramePlan:
    """The frames of a job: their times and rows; a ``speed`` of None is ``auto_speed``."""
    t_end = max(float(p.run.states[-1, 0]) for p in panels)
    speed = job.speed if job.speed is not None else auto_speed(t_end)
    fps, speed = check_timing(job.fps, speed, bool(job.gif))
    n = math.floor(t_end * fps / speed + 1e-9) + 1
    times = np.arange(n) * speed / fps
    rows = []
    for p in panels:
        i = _nearest(p.run.states[:, 0], times)
        # The two files log the same ticks; the timeseries row is looked up by time anyway.
        rows.append((i, _nearest(p.run.series["t"], p.run.states[i, 0])))
    return FramePlan(times, rows, fps, speed, panels[0].size[1] >= 300)


def frame_shape(n_panels: int, size: tuple[int, int]) -> tuple[int, int, int]:
    """(height, width, 3) of a video frame of n panels of size (width, height) [px]."""
    rows, cols = grid_shape(n_panels)
    return rows * size[1], cols * size[0], 3


def render_frames(
    panels: list[Panel], plan: FramePlan, frames: Iterable[int]
) -> Iterator[np.ndarray]:
    """The video frames with the given indices, in that order, (h, w, 3) uint8 each.

    The panels must be open. A frame depends on its index only (every state is set anew), so
    any subset renders the same images as the whole video.
    """
    for k in frames:
        t = float(plan.times[k])
        imgs = []
        for p, (i, j) in zip(panels, plan.rows, strict=True):
            img = draw_panel(p, int(i[k]), int(j[k]))
            imgs.append(annotate(img, p, int(j[k]), t, plan.legend))
        yield imgs[0][..., :3] if len(imgs) == 1 else side_by_side(imgs)


def execute(job: RenderJob, panels: list[Panel] | None = None) -> Path:
    """Render a job in this process; returns the output path.

    With ``job.stride = (i, n)`` only frames i, i + n, ... are rendered and written raw
    (uint8, ``frame_shape`` each) to the file descriptor ``job.frame_fd``.

    Args:
        job: The job.
        panels: Its panels from ``check_job`` (loaded and checked here when None).
    """
    if panels is None:
        panels = check_job(job)
    plan = frame_plan(job, panels)
    n = len(plan.times)
    if job.stride is not None:
        first, step = (int(v) for v in job.stride)
        try:
            for p in panels:
                p.open()
            with open(int(job.frame_fd), "wb") as f:  # type: ignore[arg-type]
                for frame in render_frames(panels, plan, range(first, n, step)):
                    f.write(np.ascontiguousarray(frame).data)
        finally:
            for p in panels:
                p.close()
        return job.out
    out = job.out
    from tensegrity_sim.io.progress import Progress

    writer = video_writer(out, plan.fps, job.gif)
    label = f"render {out.name} (x{plan.speed:g})"
    try:
        for p in panels:
            p.open()
        with Progress(n, label, unit="frame", enabled=job.progress) as bar:
            for k, frame in enumerate(render_frames(panels, plan, range(n))):
                writer.append(frame)
                bar.update(k + 1)
        writer.finish()
    except BaseException:
        writer.abort()
        raise
    finally:
        for p in panels:
            p.close()
    return out


def grid_shape(n: int) -> tuple[int, int]:
    """(rows, columns) of the panel grid: one row up to 3 panels, then as square as can be."""
    if n <= 3:
        return 1, n
    cols = math.ceil(math.sqrt(n))
    return math.ceil(n / cols), cols


def side_by_side(imgs: list[np.ndarray]) -> np.ndarray:
    """Panels in a grid (one row for up to 3), thin dark separators; empty cells left grey."""
    rows, cols = grid_shape(len(imgs))
    h, w = imgs[0].shape[:2]
    frame = np.full((rows * h, cols * w, 3), 200, dtype=np.uint8)
    for k, img in enumerate(imgs):
        r, c = divmod(k, cols)
        frame[r * h : (r + 1) * h, c * w : (c + 1) * w] = img[..., :3]
    for c in range(1, cols):
        frame[:, c * w - 1 : c * w + 1] = 40
    for r in range(1, rows):
        frame[r * h - 1 : r * h + 1, :] = 40
    return frame


def worker_command(job: RenderJob) -> list[str]:
    """The command line of a subprocess that renders ``job``: ``python -m tensegrity_sim.render
    --worker JOB`` (``render.gl.worker``), the job as JSON."""
    return [sys.executable, "-m", "tensegrity_sim.render", "--worker", json.dumps(job.to_data())]


def video_writer(out: Path, fps: float, gif: bool) -> Mp4Writer | GifWriter:
    """The writer of a video file: GIF or MP4 (H.264)."""
    return GifWriter(out, fps) if gif else Mp4Writer(out, fps)


def check_job(job: RenderJob) -> list[Panel]:
    """Every input check that needs no GL (so bad input fails fast, before any fallback).

    Returns:
        The job's panels (not opened).
    """
    gif = bool(job.gif)
    check_timing(job.fps, job.speed if job.speed is not None else 1.0, gif)
    check_size(tuple(job.size), gif)
    workers = job.workers
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise RenderError(f"jobs = {workers!r}: allowed a whole number of processes >= 1")
    return make_panels(job.runs, job.size, job.camera, job.shadows)


def _nearest(times: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Index of the logged time nearest each t (times sorted ascending)."""
    t = np.asarray(t, dtype=float)
    if len(times) == 1:
        return np.zeros(t.shape, dtype=int)
    i = np.clip(np.searchsorted(times, t), 1, len(times) - 1)
    return np.where(t - times[i - 1] <= times[i] - t, i - 1, i)
