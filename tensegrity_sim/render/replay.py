"""Run folders for replay: loading and checking them, and putting a logged state into a model.

A run folder (``tensegrity-sim run``) holds scenario.toml, states.npy (rows [t, qpos...]) and
timeseries.csv; the replay model is the scene around the scenario's robot, generated exactly as
the closed loop's plant, so a states.npy row applies to it as it is. Also here: the checks of
the video settings (size, frame rate, speed, output file) that need no GL.
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from controllers.errors import TensegrityError
from tensegrity_sim.plant.layout import layout_of

if TYPE_CHECKING:
    import mujoco

    from tensegrity_sim.config.scenario import Scenario

__all__ = [
    "COMPARE_SIZE",
    "DEFAULT_FPS",
    "DEFAULT_SIZE",
    "GIF_FPS",
    "GIF_SIZE",
    "MAX_SIZE",
    "VIDEO_SECONDS",
    "RenderError",
    "Run",
    "auto_speed",
    "check_size",
    "check_timing",
    "compare_runs",
    "load_run",
    "output_path",
    "parse_size",
    "replay_model",
    "set_replay_state",
]

MAX_SIZE = (1920, 1080)
"""Largest image [px]: the generated model's ``<visual><global offwidth offheight>``."""
DEFAULT_SIZE = (1280, 720)
"""Default MP4 size of one run [px]."""
COMPARE_SIZE = (960, 720)
"""Default MP4 size of each panel of a comparison [px] (two runs: 1920 x 720)."""
DEFAULT_FPS = 30.0
"""Default MP4 frame rate [1/s]."""
VIDEO_SECONDS = 20.0
"""Length of a video at the default speed [s]: a clip people watch to the end (and fit on a
slide), long enough to follow the motion; the paper's 120 s run plays at x6, i.e. O_m moves
30 mm/s on screen instead of 5 mm/s."""
GIF_SIZE = (640, 360)
"""Default GIF size of one run or of each panel [px]."""
GIF_FPS = 10.0
"""Default GIF frame rate [1/s] (GIF delays are whole centiseconds: 10 fps is exact)."""

_REQUIRED = ("scenario.toml", "states.npy", "timeseries.csv")


class RenderError(TensegrityError):
    """A video cannot be made: bad input, or no OpenGL backend (the message says which)."""


def replay_model(scenario: Scenario) -> mujoco.MjModel:
    """The scene (lights, floor, RCM site, named cameras) around the scenario's robot.

    The robot is generated from the scenario's params and physics options exactly as the
    closed loop's plant, so states.npy rows (t, qpos...) apply to it as they are.
    """
    import mujoco

    from tensegrity_sim.plant.mjcf import ROBOT_FILE, ModelOptions, robot_xml, scene_xml

    options = ModelOptions.of(scenario.sim, scenario.physics)
    robot = robot_xml(scenario.params, options)
    scene = scene_xml(ROBOT_FILE, tuple(scenario.path.rcm))
    return mujoco.MjModel.from_xml_string(scene, assets={ROBOT_FILE: robot.encode()})


def set_replay_state(model: mujoco.MjModel, data: mujoco.MjData, state: np.ndarray) -> None:
    """Put one states.npy row [t, qpos...] into data and recompute positions (mj_forward)."""
    import mujoco

    state = np.asarray(state, dtype=float)
    if state.shape != (1 + model.nq,):
        raise RenderError(
            f"a replay state has {state.shape[-1]} values; the model needs 1 + nq = "
            f"{1 + model.nq} (t, qpos): the run was written by a different model"
        )
    data.time = state[0]
    data.qpos[:] = state[1:]
    mujoco.mj_forward(model, data)


# --- input ------------------------------------------------------------------------------
@dataclass
class Run:
    """A run folder, loaded."""

    name: str
    folder: Path
    scenario: Scenario
    states: np.ndarray
    series: dict[str, np.ndarray]
    status: str = "ok"
    error: str | None = None


def load_run(folder: str | Path, name: str | None = None) -> Run:
    """Load and check a run folder; ``name`` (default: the scenario's) labels its panel.

    Raises:
        RenderError: if a file is missing, states.npy is not rows of finite numbers, or
            timeseries.csv lacks a column the overlays need.
    """
    from tensegrity_sim.config.scenario import load_scenario
    from tensegrity_sim.runs.results import read_states, read_timeseries

    folder = Path(folder)
    if not folder.is_dir():
        raise RenderError(f"{folder}: no such run folder")
    missing = [f for f in _REQUIRED if not (folder / f).is_file()]
    if missing:
        raise RenderError(
            f"{folder}: not a run folder: missing {', '.join(missing)} (a run folder holds "
            f"{', '.join(_REQUIRED)}; write one with `tensegrity-sim run`)"
        )
    scenario = load_scenario(folder / "scenario.toml")
    states = read_states(folder / "states.npy")
    if len(states) == 0:
        raise RenderError(
            f"{folder / 'states.npy'}: expected rows [t, qpos...] of finite numbers, got an "
            f"array of shape {states.shape}"
        )
    series = read_timeseries(folder / "timeseries.csv")
    cables = layout_of(scenario.params).groups["cable_tension"]  # the paper's: tension_c1, c2
    need = ("t", "x", "y", "phi", "R0_ref", "radius_error", "angle_error", *cables)
    absent = [c for c in need if c not in series]
    if absent:
        raise RenderError(f"{folder / 'timeseries.csv'}: missing columns {', '.join(absent)}")
    if len(series["t"]) == 0:
        raise RenderError(f"{folder / 'timeseries.csv'}: a header and no rows (the run "
                          "stopped before its first tick): nothing to replay")  # fmt: skip
    status, error = "ok", None
    if (folder / "summary.json").is_file():
        from tensegrity_sim.runs.results import read_summary

        s = read_summary(folder)
        status, error = str(s.get("status", "ok")), s.get("error")
    return Run(name or scenario.name, folder, scenario, states, series, status, error)


