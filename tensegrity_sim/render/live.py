"""A live view of a closed loop: MuJoCo's passive viewer, paced at real time (or x speed).

``LiveViewer`` is a per-tick observer of ``loop.simulate`` (``on_tick``): after each tick it
sleeps until the wall clock has caught up with simulated time / speed, and at most 60 times a
second it shows the plant's state in the viewer window with the videos' overlays (reference
path, trace, reference point, tool axis, RCM; slack cables grey) and a caption (time, control
law, RCM errors). It draws a copy of the state into its own model (the scene around the robot,
as the videos), so neither the window nor a mouse in it can change the run: the numbers are
those of a run without the viewer.

Without a display it fails at once (``ViewerError``), before anything is simulated.
``LiveScene`` (the copy of the state, the trace, the overlays) also serves ``OffscreenView``,
the RGB frames of an environment's ``render()``.
"""

from __future__ import annotations

import math
import os
import sys
import threading
import time
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np

from tensegrity_sim.plant.layout import cable_tendons
from tensegrity_sim.render.overlays import (
    SHIFT_REF,
    SHIFT_TRACE,
    SLACK_RGBA,
    Marks,
    Ribbons,
    draw_overlays,
    ribbons,
    towards,
    xz,
)
from tensegrity_sim.render.replay import RenderError
from tensegrity_sim.runs.health import is_slack

if TYPE_CHECKING:
    from tensegrity_sim.config.scenario import Scenario
    from tensegrity_sim.plant.tick import ClosedLoop, TickRecord

__all__ = [
    "SYNC_RATE",
    "LiveScene",
    "LiveViewer",
    "OffscreenView",
    "ViewerError",
    "check_display",
    "display_problem",
]

SYNC_RATE = 30.0
"""Most window updates per second of wall time [1/s]."""
_REF_PX, _TRACE_PX = 5.0, 2.5  # widths as in the videos at 720 px [px]
_MAX_LAG = 0.25  # behind the wall clock by more than this [s]: pace from here on
_HOW = (
    "run it on a desktop, under a virtual display (`xvfb-run -a tensegrity-sim run SCENARIO "
    "--viewer`), or without --viewer (`tensegrity-sim render RUN_DIR` makes a video of the "
    "run afterwards)"
)


_ASCII = {"²": "^2", "³": "^3", "°": " deg", "φ": "phi", "ρ": "rho", "×": "x", "−": "-"}


def _ascii(text: str) -> str:
    """MuJoCo's viewer font has ASCII only: ², °, φ ... spelled out, anything else as '?'."""
    for a, b in _ASCII.items():
        text = text.replace(a, b)
    return text.encode("ascii", "replace").decode("ascii")


class ViewerError(RenderError):
    """The live viewer cannot open (no display, no GLFW); the message says what to do."""


def display_problem() -> str | None:
    """Why no viewer window can open in this process, or None when one can.

    Checks the display variables (Linux and other X11/Wayland systems), that GLFW imports and
    initialises, and that it can create a (hidden) window with an OpenGL context.
    """
    if sys.platform not in ("darwin", "win32") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        return "no display: neither DISPLAY nor WAYLAND_DISPLAY is set"
    try:
        import glfw
    except ImportError as e:
        return f"glfw does not import ({e}); `pip install glfw`"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if not glfw.init():
            why = str(caught[-1].message) if caught else "glfw.init() failed"
            return f"GLFW cannot start: {why}"
        glfw.window_hint(glfw.VISIBLE, glfw.FALSE)
        window = glfw.create_window(16, 16, "probe", None, None)
        if not window:
            why = str(caught[-1].message) if caught else "no window"
            return f"GLFW cannot open an OpenGL window: {why}"
        glfw.destroy_window(window)
        glfw.default_window_hints()
    return None


def check_display() -> None:
    """Raise ViewerError, saying what to do, when no viewer window can open here."""
    problem = display_problem()
    if problem is not None:
        raise ViewerError(f"--viewer needs a window: {problem}; {_HOW}")


