"""Plant-side support of loaded scenarios: the gravity-aware law's preparation, the start.

* ``gravity_aware`` gets the scenario's load and masses through a preparation
  (``tensegrity_sim.laws``), and with joint feedback feeds back the loaded model's pose.
* ``loaded_initial_q``: with a load, the plant must *rest* at the first waypoint: the
  gravity-free optimum q0 is moved (minimum-norm Gauss-Newton on ``forward_loaded``) to the
  lengths whose loaded equilibrium is the waypoint's pose. Every law starts there, so the
  gravity-free model's cost shows as what its feedback then does.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from controllers.equilibrium import project_to_pose_loaded
from tensegrity_sim.laws import register_preparation
from tensegrity_sim.path import pose_from_rcm

if TYPE_CHECKING:
    from tensegrity_sim.scenario import Scenario

__all__ = ["LoadPreparation", "loaded_initial_q", "prepare_gravity_aware"]


class LoadPreparation:
    """What ``gravity_aware`` needs from the scenario: its load and masses."""

    def __init__(self, scenario: Scenario) -> None:
        self._load = scenario.load()
        self._mass = scenario.mass_model()
        self._model_pose = scenario.feedback.kind == "joint"

    def controller_settings(self) -> dict[str, Any]:
        """``load``, ``mass`` and ``model_pose`` of ``GravityAwareController``."""
        return {"load": self._load, "mass": self._mass, "model_pose": self._model_pose}

    def initial_q(self) -> np.ndarray | None:
        """None: the scenario's rule (``loaded_initial_q`` for a loaded scenario)."""
        return None

    def summary(self) -> dict[str, Any]:
        """The model's load, for summary.json."""
        ld = self._load
        return {"gravity": list(ld.gravity), "payload_kg": self._mass.payload,
                "force": list(ld.force), "torque": ld.torque,
                "tissue_stiffness": ld.tissue_stiffness}  # fmt: skip


def prepare_gravity_aware(scenario: Scenario) -> LoadPreparation:
    """The preparation of law ``gravity_aware``."""
    return LoadPreparation(scenario)


def loaded_initial_q(scenario: Scenario, q0: np.ndarray) -> np.ndarray:
    """Lengths near q0 at which the loaded plant rests at the first waypoint [m], shape (4,)."""
    w = scenario.path.waypoints[0]
    x0 = pose_from_rcm(w.R0, w.phi, scenario.path.rcm, scenario.path.convention)
    return project_to_pose_loaded(q0, x0, scenario.params, scenario.load(), scenario.mass_model())


register_preparation("gravity_aware", prepare_gravity_aware)
