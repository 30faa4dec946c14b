"""Offscreen videos of finished runs and of comparisons (MP4 H.264 or GIF).

A run folder is replayed, not simulated again: for each video frame at simulated time
``t = frame / fps * speed`` the nearest logged state of ``states.npy`` is put into the model
(qpos, then ``mj_forward``) and drawn by ``mujoco.Renderer`` from one of the scene's named
cameras (``front``, ``close``) or a front view framed in code (``fit``), with overlays added
to the renderer's scene after ``update_scene``:

* the reference path (the scenario's ``RcmPath`` mapped to poses; the paper's (x, y) plane is
  MuJoCo's x-z plane), the end-effector trace so far (logged x, y), the reference point x*(t);
* the tool axis from O_m along ``tool_axis(phi, convention)`` up to R0* + 4 cm, through the RCM
  (the model's own tool stub lies along the platform normal, which is the tool only in the
  ``normal`` convention, so it is hidden);
* the RCM (the scene's red site, plus a crosshair); slack cables (logged pull <= 1e-6 N) drawn
  thin and grey instead of dark blue;
* a caption (name, time [s], control law, k in the scenario's units, radius error [mm], angle
  error [deg]) and a legend, drawn on the image with Pillow.

OpenGL: ``MUJOCO_GL`` defaults to ``egl`` (headless; Mesa renders on the CPU without a GPU).
The backend is fixed when ``mujoco`` is first imported, so when the renderer cannot be created
in this process, the other backends are probed in a subprocess and the rendering runs in a
subprocess with the first that works (``python -m tensegrity_sim.render --worker JOB``); when
none works, ``RenderError`` says what to install.
"""

from __future__ import annotations

import os

# Must precede the first `import mujoco` of the process (the backend is chosen at import).
os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import io
import itertools
import json
import math
import re
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from controllers.errors import TensegrityError

if TYPE_CHECKING:
    import mujoco

    from tensegrity_sim.scenario import Scenario

