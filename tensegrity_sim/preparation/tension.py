"""The preparation of law ``tension_qp``: what it needs of the scenario beyond its keys.

T_min and T_max (``[tension]``), the control period of its barriers (``sim.control_rate``) and,
for ``model = "loaded"``, the load and masses with the feedback kind (as ``gravity_aware``'s,
``tensegrity_sim.preparation.loaded``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from tensegrity_sim.preparation.loaded import LoadPreparation
from tensegrity_sim.preparation.registry import register_preparation

if TYPE_CHECKING:
    from tensegrity_sim.config.scenario import Scenario

__all__ = ["TensionPreparation", "prepare_tension_qp"]


class TensionPreparation(LoadPreparation):
    """What ``tension_qp`` needs from the scenario: the pulls' bounds, the control period and
    (for its loaded model) the load and masses."""

    def __init__(self, scenario: Scenario) -> None:
        super().__init__(scenario)
        t = scenario.tension
        self._pulls = {"min_pull": t.min_pull, "max_pull": t.max_pull}
        self._period = 1.0 / scenario.sim.control_rate

    def controller_settings(self) -> dict[str, Any]:
        """``TensionQpController``'s inputs: min_pull, max_pull, control_period, load, mass,
        model_pose."""
        return {**self._pulls, "control_period": self._period, **super().controller_settings()}

    def summary(self) -> dict[str, Any]:
        """The pulls' bounds and the model's load, for summary.json."""
        return {**self._pulls, **super().summary()}


def prepare_tension_qp(scenario: Scenario) -> TensionPreparation:
    """The preparation of law ``tension_qp``."""
    return TensionPreparation(scenario)


register_preparation("tension_qp", prepare_tension_qp)
