"""The Gymnasium environment ``tensegrity_sim/RcmTracking-v0`` on the task of ``envs.core``.

``gymnasium.make("tensegrity_sim/RcmTracking-v0", scenario=PATH)`` after ``import
tensegrity_sim.envs`` (which registers it); needs the ``rl`` extra (gymnasium).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from tensegrity_sim.config.scenario import Scenario
from tensegrity_sim.envs.core import (
    ENV_ID,
    RcmTracking,
    RewardWeights,
    load_env_scenario,
    observation_names,
)

__all__ = ["ENV_ID", "RcmTrackingEnv", "register"]

_RENDER_SIZE = (640, 480)


class RcmTrackingEnv(gym.Env):
    """RCM path tracking of a scenario; one step is one control tick of its closed loop.

    Action: actuator velocities qdot [m/s], shape (4,) (a stack of N crosses: (2N,)), within
    ±``action_space.high`` (the scenario's speed limit, else 0.05 m/s), integrated over the
    tick and clipped to the joint limits as ``run`` does. Observation: ``OBSERVATION``
    (measured lengths, fed-back pose, reference and its rate, progress), shape (14,) (a stack:
    ``observation_names``, (2N + 10,)), float64. Reward, termination, truncation:
    ``envs.core``. ``render()`` (render_mode ``rgb_array``): the videos' front view with their
    overlays.

    Args:
        scenario: A scenario TOML, a run folder, or a ``Scenario``.
        overrides: Dotted scenario keys -> values (as ``--set``), e.g.
            ``{"sim.duration": 5.0}``.
        weights: The reward's weights (``RewardWeights``; a dict of its fields is accepted).
        record: Log the episode as a run (``episode_log()``).
        render_mode: None or ``"rgb_array"``.
        render_size: (width, height) of ``render()`` frames [px].
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        scenario: str | Path | Scenario,
        overrides: dict[str, Any] | None = None,
        weights: RewardWeights | dict[str, float] | None = None,
        record: bool = True,
        render_mode: str | None = None,
        render_size: tuple[int, int] = _RENDER_SIZE,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            from controllers.errors import ConfigError

            raise ConfigError(f"render_mode = {render_mode!r}: allowed None or 'rgb_array'")
        if isinstance(weights, dict):
            weights = RewardWeights(**weights)
        self.scenario = load_env_scenario(scenario, overrides)
        self.task = RcmTracking(self.scenario, weights, record=record)
        high = self.task.high
        self.action_space = gym.spaces.Box(-high, high, dtype=np.float64)
        names = observation_names(self.scenario)  # a stack: its 2N lengths first
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (len(names),),
                                                dtype=np.float64)  # fmt: skip
        self.observation_names = names
        self.render_mode = render_mode
        self.metadata = dict(self.metadata, render_fps=1.0 / self.task.loop.dt)
        self._render_size = render_size
        self._view = None
        self._last = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; ``seed`` seeds the feedback noise (default: the scenario's)."""
        super().reset(seed=seed)
        obs, info = self.task.reset(seed)
        self._last = None
        if self._view is not None:
            self._view.scene.reset()
        return obs, info

    def step(self, action) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One control tick under the actuator velocities ``action`` [m/s]."""
        r = self.task.step(action)
        if self.render_mode is not None:
            self._follow()
        return r.observation, r.reward, r.terminated, r.truncated, r.info

    def _follow(self) -> None:
        from tensegrity_sim.render.live import OffscreenView

        if self._view is None:
            self._view = OffscreenView(self.scenario, self._render_size)
        self._last = self.task.last_record
        if self._last is not None:
            self._view.scene.follow(self.task.loop, self._last)

    def render(self) -> np.ndarray | None:
        """The current state as an RGB image, (height, width, 3) uint8 (``rgb_array``)."""
        if self.render_mode is None:
            gym.logger.warn("render() without a render_mode: make the env with "
                            "render_mode='rgb_array'")  # fmt: skip
            return None
        from tensegrity_sim.render.live import OffscreenView

        if self._view is None:
            self._view = OffscreenView(self.scenario, self._render_size)
        return self._view.frame(self.task.loop, self._last)

    def episode_log(self):
        """The episode so far as a run's log (``RcmTracking.episode_log``)."""
        return self.task.episode_log()

    def close(self) -> None:
        """Free the renderer."""
        if self._view is not None:
            self._view.close()
            self._view = None


def register() -> None:
    """Register ``ENV_ID`` with Gymnasium (idempotent)."""
    if ENV_ID not in gym.registry:
        gym.register(
            id=ENV_ID,
            entry_point="tensegrity_sim.envs.gym:RcmTrackingEnv",
            vector_entry_point="tensegrity_sim.envs.vector:RcmTrackingVector",
        )