__all__ = [
    "COMPARE_SIZE",
    "DEFAULT_FPS",
    "DEFAULT_SIZE",
    "FIT",
    "GIF_FPS",
    "GIF_SIZE",
    "MAX_SIZE",
    "SLACK_TENSION",
    "RenderError",
    "add_render_parser",
    "cmd_render",
    "compare_runs",
    "parse_size",
    "render_compare",
    "render_run",
    "render_scenario",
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
GIF_SIZE = (640, 360)
"""Default GIF size of one run or of each panel [px]."""
GIF_FPS = 10.0
"""Default GIF frame rate [1/s] (GIF delays are whole centiseconds: 10 fps is exact)."""
SLACK_TENSION = 1e-6
"""A cable whose logged pull is at or below this is drawn slack [N]."""

_REQUIRED = ("scenario.toml", "states.npy", "timeseries.csv")
_UMASK = os.umask(0)  # read the umask (it can only be read by setting it) ...
os.umask(_UMASK)  # ... and put it back: videos get the usual file permissions
_INSTALL = (
    "install an OpenGL backend for offscreen rendering: EGL (preferred; GPU or Mesa on the "
    "CPU), on Debian/Ubuntu `sudo apt-get install libegl1 libgl1-mesa-dri`, or OSMesa "
    "(software), `sudo apt-get install libosmesa6`; MUJOCO_GL=egl|osmesa selects the backend"
)

# Overlay colours (RGBA) and widths at 720 px image height [px]; scaled with the height.
_REF_RGBA = (0.05, 0.06, 0.09, 1.0)
_TRACE_RGBA = (0.90, 0.10, 0.70, 1.0)
_AXIS_RGBA = (0.85, 0.08, 0.08, 1.0)
_RCM_RGBA = (0.0, 0.0, 0.0, 1.0)
_SLACK_RGBA = (0.62, 0.62, 0.62, 0.7)
_REF_PX, _TRACE_PX, _AXIS_PX, _RCM_PX, _MARK_PX, _CROSS_PX = 5.0, 2.5, 2.5, 2.5, 5.0, 12.0
# Overlays are moved this far towards the camera along each point's line of sight [m]: they
# are drawn in front of the bodies (at most 15 mm in front of the plane) and still project onto
# the same pixels; each layer a few mm nearer than the one it covers (no z-fighting).
_SHIFT_REF, _SHIFT_TRACE, _SHIFT_AXIS, _SHIFT_MARK = 0.030, 0.034, 0.032, 0.038
_AXIS_BEYOND = 0.04  # the tool axis is drawn to R0* + this, past the RCM [m]
_MAX_TRACE = 600  # most trace segments per panel (a 150 s run logs 37 500 rows)


class RenderError(TensegrityError):
    """A video cannot be made: bad input, or no OpenGL backend (the message says which)."""


# --- model and replay -------------------------------------------------------------------
def _mujoco():
    import mujoco

    return mujoco


def replay_model(scenario: Scenario) -> mujoco.MjModel:
    """The scene (lights, floor, RCM site, named cameras) around the scenario's robot.

    The robot is generated from the scenario's params and physics options exactly as the
    closed loop's plant, so states.npy rows (t, qpos...) apply to it as they are.
    """
    from tensegrity_sim.mjcf import ROBOT_FILE, ModelOptions, robot_xml, scene_xml

    mujoco = _mujoco()
    options = ModelOptions(timestep=scenario.sim.timestep, gravity=scenario.sim.gravity)
    robot = robot_xml(scenario.params, options)
    scene = scene_xml(ROBOT_FILE, tuple(scenario.path.rcm))
    return mujoco.MjModel.from_xml_string(scene, assets={ROBOT_FILE: robot.encode()})


def set_replay_state(model: mujoco.MjModel, data: mujoco.MjData, state: np.ndarray) -> None:
    """Put one states.npy row [t, qpos...] into data and recompute positions (mj_forward)."""
    mujoco = _mujoco()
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
class _Run:
    """A run folder, loaded."""

    name: str
    folder: Path
    scenario: Scenario
    states: np.ndarray
    series: dict[str, np.ndarray]
    status: str = "ok"
    error: str | None = None


def _load_run(folder: str | Path, name: str | None = None) -> _Run:
    from tensegrity_sim.results import read_timeseries
    from tensegrity_sim.scenario import load_scenario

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
    try:
        states = np.load(folder / "states.npy", allow_pickle=False)
    except ValueError as e:
        raise RenderError(f"{folder / 'states.npy'}: not a plain numpy array: {e}") from None
    if states.ndim != 2 or len(states) == 0 or not np.isfinite(states).all():
        raise RenderError(
            f"{folder / 'states.npy'}: expected rows [t, qpos...] of finite numbers, got an "
            f"array of shape {states.shape}"
        )
    series = read_timeseries(folder / "timeseries.csv")
    need = ("t", "x", "y", "phi", "R0_ref", "radius_error", "angle_error", "tension_c1",
            "tension_c2")  # fmt: skip
    absent = [c for c in need if c not in series]
    if absent or len(series["t"]) == 0:
        raise RenderError(
            f"{folder / 'timeseries.csv'}: missing columns {', '.join(absent) or '(no rows)'}"
        )
    status, error = "ok", None
    if (folder / "summary.json").is_file():
        from tensegrity_sim.results import read_summary

        s = read_summary(folder)
        status, error = str(s.get("status", "ok")), s.get("error")
    return _Run(name or scenario.name, folder, scenario, states, series, status, error)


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


def _check_size(size: tuple[int, int], gif: bool) -> tuple[int, int]:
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


def _check_timing(fps: float, speed: float, gif: bool) -> tuple[float, float]:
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


def _output(out: str | Path | None, default: Path, gif: bool) -> tuple[Path, bool]:
    path = Path(out) if out is not None else default.with_suffix(".gif" if gif else ".mp4")
    suffix = path.suffix.lower()
    if suffix == ".gif":
        return path, True
    if gif:
        raise RenderError(f"{path}: a GIF must be written to a .gif file")
    if suffix != ".mp4":
        raise RenderError(f"{path}: allowed outputs are .mp4 (H.264) and .gif")
    return path, False


# --- drawing ----------------------------------------------------------------------------
@dataclass
class _Panel:
    """One run as drawn: its model, camera, overlays and caption (no GL until ``open``).

    Attributes:
        run: The run folder's content.
        model: Its replay model (tool stub hidden; cable styles changed per frame).
        data: The replay data.
        view: The camera drawn from: a model camera id, or a free ``MjvCamera`` (``fit``).
        size: (width, height) [px].
        shadows: Shadows and reflections on.
        ref_pts: Reference path, world coordinates moved towards the camera [m], (n, 3).
        trace_pts: Decimated logged O_m positions, likewise [m], (n, 3).
        trace_t: Their times [s], (n,).
        cam_pos: Camera position [m], (3,).
        m_per_px: Metres per pixel in the plane of the RCM [m].
        cables: Tendon ids of cables c1, c2.
        cable_rgba: The model's cable colours, (2, 4).
        cable_width: The model's cable widths [m], (2,).
        renderer: The mujoco.Renderer once opened.
    """

    run: _Run
    model: Any
    data: Any
    view: Any
    size: tuple[int, int]
    shadows: bool
    ref_pts: np.ndarray
    trace_pts: np.ndarray
    trace_t: np.ndarray
    cam_pos: np.ndarray
    m_per_px: float
    cables: tuple[int, int]
    cable_rgba: np.ndarray
    cable_width: np.ndarray
    renderer: Any = None

    def open(self) -> None:
        """Create the renderer (needs a working GL backend)."""
        mujoco = _mujoco()
        w, h = self.size
        self.renderer = mujoco.Renderer(self.model, h, w)
        flags = self.renderer.scene.flags
        # Shadows cost ~4x the frame time with Mesa on the CPU and clutter the floor; the
        # mirror-like floor reflection doubles the mechanism: both off unless asked for.
        flags[mujoco.mjtRndFlag.mjRND_SHADOW] = self.shadows
        flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = self.shadows

    def close(self) -> None:
        """Free the renderer's GL context."""
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None


def _name2id(model, kind: str, name: str) -> int:
    mujoco = _mujoco()
    return mujoco.mj_name2id(model, getattr(mujoco.mjtObj, f"mjOBJ_{kind}"), name)


def _camera_names(model) -> list[str]:
    return [model.camera(i).name for i in range(model.ncam)]


FIT = "fit"
"""Camera name for a view computed in code: front-on, framing the runs' mechanism, path and RCM."""
_FIT_MARGIN = 0.06  # of the framed extent, each side
_FIT_TOP = 0.22  # extra room above (of the extent) for the caption [-]


def _prepare_model(run: _Run) -> tuple[Any, Any]:
    """The run's replay model and data (tool stub hidden), checked against states.npy."""
    mujoco = _mujoco()
    model = replay_model(run.scenario)
    if run.states.shape[1] != 1 + model.nq:
        raise RenderError(
            f"{run.folder / 'states.npy'}: rows of {run.states.shape[1]} values; the model "
            f"needs 1 + nq = {1 + model.nq} (t, qpos): written by a different model version"
        )
    # The model's tool stub is the platform normal: hide it (group 5 is not drawn by default),
    # the convention's tool axis is drawn instead.
    for kind, name in (("GEOM", "tool"), ("SITE", "tool_tip")):
        i = _name2id(model, kind, name)
        if i >= 0:
            getattr(model, f"{kind.lower()}_group")[i] = 5
    data = mujoco.MjData(model)
    set_replay_state(model, data, run.states[0])
    return model, data


def _extent(run: _Run, model, data, samples: int = 24) -> np.ndarray:
    """Bounding box [[xmin, zmin], [xmax, zmax]] [m] of what is drawn over the run."""
    from tensegrity_sim.path import pose_from_rcm, tool_axis

    mujoco = _mujoco()
    G = mujoco.mjtGeom
    shown = [
        g
        for g in range(model.ngeom)
        if model.geom_type[g] != G.mjGEOM_PLANE and model.geom_group[g] <= 2
    ]
    pts = []
    for i in np.unique(np.linspace(0, len(run.states) - 1, samples).round().astype(int)):
        set_replay_state(model, data, run.states[i])
        for g in shown:
            sz = model.geom_size[g]
            t = model.geom_type[g]
            if t == G.mjGEOM_BOX:
                half = sz
            elif t in (G.mjGEOM_CAPSULE, G.mjGEOM_CYLINDER):
                half = np.array([sz[0], sz[0], sz[1] + sz[0]])
            else:
                half = np.full(3, sz[0])
            reach = np.abs(data.geom_xmat[g].reshape(3, 3)) @ half
            pts += [data.geom_xpos[g] - reach, data.geom_xpos[g] + reach]
    set_replay_state(model, data, run.states[0])
    xz = np.array(pts)[:, [0, 2]]
    path, s = run.scenario.path, run.series
    rp = path.points(5e-3)
    ref = pose_from_rcm(rp[:, 0], rp[:, 1], path.rcm, path.convention)[:, :2]
    tips = np.stack([s["x"], s["y"]], -1) + (s["R0_ref"] + _AXIS_BEYOND)[:, None] * tool_axis(
        s["phi"], path.convention
    )
    allpts = np.concatenate([xz, ref, tips, [path.rcm]])
    return np.stack([allpts.min(0), allpts.max(0)])


def _fit_camera(box: np.ndarray, size: tuple[int, int], fovy_deg: float):
    """A free camera looking along +y (like ``front``) that frames box [m] in size [px]."""
    mujoco = _mujoco()
    (x0, z0), (x1, z1) = box
    ext = max(x1 - x0, z1 - z0)
    x0, x1 = x0 - _FIT_MARGIN * ext, x1 + _FIT_MARGIN * ext
    z0, z1 = z0 - _FIT_MARGIN * ext, z1 + (_FIT_MARGIN + _FIT_TOP) * ext
    tan = math.tan(math.radians(fovy_deg) / 2)
    aspect = size[0] / size[1]
    dist = max(0.5 * (z1 - z0) / tan, 0.5 * (x1 - x0) / (tan * aspect))
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = [0.5 * (x0 + x1), 0.0, 0.5 * (z0 + z1)]
    cam.distance = dist
    cam.azimuth, cam.elevation = 90.0, 0.0  # forward = (0, 1, 0): the front camera's axis
    return cam


def _make_panels(job: dict[str, Any]) -> list[_Panel]:
    """Load the job's runs and set up one panel each (no GL)."""
    size, camera = tuple(job["size"]), str(job["camera"])
    runs = [_load_run(folder, name) for name, folder in job["runs"]]
    built = [(run, *_prepare_model(run)) for run in runs]
    fit = None
    if camera == FIT:
        # One view for every panel (the union of their extents): comparisons share a scale.
        boxes = np.array([_extent(run, m, d) for run, m, d in built])
        box = np.stack([boxes[:, 0].min(0), boxes[:, 1].max(0)])
        fit = _fit_camera(box, size, float(built[0][1].vis.global_.fovy))
    return [_make_panel(run, m, d, camera, size, bool(job["shadows"]), fit) for run, m, d in built]


def _make_panel(run: _Run, model, data, camera: str, size, shadows: bool, fit) -> _Panel:
    from tensegrity_sim.path import pose_from_rcm

    most = (int(model.vis.global_.offwidth), int(model.vis.global_.offheight))
    if size[0] > most[0] or size[1] > most[1]:
        raise RenderError(
            f"size {size[0]}x{size[1]}: the model allows at most {most[0]}x{most[1]} "
            "(<visual><global offwidth offheight>)"
        )

    rcm = run.scenario.path.rcm
    rcm3 = np.array([rcm[0], 0.0, rcm[1]])
    if fit is not None:
        forward = np.array([0.0, 1.0, 0.0])
        cam_pos = np.array(fit.lookat) - fit.distance * forward
        fovy = math.radians(float(model.vis.global_.fovy))
        view: Any = fit
    else:
        cam_id = _name2id(model, "CAMERA", camera)
        if cam_id < 0:
            raise RenderError(
                f"camera {camera!r}: the model's cameras are "
                f"{', '.join(_camera_names(model))}, or {FIT!r} (framed in code)"
            )
        cam_pos = data.cam_xpos[cam_id].copy()
        forward = -data.cam_xmat[cam_id].reshape(3, 3)[:, 2]
        fovy = math.radians(float(model.cam_fovy[cam_id]))
        view = cam_id
    # Metres per pixel in the RCM's plane: overlay widths are given in pixels.
    depth = float(np.dot(rcm3 - cam_pos, forward))
    m_per_px = 2.0 * max(depth, 1e-3) * math.tan(fovy / 2) / size[1]

    path = run.scenario.path
    rp = path.points(max(1e-3, 6.0 * m_per_px))  # ~6 px chords: smooth arcs, few geoms
    ref = pose_from_rcm(rp[:, 0], rp[:, 1], rcm, path.convention)
    s = run.series
    idx = _decimate(s["x"], s["y"], 3.0 * m_per_px, _MAX_TRACE)  # ~3 px apart
    cables = (model.tendon("cable_c1").id, model.tendon("cable_c2").id)
    return _Panel(
        run=run,
        model=model,
        data=data,
        view=view,
        size=size,
        shadows=shadows,
        ref_pts=_towards(cam_pos, _xz(ref[:, 0], ref[:, 1]), _SHIFT_REF),
        trace_pts=_towards(cam_pos, _xz(s["x"][idx], s["y"][idx]), _SHIFT_TRACE),
        trace_t=s["t"][idx],
        cam_pos=cam_pos,
        m_per_px=m_per_px,
        cables=cables,
        cable_rgba=model.tendon_rgba[list(cables)].copy(),
        cable_width=model.tendon_width[list(cables)].copy(),
    )


def _xz(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The paper's plane (x, y) -> MuJoCo's (x, 0, z), shape (n, 3)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    return np.stack([x, np.zeros_like(x), y], axis=-1)


def _towards(cam_pos: np.ndarray, pts: np.ndarray, shift: float) -> np.ndarray:
    """Points moved ``shift`` [m] towards the camera along their lines of sight [m]."""
    v = cam_pos - pts
    dist = np.linalg.norm(v, axis=-1, keepdims=True)
    return pts + v * (shift / np.maximum(dist, 1e-9))


def _decimate(x: np.ndarray, y: np.ndarray, spacing: float, most: int) -> np.ndarray:
    """Indices of points at least ``spacing`` apart along the curve (first and last kept)."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    spacing = max(spacing, s[-1] / most)
    if s[-1] <= 0:
        return np.array([0, len(x) - 1])
    keep = np.searchsorted(s, np.arange(0.0, s[-1], spacing))
    return np.unique(np.concatenate([keep, [len(x) - 1]]))


def _nearest(times: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Index of the logged time nearest each t (times sorted ascending)."""
    t = np.asarray(t, dtype=float)
    if len(times) == 1:
        return np.zeros(t.shape, dtype=int)
    i = np.clip(np.searchsorted(times, t), 1, len(times) - 1)
    return np.where(t - times[i - 1] <= times[i] - t, i - 1, i)


def _add_geom(scene, kind: int, rgba, pos, size, mat=None) -> bool:
    """Append a decor geom to the renderer's scene; False (nothing added) when it is full."""
    mujoco = _mujoco()
    if scene.ngeom >= scene.maxgeom:
        return False
    g = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(
        g,
        kind,
        np.asarray(size, dtype=float),
        np.asarray(pos, dtype=float),
        np.eye(3).ravel() if mat is None else np.asarray(mat, dtype=float),
        np.asarray(rgba, dtype=np.float32),
    )
    g.category = mujoco.mjtCatBit.mjCAT_DECOR  # not a model object
    g.emission, g.specular = 0.35, 0.0  # flat-looking colour whatever the lights
    scene.ngeom += 1
    return True


def _ribbon(scene, a: np.ndarray, b: np.ndarray, width: float, rgba, cam: np.ndarray) -> bool:
    """A flat box from a to b [m], ``width`` wide [m], its broad face towards the camera.

    Why not mjGEOM_LINE: with Mesa (llvmpipe) wide GL lines get wrong depths (the skybox and
    sites showed through them, bars hid them); and capsules cost ~900 triangles each.
    """
    mujoco = _mujoco()
    d = b - a
    length = float(np.linalg.norm(d))
    if length <= 0.0:
        return True
    e1 = d / length
    v = cam - 0.5 * (a + b)
    e2 = v - np.dot(v, e1) * e1
    n2 = float(np.linalg.norm(e2))
    if n2 <= 0.0:
        return True  # seen end-on: nothing to draw
    e2 /= n2
    mat = np.column_stack([e1, e2, np.cross(e1, e2)]).ravel()
    # Half a width of overlap at each end closes the joints of a polyline.
    size = [0.5 * (length + width), 1e-4, 0.5 * width]
    return _add_geom(scene, mujoco.mjtGeom.mjGEOM_BOX, rgba, 0.5 * (a + b), size, mat)


def _polyline(scene, pts: np.ndarray, width: float, rgba, cam: np.ndarray) -> None:
    for a, b in itertools.pairwise(pts):
        if not _ribbon(scene, a, b, width, rgba, cam):
            return


def _style_cables(p: _Panel, j: int) -> None:
    """Cables whose logged pull at timeseries row j is <= SLACK_TENSION: grey and thinner."""
    m, s = p.model, p.run.series
    for k, (tid, col) in enumerate(zip(p.cables, ("tension_c1", "tension_c2"), strict=True)):
        slack = s[col][j] <= SLACK_TENSION
        m.tendon_rgba[tid] = _SLACK_RGBA if slack else p.cable_rgba[k]
        m.tendon_width[tid] = 0.5 * p.cable_width[k] if slack else p.cable_width[k]


def _draw_panel(p: _Panel, i: int, j: int) -> np.ndarray:
    """Render states row i (timeseries row j) of the panel's run -> (h, w, 3) uint8."""
    from tensegrity_sim.path import tool_axis

    mujoco = _mujoco()
    run, s = p.run, p.run.series
    set_replay_state(p.model, p.data, run.states[i])
    _style_cables(p, j)

    r = p.renderer
    r.update_scene(p.data, camera=p.view)
    scene, cam = r.scene, p.cam_pos
    px = max(p.size[1] / 720.0, 0.5) * p.m_per_px  # widths are given in pixels at 720 p
    _polyline(scene, p.ref_pts, _REF_PX * px, _REF_RGBA, cam)
    done = p.trace_pts[p.trace_t <= s["t"][j]]
    now = _towards(cam, _xz([s["x"][j]], [s["y"][j]]), _SHIFT_TRACE)
    _polyline(scene, np.concatenate([done, now]), _TRACE_PX * px, _TRACE_RGBA, cam)
    # Reference point x*(t): a small dark sphere on the path.
    if "x_ref" in s and "y_ref" in s:
        ref_now = _towards(cam, _xz([s["x_ref"][j]], [s["y_ref"][j]]), _SHIFT_MARK)[0]
        sphere = mujoco.mjtGeom.mjGEOM_SPHERE
        _add_geom(scene, sphere, _REF_RGBA, ref_now, [_MARK_PX * px] * 3)
    # Tool axis from O_m towards (and a little past) the RCM.
    om = np.array([s["x"][j], s["y"][j]])
    axis = tool_axis(s["phi"][j], run.scenario.path.convention)
    tip = om + (s["R0_ref"][j] + _AXIS_BEYOND) * axis
    a, b = _towards(cam, _xz([om[0], tip[0]], [om[1], tip[1]]), _SHIFT_AXIS)
    _ribbon(scene, a, b, _AXIS_PX * px, _AXIS_RGBA, cam)
    # RCM crosshair (the scene's red site marks the point itself).
    rcm = run.scenario.path.rcm
    c = _towards(cam, _xz([rcm[0]], [rcm[1]]), _SHIFT_MARK)[0]
    for d in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])):
        arm = _CROSS_PX * px * d
        _ribbon(scene, c - arm, c + arm, _RCM_PX * px, _RCM_RGBA, cam)
    return r.render()


