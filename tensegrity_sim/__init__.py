"""Tensegrity manipulator testbed: parameters, MuJoCo plant, scenarios, closed loop, tools.

``Params`` and the errors import without MuJoCo; ``Plant`` (and everything that needs MuJoCo)
is imported on first use.

OpenGL: MuJoCo picks its GL backend when it is first imported, from ``MUJOCO_GL``. Every module
of this package imports it first, so here, the one place the backend is chosen, ``MUJOCO_GL``
is set to ``egl`` (offscreen, no window system needed) only where there is no display; a
desktop keeps MuJoCo's default (GLFW: viewers open) and a ``MUJOCO_GL`` the user set is kept.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from controllers.errors import ConfigError, InadmissibleError, SimulationError, TensegrityError
from controllers.model.params import Params, load_params  # (controllers never imports mujoco)


def _headless_backend(environ: Mapping[str, str]) -> str | None:
    """``egl`` where the user set no ``MUJOCO_GL`` and there is no display, else None.

    X11 and Wayland systems (Linux, the BSDs) have a display when ``DISPLAY`` or
    ``WAYLAND_DISPLAY`` is set; macOS and Windows always have one.
    """
    if "MUJOCO_GL" in environ or sys.platform in ("darwin", "win32"):
        return None
    return None if environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY") else "egl"


if (_backend := _headless_backend(os.environ)) is not None:
    os.environ["MUJOCO_GL"] = _backend

if TYPE_CHECKING:
    from tensegrity_sim.plant.plant import Plant

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "InadmissibleError",
    "Params",
    "Plant",
    "SimulationError",
    "TensegrityError",
    "__version__",
    "load_params",
]


def __getattr__(name: str) -> Any:
    if name == "Plant":
        from tensegrity_sim.plant.plant import Plant

        return Plant
    raise AttributeError(f"module 'tensegrity_sim' has no attribute {name!r}")