def compare_runs(compare_dir: str | Path) -> list[tuple[str, Path]]:
    """The (variant name, run folder) pairs of a compare folder, in display order.

    The order is the top-level summary.json's ``variants`` list when it has one (names, or
    tables with a ``name``), else the sorted subfolders that hold a summary.json.

    Raises:
        RenderError: if the folder does not exist, names a variant without a folder, or holds
            no run.
    """
    d = Path(compare_dir)
    if not d.is_dir():
        raise RenderError(f"{d}: no such compare folder")
    names: list[str] | None = None
    top = d / "summary.json"
    if top.is_file():
        try:
            index = json.loads(top.read_text(encoding="utf-8"))
        except json.JSONDecodeError as e:
            raise RenderError(f"{top}: not valid JSON: {e}") from None
        v = index.get("variants") if isinstance(index, dict) else None
        if isinstance(v, list):
            names = [str(x["name"]) if isinstance(x, dict) else str(x) for x in v]
    if names is None:
        names = sorted(p.name for p in d.iterdir() if (p / "summary.json").is_file())
    missing = [n for n in names if not (d / n).is_dir()]
    if missing:
        raise RenderError(
            f"{d}: variants without a run folder: {', '.join(missing)} (complete the "
            "comparison first, e.g. rerun `tensegrity-sim compare`)"
        )
    if not names:
        raise RenderError(
            f"{d}: no runs to compare: expected subfolders with summary.json, scenario.toml, "
            "states.npy, timeseries.csv"
        )
    return [(n, d / n) for n in names]


def parse_size(text: str) -> tuple[int, int]:
    """``"1280x720"`` -> (1280, 720) [px].

    Raises:
        RenderError: if the text is not WIDTHxHEIGHT with positive integers.
    """
    m = re.fullmatch(r"\s*(\d+)\s*[xX×]\s*(\d+)\s*", str(text))
    if not m or int(m[1]) <= 0 or int(m[2]) <= 0:
        raise RenderError(
            f"--size {text!r}: expected WIDTHxHEIGHT in pixels, e.g. 1280x720 (largest "
            f"{MAX_SIZE[0]}x{MAX_SIZE[1]})"
        )
    return int(m[1]), int(m[2])


def check_size(size: tuple[int, int], gif: bool) -> tuple[int, int]:
    """(width, height) [px] as ints, within the offscreen framebuffer, even for an MP4."""
    try:
        w, h = (int(v) for v in size)
    except (TypeError, ValueError):
        raise RenderError(f"size {size!r}: expected (width, height) in pixels") from None
    if w < 16 or h < 16 or w > MAX_SIZE[0] or h > MAX_SIZE[1]:
        raise RenderError(
            f"size {w}x{h}: allowed 16x16 to {MAX_SIZE[0]}x{MAX_SIZE[1]} pixels (the model's "
            "offscreen framebuffer, <visual><global offwidth offheight>)"
        )
    if not gif and (w % 2 or h % 2):
        raise RenderError(
            f"size {w}x{h}: an MP4 (H.264, yuv420p) needs an even width and height, e.g. "
            f"{w + w % 2}x{h + h % 2}"
        )
    return w, h


def check_timing(fps: float, speed: float, gif: bool) -> tuple[float, float]:
    """(fps [1/s], speed [-]) checked; a GIF's fps rounded to whole-centisecond delays."""
    if not (isinstance(fps, int | float) and math.isfinite(fps) and 0 < fps <= 240):
        raise RenderError(f"fps = {fps!r}: allowed a frame rate in (0, 240] [1/s]")
    if gif and fps > 50:
        raise RenderError(
            f"fps = {fps:g} for a GIF: allowed at most 50 (browsers play GIF delays under "
            "20 ms at 100 ms)"
        )
    if not (isinstance(speed, int | float) and math.isfinite(speed) and speed > 0):
        raise RenderError(f"speed = {speed!r}: allowed a finite playback speed > 0")
    if gif:
        fps = 100.0 / max(1, round(100.0 / fps))  # GIF delays are whole centiseconds
    return float(fps), float(speed)


def auto_speed(t_end: float) -> float:
    """The default playback speed: the whole run in about ``VIDEO_SECONDS`` of video.

    Args:
        t_end: Simulated time the video covers [s].

    Returns:
        Simulated seconds per video second: a whole number, at least 1 (never slow motion).
    """
    return float(max(1, round(t_end / VIDEO_SECONDS)))


def output_path(out: str | Path | None, default: Path, gif: bool) -> tuple[Path, bool]:
    """The video file (``default`` + .mp4/.gif when out is None) and whether it is a GIF."""
    path = Path(out) if out is not None else default.with_suffix(".gif" if gif else ".mp4")
    suffix = path.suffix.lower()
    if suffix == ".gif":
        return path, True
    if gif:
        raise RenderError(f"{path}: a GIF must be written to a .gif file")
    if suffix != ".mp4":
        raise RenderError(f"{path}: allowed outputs are .mp4 (H.264) and .gif")
    return path, False