# --- caption and legend -----------------------------------------------------------------
_FONTS: dict[int, Any] = {}


def _font(size: int):
    """DejaVu Sans from matplotlib (has ², °, φ), else Pillow's default font."""
    if size not in _FONTS:
        from PIL import ImageFont

        try:
            import matplotlib

            path = Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"
            _FONTS[size] = ImageFont.truetype(str(path), size)
        except (ImportError, OSError):
            _FONTS[size] = ImageFont.load_default(size)
    return _FONTS[size]


def _k_text(scenario: Scenario) -> str:
    c = scenario.controller
    if c.law == "pinv":
        return "no k (no null-space term)"
    if c.law == "global_plan":
        return f"k_q = {c.k_q:g} 1/s, plan on {c.cost}"
    mant, exp = f"{c.k:.3e}".split("e")
    mant = mant.rstrip("0").rstrip(".")
    k = "0" if c.k == 0 else (f"{mant}e{int(exp)}" if abs(int(exp)) >= 3 else f"{c.k:g}")
    energy = c.cost == "spring_energy"
    if c.units == "paper":
        unit = "mm/(N s)" if energy else "mm²/s"
    else:
        unit = "m/(N s)" if energy else "m²/s"
    return f"k = {k} {unit}"


def _law_text(scenario: Scenario) -> str:
    law = scenario.controller.law
    if law == "gradient_projection" and scenario.controller.k == 0:
        return "gradient projection with k = 0 = Eq. 13"
    if law == "sns":
        return f"hard limits (SNS, {scenario.controller.margin * 1e3:g} mm margin)"
    if law == "global_plan":
        return "global plan (DP over the self-motion)"
    return {"pinv": "pseudo-inverse (Eq. 13)",
            "gradient_projection": "gradient projection (Eq. 14)"}.get(law, law)  # fmt: skip


