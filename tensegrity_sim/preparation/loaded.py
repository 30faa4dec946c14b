"""Plant-side support of loaded scenarios: the gravity-aware law's preparation, the start.

* ``gravity_aware`` gets the scenario's load and masses through a preparation
  (``tensegrity_sim.preparation.registry``), and with joint feedback feeds back the loaded model's
  pose.
* ``loaded_initial_q``: with a load, the plant must *rest* at the first waypoint, at the
  optimum of the initial cost on the *loaded* self-motion manifold {q : forward_loaded(q) =
  x*(A)}: from the gravity-free optimum, alternate a projection onto that manifold
  (minimum-norm Gauss-Newton) and a secant step along its tangent (the null vector of
  ``jacobian_loaded``; a stack with a null space of dimension > 1: the cost's steepest descent
  within it) until the cost's derivative along it vanishes. Every law starts there
  (a gravity-aware Eq. 14 started elsewhere would first rush along the manifold at the rate
  its k sets), so the gravity-free model's cost shows as what its feedback then does.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from controllers.laws.costs import Cost
from controllers.model.equilibrium import jacobian_loaded, project_to_pose_loaded
from tensegrity_sim.config.path import pose_from_rcm
from tensegrity_sim.preparation.registry import register_preparation

if TYPE_CHECKING:
    from tensegrity_sim.config.scenario import Scenario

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


def loaded_initial_q(
    scenario: Scenario, q0: np.ndarray, cost: Cost, max_iter: int = 40
) -> np.ndarray:
    """The cost's optimum on the loaded self-motion manifold of the first waypoint [m], (n_q,).

    Args:
        scenario: A loaded scenario.
        q0: The gravity-free optimum (the start) [m], shape (4,).
        cost: The initial cost h (its ``gradient``).
        max_iter: Projection-and-secant rounds.

    Raises:
        NoEquilibriumError: a projection does not converge.
    """
    w = scenario.path.waypoints[0]
    x0 = pose_from_rcm(w.R0, w.phi, scenario.path.rcm, scenario.path.convention)
    p, ld, m = scenario.params, scenario.load(), scenario.mass_model()
    q = project_to_pose_loaded(q0, x0, p, ld, m)
    for _ in range(max_iter):
        N = np.linalg.svd(jacobian_loaded(q, p, ld, m))[2][3:]  # the manifold's tangent space
        g = cost.gradient(q)
        n = N[0] if len(N) == 1 else _steepest(N, g)
        s = float(n @ g)
        if abs(s) <= 1e-10 * max(float(np.linalg.norm(g)), 1.0):
            break
        h = 1e-5
        curv = (float(n @ cost.gradient(q + h * n)) - s) / h
        t = -s / curv if curv > 0 else -np.sign(s) * 1e-3
        q = project_to_pose_loaded(q + float(np.clip(t, -0.01, 0.01)) * n, x0, p, ld, m)
    return q


def _steepest(N: np.ndarray, g: np.ndarray) -> np.ndarray:
    """The unit direction of g's projection onto the rows' span (N orthonormal rows)."""
    v = N.T @ (N @ g)
    norm = float(np.linalg.norm(v))
    return v / norm if norm > 0.0 else N[0]


register_preparation("gravity_aware", prepare_gravity_aware)
