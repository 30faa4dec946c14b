"""The public render functions: a run folder, a scenario (run first), a compare folder."""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tensegrity_sim.io.store import check_output_dir, check_output_file
from tensegrity_sim.render.gl import dispatch
from tensegrity_sim.render.job import RenderJob
from tensegrity_sim.render.replay import (
    COMPARE_SIZE,
    DEFAULT_FPS,
    DEFAULT_SIZE,
    GIF_FPS,
    GIF_SIZE,
    RenderError,
    check_size,
    check_timing,
    compare_runs,
    output_path,
)

__all__ = ["render_compare", "render_run", "render_scenario"]


def _defaults(fps, size, gif: bool, compare: bool) -> tuple[float, tuple[int, int]]:
    if fps is None:
        fps = GIF_FPS if gif else DEFAULT_FPS
    if size is None:
        size = GIF_SIZE if gif else (COMPARE_SIZE if compare else DEFAULT_SIZE)
    return fps, tuple(size)


def _render(runs: Sequence[tuple[str | None, Path]], default: Path, *, compare: bool, out, fps,
            size, speed, camera: str, progress, gif: bool, shadows: bool,
            workers) -> Path:  # fmt: skip
    """The video of runs (``render_run``'s arguments); ``default``: its file without suffix."""
    path, gif = output_path(out, default, gif)
    check_output_file(path)
    fps, size = _defaults(fps, size, gif, compare)
    progress = sys.stderr.isatty() if progress is None else progress
    return dispatch(RenderJob(runs=tuple(runs), out=path, fps=fps, size=size, speed=speed,
                              camera=camera, progress=progress, gif=gif, shadows=shadows,
                              workers=workers))  # fmt: skip


def render_run(
    run_dir: str | Path,
    out: str | Path | None = None,
    fps: float | None = None,
    size: tuple[int, int] | None = None,
    speed: float | None = None,
    camera: str = "front",
    progress: bool | None = None,
    gif: bool = False,
    *,
    shadows: bool = False,
    workers: int | None = None,
) -> Path:
    """Replay a finished run folder as a video.

    Args:
        run_dir: The run folder (scenario.toml, states.npy, timeseries.csv; summary.json
            optional: its status is shown).
        out: The video file (.mp4 or .gif); ``run_dir/video.mp4`` (``video.gif``) if None.
        fps: Frames per second of the video [1/s]; 30 (MP4) or 10 (GIF) if None.
        size: (width, height) [px], at most ``MAX_SIZE``, even for MP4; 1280x720 (MP4) or
            640x360 (GIF) if None.
        speed: Simulated seconds per second of video (2: twice as fast as real time); None:
            ``auto_speed``, the whole run in about 20 s (``VIDEO_SECONDS``), at least x1.
        camera: A named camera of the scene (``front`` frames the mechanism and the RCM,
            ``close`` the upper cross), or ``fit``: the front view, framed in code to the
            mechanism, path and RCM over the run (closer than ``front``).
        progress: Show a progress bar over frames; by default when stderr is a terminal.
        gif: Write a looping GIF (also implied by an ``out`` ending in .gif).
        shadows: Draw shadows and the floor reflection (about 4x slower on a CPU).
        workers: Rendering processes; None: one per core, fewer for short videos
            (``render.parallel.worker_count``). The frames are the same either way.

    Returns:
        The path of the video written (atomically).

    Raises:
        RenderError: on bad input (folder, camera, size, fps) or when no GL backend works.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():  # before the output check, which would create it
        raise RenderError(f"{run_dir}: no such run folder")
    return _render([(None, run_dir)], run_dir / "video", compare=False, out=out, fps=fps,
                   size=size, speed=speed, camera=camera, progress=progress, gif=gif,
                   shadows=shadows, workers=workers)  # fmt: skip


def render_scenario(
    scenario_path: str | Path,
    out: str | Path | None = None,
    fps: float | None = None,
    size: tuple[int, int] | None = None,
    speed: float | None = None,
    camera: str = "front",
    progress: bool | None = None,
    gif: bool = False,
    *,
    overrides: dict[str, Any] | None = None,
    run_dir: str | Path | None = None,
    shadows: bool = False,
    workers: int | None = None,
) -> Path:
    """Run a scenario's closed loop, write its run folder, then render it.

    ``fps``, ``size``, ``speed``, ``camera``, ``progress``, ``gif``, ``shadows``, ``workers``: as
    for ``render_run``.

    Args:
        scenario_path: The scenario TOML.
        out: The video file; ``<run_dir>/video.mp4`` (``.gif``) if None.
        overrides: Dotted scenario keys -> values (``--set``), e.g. ``{"path.speed": 0.02}``.
        run_dir: Where the run folder goes; next to the video (``<out's folder>/<name>``)
            when ``out`` is given, else ``results/<name>``.

    Returns:
        The path of the video. A run that failed is still rendered up to where it stopped.
    """
    from tensegrity_sim.config.scenario import load_scenario
    from tensegrity_sim.runs.runwriter import check_budget, run_to_folder

    scenario = load_scenario(scenario_path, overrides)
    if run_dir is None:
        run_dir = (Path(out).parent if out is not None else Path("results")) / scenario.name
    path, gif = output_path(out, Path(run_dir) / "video", gif)
    fps, size = _defaults(fps, size, gif, compare=False)
    # Fail on bad video settings before simulating (the camera is checked with the model).
    check_timing(fps, 1.0 if speed is None else speed, gif)
    check_size(size, gif)
    check_output_file(path)
    check_output_dir(run_dir, "run folder")
    check_budget([scenario], run_dir)
    run_to_folder(scenario, run_dir, progress=progress)
    return render_run(run_dir, path, fps, size, speed, camera, progress, gif, shadows=shadows,
                      workers=workers)  # fmt: skip


def render_compare(
    compare_dir: str | Path,
    out: str | Path | None = None,
    fps: float | None = None,
    size: tuple[int, int] | None = None,
    speed: float | None = None,
    camera: str = "front",
    progress: bool | None = None,
    gif: bool = False,
    *,
    shadows: bool = False,
    workers: int | None = None,
) -> Path:
    """Render a compare folder's runs side by side, synchronised in simulated time.

    Each panel is one variant (order: ``compare_runs``), labelled with the variant's name,
    control law and k; a run that ended early holds its last state. ``fps``, ``speed``,
    ``camera``, ``progress``, ``gif``, ``shadows``, ``workers``: as for ``render_run``.

    Args:
        compare_dir: Folder with one run folder per variant and a top-level summary.json.
        out: The video file; ``compare_dir/compare.mp4`` (``.gif``) if None.
        size: (width, height) of each panel [px]; the video is n_variants x width wide.
            960x720 (MP4) or 640x360 (GIF) if None.

    Returns:
        The path of the video.
    """
    compare_dir = Path(compare_dir)
    runs = compare_runs(compare_dir)
    return _render(runs, compare_dir / "compare", compare=True, out=out, fps=fps, size=size,
                   speed=speed, camera=camera, progress=progress, gif=gif, shadows=shadows,
                   workers=workers)  # fmt: skip