def _annotate(img: np.ndarray, p: _Panel, j: int, t: float, legend: bool) -> np.ndarray:
    """Caption (top left) and legend (bottom left) drawn on the panel image.

    Args:
        img: The rendered panel, (h, w, 3) uint8.
        p: The panel.
        j: The timeseries row shown.
        t: Video time, as simulated time [s].
        legend: Draw the legend.
    """
    from PIL import Image, ImageDraw

    run, s = p.run, p.run.series
    h = img.shape[0]
    fs = max(8, round(h / 34))
    font = _font(fs)
    im = Image.fromarray(img)
    draw = ImageDraw.Draw(im, "RGBA")
    ended = t > run.states[-1, 0] + 0.5 * _tick(run)
    status = "" if run.status == "ok" else f"  [{run.status}]"
    lines = [
        f"{run.name}{status}",
        f"t = {t:.2f} s" + (f"  (run ended at {run.states[-1, 0]:.2f} s)" if ended else ""),
        f"{_law_text(run.scenario)},  {_k_text(run.scenario)}",
        f"radius error {s['radius_error'][j] * 1e3:.3f} mm,  "
        f"angle error {math.degrees(s['angle_error'][j]):.3f}°",
    ]
    pad, gap = max(4, fs // 3), max(2, fs // 5)
    _text_box(draw, (pad, pad), lines, font, fs, pad, gap)
    if legend:
        _legend(draw, h, max(9, round(0.8 * fs)))
    return np.asarray(im)


def _legend(draw, h: int, fs: int) -> None:
    """The overlays' legend in the bottom left corner, in font size fs [px]."""
    items = [
        ("line", _REF_RGBA, "reference path, x*(t) ●"),
        ("line", _TRACE_RGBA, "end-effector trace (logged x, y)"),
        ("line", _AXIS_RGBA, "tool axis (through the RCM)"),
        ("cross", _RCM_RGBA, "RCM"),
        ("line", _SLACK_RGBA, "slack cable (pull ≤ 1e-6 N)"),
    ]
    font = _font(fs)
    pad, gap = max(4, fs // 3), max(2, fs // 5)
    swatch, lh, lw = 2 * fs, fs + gap, max(2, round(fs / 6))
    y0 = h - pad - len(items) * lh - 2 * pad
    width = swatch + pad + max(draw.textlength(text, font=font) for *_, text in items)
    draw.rectangle([pad, y0, pad + width + 2 * pad, h - pad], fill=(255, 255, 255, 190))
    x0 = 2 * pad
    for k, (kind, rgba, text) in enumerate(items):
        y = y0 + pad + k * lh + lh // 2
        col = tuple(round(255 * c) for c in rgba[:3])
        if kind == "cross":
            cx, r = x0 + swatch // 2, max(2, fs // 6)
            draw.line([cx - fs // 2, y, cx + fs // 2, y], fill=col, width=lw)
            draw.line([cx, y - fs // 2, cx, y + fs // 2], fill=col, width=lw)
            draw.ellipse([cx - r, y - r, cx + r, y + r], fill=(217, 26, 26))
        else:
            draw.line([x0, y, x0 + swatch, y], fill=col, width=lw)
        draw.text((x0 + swatch + pad, y), text, fill=(20, 20, 20), font=font, anchor="lm")


def _text_box(draw, xy, lines, font, fs: int, pad: int, gap: int) -> None:
    x, y = xy
    width = max(draw.textlength(line, font=font) for line in lines)
    height = len(lines) * (fs + gap) - gap
    draw.rectangle([x, y, x + width + 2 * pad, y + height + 2 * pad], fill=(255, 255, 255, 200))
    for k, line in enumerate(lines):
        font_k = font if k else _font(round(fs * 1.1))
        draw.text((x + pad, y + pad + k * (fs + gap)), line, fill=(10, 10, 10), font=font_k)


def _tick(run: _Run) -> float:
    t = run.states[:, 0]
    return float(np.median(np.diff(t))) if len(t) > 1 else 0.0


# --- writers ----------------------------------------------------------------------------
class _Mp4:
    """H.264 / yuv420p through imageio's ffmpeg plugin, to a temporary file renamed at the end."""

    def __init__(self, path: Path, fps: float) -> None:
        import imageio.v2 as iio

        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".mp4", dir=path.parent)
        os.close(fd)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600
        self.path, self.tmp = path, Path(tmp)
        self.writer = iio.get_writer(
            self.tmp, format="FFMPEG", mode="I", fps=fps, codec="libx264",
            pixelformat="yuv420p",  # what QuickTime, browsers and slides play
            macro_block_size=2,  # sizes are even: never let imageio rescale the frames
            quality=8, ffmpeg_log_level="error",
        )  # fmt: skip

    def append(self, frame: np.ndarray) -> None:
        self.writer.append_data(frame)

    def finish(self) -> None:
        self.writer.close()
        os.replace(self.tmp, self.path)

    def abort(self) -> None:
        try:
            self.writer.close()
        finally:
            self.tmp.unlink(missing_ok=True)


class _Gif:
    """Looping GIF with one palette for all frames (no colour flicker)."""

    def __init__(self, path: Path, fps: float) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path, self.delay = path, round(1000.0 / fps)
        self.frames: list[Any] = []
        self.palette = None

    @staticmethod
    def _palette(first) -> Any:
        """Shading ramps of the model's and overlays' colours, the rest from the first frame.

        An adaptive palette of the first frame alone spends its entries on the background and
        floor and lacks the trace (not drawn yet) and the shades of a tilted platform.
        """
        from PIL import Image

        from tensegrity_sim import mjcf

        keys = [mjcf.GREEN, mjcf.GREEN_DARK, mjcf.BLUE, mjcf.SPRING, mjcf.CABLE, mjcf.GREY,
                mjcf.NODE, (0.35, 0.75, 0.80), (0.30, 0.45, 0.95), (0.9, 0.1, 0.1), _REF_RGBA,
                _TRACE_RGBA, _AXIS_RGBA, _SLACK_RGBA]  # fmt: skip
        ramps = []
        for c in keys:
            c = np.asarray(c[:3], dtype=float)
            ramps += [np.clip(c * f, 0, 1) for f in (0.35, 0.5, 0.65, 0.8, 0.95, 1.1)]
            ramps += [c + (1 - c) * w for w in (0.3, 0.6)]
        fixed = [round(255 * v) for c in ramps for v in c]
        n_adaptive = 255 - len(ramps)
        adaptive = first.quantize(colors=n_adaptive, method=Image.Quantize.MEDIANCUT)
        colours = fixed + adaptive.getpalette()[: 3 * n_adaptive]
        pal = Image.new("P", (1, 1))
        pal.putpalette(colours + [255, 255, 255] * (256 - len(colours) // 3))
        return pal

    def append(self, frame: np.ndarray) -> None:
        from PIL import Image

        im = Image.fromarray(frame)
        if self.palette is None:
            self.palette = self._palette(im)
        # Nearest palette colour, no dithering: flat areas stay flat and the file small.
        self.frames.append(im.quantize(palette=self.palette, dither=Image.Dither.NONE))

    def finish(self) -> None:
        from tensegrity_sim.store import atomic_write_bytes

        buf = io.BytesIO()
        first, *rest = self.frames
        first.save(buf, format="GIF", save_all=True, append_images=rest, duration=self.delay,
                   loop=0, optimize=False)  # fmt: skip
        atomic_write_bytes(self.path, buf.getvalue())

    def abort(self) -> None:
        self.frames.clear()


# --- the job: what to render, runnable here or in a subprocess --------------------------
def _execute(job: dict[str, Any]) -> Path:
    """Render a job (plain data, see ``_job``) in this process; returns the output path."""
    gif = bool(job["gif"])
    fps, speed = _check_timing(job["fps"], job["speed"], gif)
    size = _check_size(tuple(job["size"]), gif)
    panels = _make_panels(dict(job, size=list(size)))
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

    writer: _Mp4 | _Gif = _Gif(out, fps) if gif else _Mp4(out, fps)
    label = f"render {out.name}"
    try:
        for p in panels:
            p.open()
        t0 = time.perf_counter()
        with Progress(n, label, enabled=job.get("progress")) as bar:
            for k, t in enumerate(times):
                imgs = []
                for p, (i, j) in zip(panels, rows, strict=True):
                    img = _draw_panel(p, int(i[k]), int(j[k]))
                    imgs.append(_annotate(img, p, int(j[k]), float(t), legend))
                frame = imgs[0] if len(imgs) == 1 else _side_by_side(imgs)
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


def _grid_shape(n: int) -> tuple[int, int]:
    """(rows, columns) of the panel grid: one row up to 3 panels, then as square as can be."""
    if n <= 3:
        return 1, n
    cols = math.ceil(math.sqrt(n))
    return math.ceil(n / cols), cols


def _side_by_side(imgs: list[np.ndarray]) -> np.ndarray:
    """Panels in a grid (one row for up to 3), thin dark separators; empty cells left grey."""
    rows, cols = _grid_shape(len(imgs))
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


def _job(runs, out: Path, fps, size, speed, camera, progress, gif, shadows) -> dict[str, Any]:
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


def _validate(job: dict[str, Any]) -> None:
    """Every input check that needs no GL (so bad input fails fast, before any fallback)."""
    gif = bool(job["gif"])
    _check_timing(job["fps"], job["speed"], gif)
    _check_size(tuple(job["size"]), gif)
    _make_panels(job)


# --- GL backends ------------------------------------------------------------------------
def _probe() -> None:
    """Create a renderer and draw one tiny frame (raises when the GL backend does not work)."""
    mujoco = _mujoco()
    m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='.1'/></worldbody></mujoco>")
    r = mujoco.Renderer(m, 16, 16)
    try:
        r.update_scene(mujoco.MjData(m))
        r.render()
    finally:
        r.close()


# The same, standalone: a subprocess probe must not depend on this package importing.
_PROBE = """
import mujoco
m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='.1'/></worldbody></mujoco>")
r = mujoco.Renderer(m, 16, 16)
r.update_scene(mujoco.MjData(m))
r.render()
r.close()
"""
_in_process: tuple[bool, str] | None = None


def _backend() -> str:
    """The backend of this process (fixed when mujoco was imported)."""
    mod = sys.modules.get("mujoco.rendering.classic.gl_context")
    name = getattr(mod, "_MUJOCO_GL", None) if mod is not None else None
    return str(name if name is not None else os.environ.get("MUJOCO_GL", "")) or "glfw"


def _gl_in_process() -> tuple[bool, str]:
    """Whether a renderer can be created in this process (cached), and why not."""
    global _in_process
    if _in_process is None:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # glfw warns before it fails without a display
                _probe()
            _in_process = (True, "")
        except Exception as e:
            _in_process = (False, f"{type(e).__name__}: {e}".strip().splitlines()[0])
    return _in_process


def _child_env(backend: str) -> dict[str, str]:
    env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
    root = str(Path(__file__).resolve().parents[1])  # this package, installed or not
    env["PYTHONPATH"] = os.pathsep.join([root, *filter(None, [env.get("PYTHONPATH")])])
    return env


def _probe_backend(backend: str) -> tuple[bool, str]:
    """Whether MUJOCO_GL=backend can render, tried in a fresh subprocess; and why not."""
    try:
        r = subprocess.run(
            [sys.executable, "-c", _PROBE], env=_child_env(backend), capture_output=True,
            text=True, timeout=120,
        )  # fmt: skip
    except (OSError, subprocess.TimeoutExpired) as e:
        return False, str(e)
    if r.returncode == 0:
        return True, ""
    tail = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    return False, tail[-1] if tail else f"exit code {r.returncode}"


def _fallbacks(current: str) -> list[str]:
    return [b for b in ("egl", "osmesa") if b != current]


def _run_in_subprocess(job: dict[str, Any], backend: str) -> Path:
    fd, err = tempfile.mkstemp(prefix="tensegrity-render-", suffix=".txt")
    os.close(fd)
    try:
        job = dict(job, error_file=err)
        r = subprocess.run(
            [sys.executable, "-m", "tensegrity_sim.render", "--worker", json.dumps(job)],
            env=_child_env(backend),
        )
        msg = Path(err).read_text(encoding="utf-8").strip()
    finally:
        Path(err).unlink(missing_ok=True)
    if r.returncode == 130:
        raise KeyboardInterrupt
    if r.returncode != 0:
        raise RenderError(msg or f"rendering with MUJOCO_GL={backend} failed ({r.returncode})")
    return Path(job["out"])


def _dispatch(job: dict[str, Any]) -> Path:
    """Render here if GL works in this process, else validate and render in a subprocess."""
    ok, why = _gl_in_process()
    if ok:
        return _execute(job)  # validates every input before it opens a GL context
    try:
        _validate(job)  # bad input fails here, with its own message, not as a GL problem
    except TensegrityError:
        raise
    except Exception:  # mujoco itself does not import here (bad MUJOCO_GL): the worker checks
        pass
    current = _backend()
    reasons = [f"MUJOCO_GL={current}: {why}"]
    for backend in _fallbacks(current):
        ok, why_b = _probe_backend(backend)
        if ok:
            return _run_in_subprocess(job, backend)
        reasons.append(f"MUJOCO_GL={backend}: {why_b}")
    raise RenderError("no OpenGL backend works (" + "; ".join(reasons) + "): " + _INSTALL)


def _worker(argv: list[str]) -> int:
    """``python -m tensegrity_sim.render --worker JOB``: render a job, errors to a file."""
    job = json.loads(argv[argv.index("--worker") + 1])
    try:
        _execute(job)
        return 0
    except KeyboardInterrupt:
        return 130
    except Exception as e:  # reported to the parent, which raises RenderError with it
        msg = str(e) if isinstance(e, TensegrityError) else f"{type(e).__name__}: {e}"
        Path(job["error_file"]).write_text(msg, encoding="utf-8")
        return 2


# --- public API -------------------------------------------------------------------------
def _defaults(fps, size, gif: bool, compare: bool) -> tuple[float, tuple[int, int]]:
    if fps is None:
        fps = GIF_FPS if gif else DEFAULT_FPS
    if size is None:
        size = GIF_SIZE if gif else (COMPARE_SIZE if compare else DEFAULT_SIZE)
    return fps, tuple(size)


def render_run(
    run_dir: str | Path,
    out: str | Path | None = None,
    fps: float | None = None,
    size: tuple[int, int] | None = None,
    speed: float = 1.0,
    camera: str = "front",
    progress: bool | None = None,
    gif: bool = False,
    *,
    shadows: bool = False,
) -> Path:
    """Replay a finished run folder as a video.

    Args:
        run_dir: The run folder (scenario.toml, states.npy, timeseries.csv; summary.json
            optional: its status is shown).
        out: The video file (.mp4 or .gif); ``run_dir/video.mp4`` (``video.gif``) if None.
        fps: Frames per second of the video [1/s]; 30 (MP4) or 10 (GIF) if None.
        size: (width, height) [px], at most ``MAX_SIZE``, even for MP4; 1280x720 (MP4) or
            640x360 (GIF) if None.
        speed: Simulated seconds per second of video (2: twice as fast as real time).
        camera: A named camera of the scene (``front`` frames the mechanism and the RCM,
            ``close`` the upper cross), or ``fit``: the front view, framed in code to the
            mechanism, path and RCM over the run (closer than ``front``).
        progress: Show a progress bar over frames; by default when stderr is a terminal.
        gif: Write a looping GIF (also implied by an ``out`` ending in .gif).
        shadows: Draw shadows and the floor reflection (about 4x slower on a CPU).

    Returns:
        The path of the video written (atomically).

    Raises:
        RenderError: on bad input (folder, camera, size, fps) or when no GL backend works.
    """
    run_dir = Path(run_dir)
    path, gif = _output(out, run_dir / "video", gif)
    fps, size = _defaults(fps, size, gif, compare=False)
    progress = sys.stderr.isatty() if progress is None else progress
    runs = [(None, run_dir)]
    return _dispatch(_job(runs, path, fps, size, speed, camera, progress, gif, shadows))


def render_scenario(
    scenario_path: str | Path,
    out: str | Path | None = None,
    fps: float | None = None,
    size: tuple[int, int] | None = None,
    speed: float = 1.0,
    camera: str = "front",
    progress: bool | None = None,
    gif: bool = False,
    *,
    overrides: dict[str, Any] | None = None,
    run_dir: str | Path | None = None,
    shadows: bool = False,
) -> Path:
    """Run a scenario's closed loop, write its run folder, then render it.

    Args:
        scenario_path: The scenario TOML.
        out: The video file; ``<run_dir>/video.mp4`` (``.gif``) if None.
        fps, size, speed, camera, progress, gif, shadows: As for ``render_run``.
        overrides: Dotted scenario keys -> values (``--set``), e.g. ``{"path.speed": 0.02}``.
        run_dir: Where the run folder goes; next to the video (``<out's folder>/<name>``)
            when ``out`` is given, else ``results/<name>``.

    Returns:
        The path of the video. A run that failed is still rendered up to where it stopped.
    """
    from tensegrity_sim.loop import simulate
    from tensegrity_sim.results import write_run
    from tensegrity_sim.scenario import load_scenario

    scenario = load_scenario(scenario_path, overrides)
    if run_dir is None:
        run_dir = (Path(out).parent if out is not None else Path("results")) / scenario.name
    path, gif = _output(out, Path(run_dir) / "video", gif)
    fps, size = _defaults(fps, size, gif, compare=False)
    # Fail on bad video settings before simulating (the camera is checked with the model).
    _check_timing(fps, speed, gif)
    _check_size(size, gif)
    write_run(run_dir, scenario, simulate(scenario, progress=progress))
    return render_run(run_dir, path, fps, size, speed, camera, progress, gif, shadows=shadows)


def render_compare(
    compare_dir: str | Path,
    out: str | Path | None = None,
    fps: float | None = None,
    size: tuple[int, int] | None = None,
    speed: float = 1.0,
    camera: str = "front",
    progress: bool | None = None,
    gif: bool = False,
    *,
    shadows: bool = False,
) -> Path:
    """Render a compare folder's runs side by side, synchronised in simulated time.

    Each panel is one variant (order: ``compare_runs``), labelled with the variant's name,
    control law and k; a run that ended early holds its last state.

    Args:
        compare_dir: Folder with one run folder per variant and a top-level summary.json.
        out: The video file; ``compare_dir/compare.mp4`` (``.gif``) if None.
        fps, speed, camera, progress, gif, shadows: As for ``render_run``.
        size: (width, height) of each panel [px]; the video is n_variants x width wide.
            960x720 (MP4) or 640x360 (GIF) if None.

    Returns:
        The path of the video.
    """
    compare_dir = Path(compare_dir)
    runs = compare_runs(compare_dir)
    path, gif = _output(out, compare_dir / "compare", gif)
    fps, size = _defaults(fps, size, gif, compare=True)
    progress = sys.stderr.isatty() if progress is None else progress
    return _dispatch(_job(runs, path, fps, size, speed, camera, progress, gif, shadows))


# --- command line -----------------------------------------------------------------------
def add_render_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``render`` sub-command (func = ``cmd_render``) to a CLI's sub-parsers."""
    p = subparsers.add_parser(
        "render",
        help="video (MP4 or GIF) of a run folder, a scenario, or a comparison",
        description=(
            "Replay a run folder as a video; a scenario TOML is run first (run folder "
            "results/<name>); --compare DIR puts the variants' runs side by side."
        ),
    )
    p.add_argument(
        "source",
        metavar="SCENARIO_OR_RUN_DIR",
        nargs="?",
        help="a run folder, or a scenario TOML to run first (optional with --compare)",
    )
    p.add_argument("--out", metavar="FILE", help="video file, .mp4 or .gif (default: "
                   "<run_dir>/video.mp4, <DIR>/compare.mp4)")  # fmt: skip
    p.add_argument("--fps", type=float, help="frames per second (default 30; GIF 10)")
    p.add_argument("--size", metavar="WxH", help="frame size per run (default 1280x720; "
                   "compare 960x720 per panel; GIF 640x360), at most 1920x1080")  # fmt: skip
    p.add_argument("--speed", type=float, default=1.0,
                   help="simulated seconds per video second (default 1)")  # fmt: skip
    p.add_argument("--camera", default="front",
                   help="camera: front (default), close, or fit (framed to the run)")  # fmt: skip
    p.add_argument("--gif", action="store_true", help="write a looping GIF (for slides)")
    p.add_argument("--compare", metavar="DIR", help="a compare folder: runs side by side")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a scenario key when running a scenario (repeatable)")  # fmt: skip
    p.add_argument("--shadows", action="store_true", help="shadows and reflections (slower)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_render)
    return p


def cmd_render(args: argparse.Namespace) -> int:
    """The ``render`` sub-command; returns the exit code (errors raise RenderError)."""
    size = parse_size(args.size) if getattr(args, "size", None) else None
    progress = False if getattr(args, "quiet", False) else None
    common = {
        "fps": args.fps,
        "size": size,
        "speed": args.speed,
        "camera": args.camera,
        "progress": progress,
        "gif": args.gif,
        "shadows": getattr(args, "shadows", False),
    }
    sets = getattr(args, "set", None)
    t0 = time.perf_counter()
    if args.compare:
        if args.source:
            raise RenderError(f"give --compare {args.compare} or {args.source}, not both")
        out = render_compare(args.compare, args.out, **common)
    elif not args.source:
        raise RenderError("render: give a run folder, a scenario TOML, or --compare DIR")
    else:
        src = Path(args.source)
        if src.is_dir():
            if sets:
                raise RenderError("--set applies to a scenario TOML, not to a finished run")
            if not (src / "states.npy").exists() and any(
                (c / "states.npy").exists() for c in src.iterdir() if c.is_dir()
            ):
                out = render_compare(src, args.out, **common)  # a compare folder
            else:
                out = render_run(src, args.out, **common)
        elif src.is_file():
            from tensegrity_sim.scenario import parse_override

            overrides = dict(parse_override(s) for s in sets or [])
            out = render_scenario(src, args.out, overrides=overrides, **common)
        else:
            raise RenderError(f"{src}: no such run folder or scenario file")
    print(f"wrote {out} ({time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    if "--worker" in sys.argv:
        sys.exit(_worker(sys.argv))
    sys.exit("usage: tensegrity-sim render ... (python -m tensegrity_sim.render is internal)")