class LiveScene:
    """The scene around a scenario's robot, following a running closed loop.

    Holds a copy of the plant's state in its own model (the videos' scene: floor, lights, RCM
    site, cameras; the tool stub hidden), the trace of O_m so far, and draws the videos'
    overlays into any ``MjvScene`` (a viewer's ``user_scn``, a renderer's scene).

    Args:
        scenario: Its robot, path and RCM.
    """

    def __init__(self, scenario: Scenario) -> None:
        import mujoco

        from tensegrity_sim.config.path import pose_from_rcm
        from tensegrity_sim.render.panels import hide_tool_stub
        from tensegrity_sim.render.replay import replay_model

        self.scenario = scenario
        self.model = m = replay_model(scenario)
        hide_tool_stub(m)
        self.data = mujoco.MjData(m)
        self._cables = tuple(m.tendon(t).id for t in cable_tendons(scenario.params))
        self._cable_rgba = m.tendon_rgba[list(self._cables)].copy()
        self._cable_width = m.tendon_width[list(self._cables)].copy()
        path = scenario.path
        self.rcm = (float(path.rcm[0]), float(path.rcm[1]))
        mujoco.mj_forward(m, self.data)
        front = m.camera("front").id
        self.front_pos = self.data.cam_xpos[front].copy()
        self.front_forward = -self.data.cam_xmat[front].reshape(3, 3)[:, 2]
        rcm3 = np.array([self.rcm[0], 0.0, self.rcm[1]])
        self.front_depth = float(np.dot(rcm3 - self.front_pos, self.front_forward))
        # Overlay widths as in a 720 px video from the front camera (metres per pixel in the
        # RCM's plane).
        fovy = math.radians(float(m.cam_fovy[front]))
        self.px = 2.0 * self.front_depth * math.tan(fovy / 2) / 720.0
        rp = path.points(6.0 * self.px)  # ~6 px chords, as the videos
        ref = pose_from_rcm(rp[:, 0], rp[:, 1], path.rcm, path.convention)
        self._ref_xz = xz(ref[:, 0], ref[:, 1])
        self._trace: list[np.ndarray] = []  # O_m in the x-z plane, ~3 px apart [m]
        self._marks: Marks | None = None
        # Ribbons face the camera: recomputed when it moves (or the trace grows), else reused.
        self._ref_cache: tuple[tuple[float, ...], Ribbons] | None = None
        self._trace_cache: tuple[tuple[float, ...], int, Ribbons, np.ndarray] | None = None

    def reset(self) -> None:
        """Forget the trace (a new episode)."""
        self._trace = []
        self._marks = None
        self._trace_cache = None

    def follow(self, loop: ClosedLoop, rec: TickRecord) -> None:
        """Extend the trace with a tick's pose (called every tick; cheap)."""
        pose = rec.obs.reading.pose
        om = np.array([pose[0], 0.0, pose[1]])
        if not self._trace or np.linalg.norm(om - self._trace[-1]) >= 3.0 * self.px:
            self._trace.append(om)

    def update(self, loop: ClosedLoop, rec: TickRecord) -> None:
        """Copy the loop's current state into this model and note the tick's marks.

        Reads the loop's plant and the record only; changes neither.
        """
        import mujoco

        obs = rec.obs
        pose, ref = obs.reading.pose, obs.ref
        if not self._trace:
            self.follow(loop, rec)
        self.data.time = loop.plant.time
        self.data.qpos[:] = loop.plant.data.qpos
        mujoco.mj_forward(self.model, self.data)
        pull = loop.plant.ids.axial_forces(np.asarray(rec.actuator_force))  # cables first
        for k, tid in enumerate(self._cables):
            slack = is_slack(pull[k])
            self.model.tendon_rgba[tid] = SLACK_RGBA if slack else self._cable_rgba[k]
            w = self._cable_width[k]
            self.model.tendon_width[tid] = 0.5 * w if slack else w
        self._marks = Marks((pose[0], pose[1]), pose[2], ref.R0, (ref.x[0], ref.x[1]),
                            self.rcm, self.scenario.path.convention)  # fmt: skip

    def draw(self, scene, cam: np.ndarray) -> None:
        """Add the overlays (as of the last ``update``) to scene, facing a camera at cam [m]."""
        if self._marks is None:
            return
        px, key = self.px, tuple(np.round(cam, 6))
        if self._ref_cache is None or self._ref_cache[0] != key:
            rib = ribbons(towards(cam, self._ref_xz, SHIFT_REF), _REF_PX * px, cam)
            self._ref_cache = (key, rib)
        n = len(self._trace)
        if self._trace_cache is None or self._trace_cache[:2] != (key, n):
            trace = towards(cam, np.array(self._trace), SHIFT_TRACE)
            self._trace_cache = (key, n, ribbons(trace, _TRACE_PX * px, cam), trace[-1])
        _, _, trace_rib, last = self._trace_cache
        draw_overlays(scene, self._ref_cache[1], trace_rib, len(trace_rib.pos), last,
                      self._marks, px, cam)  # fmt: skip

    def caption(self, rec: TickRecord) -> tuple[str, str]:
        """(labels, values): time, control law, radius and angle errors, one per line."""
        from tensegrity_sim.runs.metrics import rcm_errors

        sc, path = self.scenario, self.scenario.path
        r, ref = rec.obs.reading, rec.obs.ref
        e = rcm_errors(np.array([r.pose]), [ref.R0], [ref.phi], path.rcm, path.convention)
        labels = "\n".join(("t", "law", "radius error", "angle error"))
        values = "\n".join((
            f"{r.t:.2f} s",
            _ascii(sc.controller.caption()),
            f"{e.radius[0] * 1e3:.3f} mm",
            f"{math.degrees(e.angle[0]):.3f} deg",
        ))  # fmt: skip
        return labels, values


