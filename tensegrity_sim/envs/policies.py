"""Policies for the environments: the scenario's own controller (Eq. 13, Eq. 14, ...) as a
policy, to compare learned policies with, and to check that an environment step is the loop's
tick (run as a policy, the controller gives ``tensegrity-sim run``'s numbers)."""

from __future__ import annotations

from typing import Any

import numpy as np

from controllers.errors import ConfigError
from tensegrity_sim.config.scenario import Scenario

__all__ = ["ControllerPolicy"]


class ControllerPolicy:
    """The scenario's controller as a policy: observation -> actuator velocities [m/s].

    Eq. 13 (``pinv``, or ``gradient_projection`` with k = 0) and Eq. 14 (``gradient_projection``)
    need only the observation: measured lengths, fed-back pose, reference and its rate.
    Time-indexed laws (``global_plan``) also read the time, ``info["t"]``.

    Attributes:
        controller: The controller (``loop.build_controller``).
        time_indexed: Whether it needs the time (its class overrides ``set_time``).

    Args:
        scenario: Its controller settings (law, gains, k, cost) are used.
        plan: The law's preparation (``RcmTracking.plan``); made from the scenario if None.
    """

    def __init__(self, scenario: Scenario, plan: Any = None) -> None:
        from controllers.laws.base import Controller
        from tensegrity_sim.runs.loop import build_controller

        self.controller = c = build_controller(scenario, plan)
        self._velocity = c.velocity_list
        self._set_time = c.set_time
        # The base class's set_time does nothing: only laws that override it need the time.
        self.time_indexed = type(c).set_time is not Controller.set_time

    def __call__(self, observation, info: dict[str, Any] | None = None) -> np.ndarray:
        """qdot [m/s], shape (n_q,), for an observation (``envs.OBSERVATION`` order, or the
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
            n = len(v) - 10  # the measured lengths come first: 4, or a stack's 2N
            q, fb, ref, rate = v[0:n], v[n : n + 3], v[n + 3 : n + 6], v[n + 6 : n + 9]
        if self.time_indexed:  # (the others' set_time does nothing: not called)
            if info is None or "t" not in info:
                raise ConfigError("this controller is time-indexed: pass the step's info (t)")
            self._set_time(info["t"])  # as the loop does before every velocity
        return np.array(self._velocity(q, fb, ref, rate))
