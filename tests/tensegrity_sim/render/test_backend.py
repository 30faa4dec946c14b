"""The GL backend's default: ``egl`` only where there is no display, never over the user's.

MuJoCo picks its backend when first imported, so each case is a fresh interpreter with its own
environment; it imports the environments (dm_control, the renderer, mujoco) as a user would.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
CODE = "import os, tensegrity_sim.envs, mujoco; print(os.environ.get('MUJOCO_GL'))"
DISPLAY_VARS = ("DISPLAY", "WAYLAND_DISPLAY", "MUJOCO_GL", "PYOPENGL_PLATFORM")


@pytest.mark.skipif(sys.platform in ("darwin", "win32"), reason="X11/Wayland display variables")
@pytest.mark.parametrize(
    ("given", "expected"),
    [
        ({}, "egl"),  # headless: offscreen rendering works without a window system
        ({"DISPLAY": ":0"}, "None"),  # a desktop: MuJoCo's default (GLFW), viewers can open
        ({"WAYLAND_DISPLAY": "wayland-0"}, "None"),
        ({"MUJOCO_GL": "osmesa"}, "osmesa"),  # the user's choice, kept without a display
        ({"MUJOCO_GL": "egl", "DISPLAY": ":0"}, "egl"),  # and with one
    ],
)
def test_mujoco_gl_is_egl_only_without_a_display(given: dict[str, str], expected: str) -> None:
    env = {k: v for k, v in os.environ.items() if k not in DISPLAY_VARS} | given
    r = subprocess.run([sys.executable, "-c", CODE], cwd=ROOT, env=env, capture_output=True,
                       text=True, timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == expected
