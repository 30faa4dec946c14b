"""Benchmark of the videos: a comparison's default video against the bare renderer.

``bench_render`` renders a compare folder's default video (``render --compare DIR``) with one
process and with the default number of processes, and times bare ``mujoco.Renderer`` frames
(``update_scene`` + ``render``, no overlays, captions or encoding) of the same model at the
video's frame size, so the table in docs/benchmarks.md says what the overlays, captions,
encoding and processes cost or save.
"""

from __future__ import annotations

import os
import resource
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

from tensegrity_sim.render.api import render_compare
from tensegrity_sim.render.job import RenderJob, check_job, frame_plan, frame_shape
from tensegrity_sim.render.parallel import worker_count
from tensegrity_sim.render.replay import COMPARE_SIZE, DEFAULT_FPS, compare_runs

__all__ = ["RenderBench", "bare_frame_rate", "bench_render"]


class RenderBench(NamedTuple):
    """One benchmark of a comparison's default video.

    Attributes:
        frames: Frames of the video.
        frame_size: (width, height) of a video frame [px].
        panel_size: (width, height) of each run's panel [px].
        speed: The default speed (simulated seconds per video second).
        video_seconds: Length of the video [s].
        workers: Processes of the default (one per core, fewer for short videos).
        bare_fps: Bare ``mujoco.Renderer`` frames per second at the frame size [1/s].
        bare_panel_fps: The same at one panel's size (each frame renders one per run) [1/s].
        one_process: Wall time of the default video with one process [s].
        one_process_cpu: Its CPU time (this process and its children) [s].
        default: Wall time with the default processes [s].
        default_cpu: Its CPU time [s].
    """

    frames: int
    frame_size: tuple[int, int]
    panel_size: tuple[int, int]
    speed: float
    video_seconds: float
    workers: int
    bare_fps: float
    bare_panel_fps: float
    one_process: float
    one_process_cpu: float
    default: float
    default_cpu: float


def _cpu() -> float:
    me, kids = (
        resource.getrusage(resource.RUSAGE_SELF),
        resource.getrusage(resource.RUSAGE_CHILDREN),
    )
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def bare_frame_rate(run_dir: str | Path, size: tuple[int, int], frames: int = 60) -> float:
    """Frames per second of a bare ``mujoco.Renderer`` of the run's replay model at size [px].

    ``update_scene`` + ``render`` from the ``front`` camera, the run's first state, the
    shadows and reflection off as in the videos; after 3 warm-up frames.
    """
    import mujoco

    from tensegrity_sim.render.replay import load_run, replay_model, set_replay_state

    run = load_run(run_dir)
    model = replay_model(run.scenario)
    data = mujoco.MjData(model)
    set_replay_state(model, data, run.states[0])
    r = mujoco.Renderer(model, size[1], size[0])
    try:
        r.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        r.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        for _ in range(3):
            r.update_scene(data, camera="front")
            r.render()
        t0 = time.perf_counter()
        for _ in range(frames):
            r.update_scene(data, camera="front")
            r.render()
        return frames / (time.perf_counter() - t0)
    finally:
        r.close()


def bench_render(compare_dir: str | Path, progress: bool = False) -> RenderBench:
    """Time the compare folder's default video with one process and with the default ones.

    Args:
        compare_dir: A compare folder (``tensegrity-sim compare``).
        progress: Show the renders' progress bars.
    """
    runs = compare_runs(compare_dir)
    job = RenderJob(runs=tuple(runs), out=Path("unused.mp4"), fps=DEFAULT_FPS, size=COMPARE_SIZE,
                    workers=None)  # fmt: skip
    panels = check_job(job)
    plan = frame_plan(job, panels)
    n = len(plan.times)
    h, w, _ = frame_shape(len(panels), COMPARE_SIZE)
    bare = bare_frame_rate(runs[0][1], (w, h))
    bare_panel = bare_frame_rate(runs[0][1], COMPARE_SIZE)
    times = {}
    with tempfile.TemporaryDirectory(prefix="tensegrity-bench-render-") as tmp:
        for label, workers in (("one", 1), ("default", None)):
            c0, t0 = _cpu(), time.perf_counter()
            render_compare(compare_dir, os.path.join(tmp, f"{label}.mp4"), progress=progress,
                           workers=workers)  # fmt: skip
            times[label] = (time.perf_counter() - t0, _cpu() - c0)
    return RenderBench(
        n, (w, h), tuple(COMPARE_SIZE), plan.speed, n / plan.fps, worker_count(n, None), bare,
        bare_panel, *times["one"], *times["default"],
    )  # fmt: skip