class LiveViewer:
    """MuJoCo's passive viewer following a closed loop, paced at ``speed`` x real time.

    Use as ``with LiveViewer(scenario) as v: simulate(scenario, on_tick=v)``. The window opens
    on construction; closing it lets the run finish at full speed without it.

    Args:
        scenario: The scenario run (its robot, path, RCM and controller for the caption).
        speed: Simulated seconds per second of wall time (1: real time). When the loop cannot
            keep up it runs as fast as it can.

    Raises:
        ViewerError: at once, without a display or when GLFW cannot open a window.
    """

    def __init__(self, scenario: Scenario, speed: float = 1.0) -> None:
        if not (isinstance(speed, int | float) and math.isfinite(speed) and speed > 0):
            raise ViewerError(f"--speed {speed!r}: allowed a finite playback speed > 0")
        check_display()
        import mujoco
        import mujoco.viewer

        self.speed = float(speed)
        self.scene = sc = LiveScene(scenario)
        self._wall0: float | None = None
        self._last_sync = -math.inf
        self._closed_noted = False
        before = set(threading.enumerate())
        try:
            self.handle = mujoco.viewer.launch_passive(sc.model, sc.data, show_left_ui=False,
                                                       show_right_ui=False)  # fmt: skip
        except Exception as e:  # e.g. macOS without mjpython
            raise ViewerError(f"--viewer: the viewer did not open: {e}; {_HOW}") from None
        self._threads = set(threading.enumerate()) - before  # the viewer's window thread
        # set_texts waits for the window's next frame (~0.1-0.4 s with Mesa on a CPU): the
        # caption is handed to a thread of its own, which waits instead of the loop.
        self._caption: tuple[Any, ...] | None = None
        self._caption_ready = threading.Event()
        self._stop = threading.Event()
        self._texter = threading.Thread(target=self._texts, name="viewer-caption", daemon=True)
        self._texter.start()
        cam = self.handle.cam  # the front camera's view, as a free camera the mouse can move
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = sc.front_pos + sc.front_depth * sc.front_forward
        cam.distance = sc.front_depth
        cam.azimuth, cam.elevation = 90.0, 0.0  # looking along +y, as the front camera

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the window (and wait, briefly, for its thread to finish)."""
        self._stop.set()
        self._caption_ready.set()
        self.handle.close()
        for th in (self._texter, *self._threads):
            th.join(timeout=5.0)

    def _texts(self) -> None:
        while not self._stop.is_set():
            self._caption_ready.wait()
            self._caption_ready.clear()
            caption = self._caption
            if caption is not None and not self._stop.is_set() and self.running:
                self.handle.set_texts(caption)

    @property
    def running(self) -> bool:
        """Whether the window is open."""
        return self.handle.is_running()

    def __call__(self, loop: ClosedLoop, rec: TickRecord) -> None:
        """After a tick: pace to the wall clock, and show the state at most ``SYNC_RATE``/s.

        Reads the loop's plant and the tick's record only; changes neither.
        """
        if not self.running:
            if not self._closed_noted:
                self._closed_noted = True
                print("viewer closed: the run goes on without it", file=sys.stderr)
            return
        self.scene.follow(loop, rec)
        t = loop.plant.time  # the state shown: after the tick
        now = time.perf_counter()
        if self._wall0 is None or now - (self._wall0 + t / self.speed) > _MAX_LAG:
            self._wall0 = now - t / self.speed  # start, or fell behind: pace from here
        lead = self._wall0 + t / self.speed - now
        if lead > 1e-3:
            time.sleep(lead)
            now += lead
        if now - self._last_sync >= 1.0 / SYNC_RATE:
            self._last_sync = now
            self._show(loop, rec)

    def _camera_position(self) -> np.ndarray:
        import mujoco

        cam = self.handle.cam
        if cam.type == mujoco.mjtCamera.mjCAMERA_FIXED and cam.fixedcamid >= 0:
            return self.scene.data.cam_xpos[cam.fixedcamid].copy()
        az, el = math.radians(cam.azimuth), math.radians(cam.elevation)
        forward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az),
                            math.sin(el)])  # fmt: skip
        return np.asarray(cam.lookat) - cam.distance * forward

    def _show(self, loop: ClosedLoop, rec: TickRecord) -> None:
        import mujoco

        h = self.handle
        with h.lock():
            self.scene.update(loop, rec)
            scn = h.user_scn
            scn.ngeom = 0
            self.scene.draw(scn, self._camera_position())
        labels, values = self.scene.caption(rec)
        sc = self.scene.scenario
        speed = "real time" if self.speed == 1 else f"x{self.speed:g} real time"
        self._caption = (mujoco.mjtFontScale.mjFONTSCALE_150, mujoco.mjtGridPos.mjGRID_TOPLEFT,
                         f"{sc.name}\n{labels}", f"{speed}\n{values}")  # fmt: skip
        self._caption_ready.set()
        h.sync()


class OffscreenView:
    """RGB frames of a running closed loop (an environment's ``render()``): the front camera
    of the videos' scene with their overlays, drawn by ``mujoco.Renderer``.

    Args:
        scenario: Its robot, path and RCM.
        size: (width, height) [px], at most ``MAX_SIZE``.
    """

    def __init__(self, scenario: Scenario, size: tuple[int, int] = (640, 480)) -> None:
        self.scene = LiveScene(scenario)
        self.size = (int(size[0]), int(size[1]))
        self._renderer: Any = None

    def __getstate__(self) -> dict[str, Any]:
        """For copy and pickle: the scene (and its trace); a copy opens its own GL renderer."""
        return dict(self.__dict__, _renderer=None)

    def frame(self, loop: ClosedLoop, rec: TickRecord | None) -> np.ndarray:
        """The current state, (height, width, 3) uint8 (overlays once a tick was made)."""
        import mujoco

        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.scene.model, self.size[1], self.size[0])
            rnd = mujoco.mjtRndFlag  # as the videos: no shadows, no reflections (~4x faster)
            self._renderer.scene.flags[[int(rnd.mjRND_SHADOW), int(rnd.mjRND_REFLECTION)]] = False
        sc = self.scene
        if rec is not None:
            sc.update(loop, rec)
        else:
            sc.data.qpos[:] = loop.plant.data.qpos
            mujoco.mj_forward(sc.model, sc.data)
        r = self._renderer
        r.update_scene(sc.data, camera="front")
        sc.draw(r.scene, sc.front_pos)
        return r.render()

    def close(self) -> None:
        """Free the renderer's GL context."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
