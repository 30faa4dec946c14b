"""A render job: what to render, as plain data, so it runs here or in worker processes.

``make_job`` builds it, ``check_job`` checks every input that needs no GL, ``execute`` renders
it in this process: for each video frame at simulated time ``t = frame / fps * speed`` the
nearest logged state of each run is drawn, captioned, the panels laid out in a grid, and the
frame appended to the writer. A job with a ``stride`` [i, n] renders only frames i, i + n, ...
and writes them raw to the file descriptor ``frame_fd`` (a worker of ``render.parallel``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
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
    "check_job",
    "execute",
    "frame_plan",
    "frame_shape",
    "grid_shape",
    "make_job",
    "render_frames",
    "side_by_side",
]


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


def frame_plan(job: dict[str, Any], panels: list[Panel]) -> FramePlan:
    """The frames of a job: their times and rows; a ``speed`` of None is ``auto_speed``."""
    gif = bool(job["gif"])
    t_end = max(float(p.run.states[-1, 0]) for p in panels)
    speed = job["speed"] if job["speed"] is not None else auto_speed(t_end)
    fps, speed = check_timing(job["fps"], speed, gif)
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


def execute(job: dict[str, Any], panels: list[Panel] | None = None) -> Path:
    """Render a job (plain data, see ``make_job``) in this process; returns the output path.

    With ``job["stride"] = [i, n]`` only frames i, i + n, ... are rendered and written raw
    (uint8, ``frame_shape`` each) to the file descriptor ``job["frame_fd"]``.

    Args:
        job: The job.
        panels: Its panels from ``check_job`` (loaded and checked here when None).
    """
    gif = bool(job["gif"])
    if panels is None:
        panels = check_job(job)
    plan = frame_plan(job, panels)
    n = len(plan.times)
    if job.get("stride"):
        first, step = (int(v) for v in job["stride"])
        try:
            for p in panels:
                p.open()
            with open(int(job["frame_fd"]), "wb") as f:
                for frame in render_frames(panels, plan, range(first, n, step)):
                    f.write(np.ascontiguousarray(frame).data)
        finally:
            for p in panels:
                p.close()
        return Path(job["out"])
    out = Path(job["out"])
    from tensegrity_sim.io.progress import Progress

    writer: Mp4Writer | GifWriter = GifWriter(out, plan.fps) if gif else Mp4Writer(out, plan.fps)
    label = f"render {out.name} (x{plan.speed:g})"
    try:
        for p in panels:
            p.open()
        with Progress(n, label, unit="frame", enabled=job.get("progress")) as bar:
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


def make_job(
    runs, out: Path, fps, size, speed, camera, progress, gif, shadows, workers: int | None = 1
) -> dict[str, Any]:
    """The job as plain JSON data: runs as [name or None, folder], then the video settings.

    ``speed`` None is ``auto_speed``; ``workers`` is the number of rendering processes (None:
    one per core, fewer for short videos; see ``render.parallel.worker_count``).
    """
    return {
        "runs": [[name, str(folder)] for name, folder in runs],
        "out": str(out),
        "fps": fps,
        "size": list(size),
        "speed": speed,
        "camera": camera,
        "progress": progress,
        "gif": gif,
        "shadows": shadows,
        "workers": workers,
    }


def check_job(job: dict[str, Any]) -> list[Panel]:
    """Every input check that needs no GL (so bad input fails fast, before any fallback).

    Returns:
        The job's panels (not opened).
    """
    gif = bool(job["gif"])
    check_timing(job["fps"], job["speed"] if job["speed"] is not None else 1.0, gif)
    check_size(tuple(job["size"]), gif)
    workers = job.get("workers")
    if workers is not None and not (isinstance(workers, int) and workers >= 1):
        raise RenderError(f"jobs = {workers!r}: allowed a whole number of processes >= 1")
    return make_panels(job)


def _nearest(times: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Index of the logged time nearest each t (times sorted ascending)."""
    t = np.asarray(t, dtype=float)
    if len(times) == 1:
        return np.zeros(t.shape, dtype=int)
    i = np.clip(np.searchsorted(times, t), 1, len(times) - 1)
    return np.where(t - times[i - 1] <= times[i] - t, i - 1, i)
