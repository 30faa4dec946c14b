"""Tensegrity manipulator testbed: parameters, MuJoCo plant, scenarios, closed loop, tools.

``Params`` and the errors import without MuJoCo; ``Plant`` (and everything that needs MuJoCo)
is imported on first use.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

# Headless rendering by default; MuJoCo picks its GL backend when first imported.
os.environ.setdefault("MUJOCO_GL", "egl")

from controllers.errors import ConfigError, InadmissibleError, SimulationError, TensegrityError
from controllers.model.params import Params, load_params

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
