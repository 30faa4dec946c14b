"""Policies for the environments: the scenario's own controller (Eq. 13, Eq. 14, ...) as a
policy, to compare learned policies with, and to check that an environment step is the loop's
tick (run as a policy, the controller gives ``tensegrity-sim run``'s numbers)."""

from __future__ import annotations

from typing import Any

import numpy as np

from controllers.errors import ConfigError
from tensegrity_sim.scenario import Scenario

__all__ = ["ControllerPolicy"]


class ControllerPolicy:
    """The scenario's controller as a policy: observation -> actuator velocities [m/s].

    Eq. 13 (``pinv``, or ``gradient_projection`` with k = 0) and Eq. 14 (``gradient_projection``)
    need only the observation: measured lengths, fed-back pose, reference and its rate.
    Time-indexed laws (``global_plan``) also read the time, ``info["t"]``.

    Args:
        scenario: Its controller settings (law, gains, k, cost) are used.
        plan: The law's preparation (``RcmTracking.plan``); made from the scenario if None.
    """

    def __init__(self, scenario: Scenario, plan: Any = None) -> None:
        from tensegrity_sim.loop import build_controller

        self.controller = build_controller(scenario, plan)
        self._velocity = self.controller.velocity_list
        self._set_time = getattr(self.controller, "set_time", None)

    def __call__(self, observation, info: dict[str, Any] | None = None) -> np.ndarray:
        """qdot [m/s], shape (4,), for an observation (``envs.OBSERVATION`` order, or the
        dm_env dictionary).

        Args:
            observation: The environment's observation.
            info: The step's info (``t`` [s]); needed by time-indexed laws only.
        """
        if isinstance(observation, dict):
            o = observation
            q, fb = o["q"].tolist(), o["feedback"].tolist()
            ref, rate = o["ref"].tolist(), o["ref_rate"].tolist()
        else:
            v = np.asarray(observation).tolist()
            q, fb, ref, rate = v[0:4], v[4:7], v[7:10], v[10:13]
        if self._set_time is not None:
            if info is None or "t" not in info:
                raise ConfigError("this controller is time-indexed: pass the step's info (t)")
            self._set_time(info["t"])
        return np.array(self._velocity(q, fb, ref, rate))
