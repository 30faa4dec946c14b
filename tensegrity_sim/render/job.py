"""A render job: what to render, as plain data, so it runs here or in a subprocess.

``make_job`` builds it, ``check_job`` checks every input that needs no GL, ``execute`` renders
it in this process: for each video frame at simulated time ``t = frame / fps * speed`` the
nearest logged state of each run is drawn, captioned, the panels laid out in a grid, and the
frame appended to the writer.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from tensegrity_sim.render.captions import annotate
from tensegrity_sim.render.encode import GifWriter, Mp4Writer
from tensegrity_sim.render.overlays import draw_panel
from tensegrity_sim.render.panels import make_panels
from tensegrity_sim.render.replay import check_size, check_timing

__all__ = ["check_job", "execute", "grid_shape", "make_job", "side_by_side"]


def execute(job: dict[str, Any]) -> Path:
    """Render a job (plain data, see ``make_job``) in this process; returns the output path."""
    gif = bool(job["gif"])
    fps, speed = check_timing(job["fps"], job["speed"], gif)
    size = check_size(tuple(job["size"]), gif)
    panels = make_panels(dict(job, size=list(size)))
    t_end = max(float(p.run.states[-1, 0]) for p in panels)
    n = math.floor(t_end * fps / speed + 1e-9) + 1
    times = np.arange(n) * speed / fps
    rows = []  # per panel: (states row, timeseries row) of every frame
    for p in panels:
        i = _nearest(p.run.states[:, 0], times)
        # The two files log the same ticks; the timeseries row is looked up by time anyway.
        rows.append((i, _nearest(p.run.series["t"], p.run.states[i, 0])))
    out = Path(job["out"])
    legend = size[1] >= 300  # below that the legend would cover the mechanism
    from tensegrity_sim.progress import Progress

    writer: Mp4Writer | GifWriter = GifWriter(out, fps) if gif else Mp4Writer(out, fps)
    label = f"render {out.name}"
    try:
        for p in panels:
            p.open()
        t0 = time.perf_counter()
        with Progress(n, label, enabled=job.get("progress")) as bar:
            for k, t in enumerate(times):
                imgs = []
                for p, (i, j) in zip(panels, rows, strict=True):
                    img = draw_panel(p, int(i[k]), int(j[k]))
                    imgs.append(annotate(img, p, int(j[k]), float(t), legend))
                frame = imgs[0] if len(imgs) == 1 else side_by_side(imgs)
                writer.append(frame)
                rate = (k + 1) / max(time.perf_counter() - t0, 1e-9)
                bar.update(k + 1, f"frame {k + 1}/{n}  {rate:5.1f} frames/s", force=k + 1 == n)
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


def make_job(runs, out: Path, fps, size, speed, camera, progress, gif, shadows) -> dict[str, Any]:
    """The job as plain JSON data: runs as [name or None, folder], then the video settings."""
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
    }


def check_job(job: dict[str, Any]) -> None:
    """Every input check that needs no GL (so bad input fails fast, before any fallback)."""
    gif = bool(job["gif"])
    check_timing(job["fps"], job["speed"], gif)
    check_size(tuple(job["size"]), gif)
    make_panels(job)


def _nearest(times: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Index of the logged time nearest each t (times sorted ascending)."""
    t = np.asarray(t, dtype=float)
    if len(times) == 1:
        return np.zeros(t.shape, dtype=int)
    i = np.clip(np.searchsorted(times, t), 1, len(times) - 1)
    return np.where(t - times[i - 1] <= times[i] - t, i - 1, i)
