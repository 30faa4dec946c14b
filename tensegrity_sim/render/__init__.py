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
* the RCM (the scene's red site, plus a crosshair); slack cables (logged pull < 1e-6 N,
  ``runs.health.SLACK_N``) drawn thin and grey instead of dark blue;
* a caption (name, time [s], control law, k in the scenario's units, radius error [mm], angle
  error [deg]) and a legend, drawn on the image with Pillow.

Modules: ``replay`` (run folders, checks, replaying states.npy), ``panels`` (model and camera
of each run), ``overlays`` (what is drawn into the scene), ``captions`` (text on the image),
``encode`` (MP4/GIF writers), ``job`` (the frame loop), ``parallel`` (one video rendered by
several processes), ``gl`` (OpenGL backends and the subprocess fallback), ``api`` (the
functions below).

Defaults: the whole run in about 20 s of video (``auto_speed``), 30 frames/s, 1280x720 (a
comparison 960x720 per panel), rendered by one process per core (``parallel``).

OpenGL: without a display ``MUJOCO_GL`` defaults to ``egl`` (headless; Mesa renders on the CPU
without a GPU), with one MuJoCo's own default (GLFW); see ``tensegrity_sim``. The backend is
fixed when ``mujoco`` is first imported, so when the renderer cannot be created
in this process, the other backends are probed in a subprocess and the rendering runs in a
subprocess with the first that works (``python -m tensegrity_sim.render --worker JOB``); when
none works, ``RenderError`` says what to install.
"""

from __future__ import annotations

from tensegrity_sim.render.api import render_compare, render_run, render_scenario
from tensegrity_sim.render.panels import FIT
from tensegrity_sim.render.replay import (
    COMPARE_SIZE,
    DEFAULT_FPS,
    DEFAULT_SIZE,
    GIF_FPS,
    GIF_SIZE,
    MAX_SIZE,
    VIDEO_SECONDS,
    RenderError,
    auto_speed,
    compare_runs,
    parse_size,
    replay_model,
    set_replay_state,
)

__all__ = [
    "COMPARE_SIZE",
    "DEFAULT_FPS",
    "DEFAULT_SIZE",
    "FIT",
    "GIF_FPS",
    "GIF_SIZE",
    "MAX_SIZE",
    "VIDEO_SECONDS",
    "RenderError",
    "auto_speed",
    "compare_runs",
    "parse_size",
    "render_compare",
    "render_run",
    "render_scenario",
    "replay_model",
    "set_replay_state",
]
