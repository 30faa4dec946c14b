"""The dm_control environment: a ``control.Environment`` of the generated model and an RCM
path-tracking ``Task``, with ``dm_env`` specs, on the task of ``envs.core``.

``TensegrityPhysics`` is a dm_control ``Physics`` over the closed loop's own plant (the same
``MjData``: named indexing and ``physics.render`` see the plant's state), whose ``step`` is one
control tick of the loop: ``set_control`` takes the actuator velocities, ``step`` integrates
and clips them, commands, advances the physics ``sim.substeps`` steps and checks the plant
(``RcmTracking.step``). Its ``timestep()`` is therefore the control period.
"""

from __future__ import annotations

import collections
import contextlib
from pathlib import Path
from typing import Any

import numpy as np
from dm_control import mujoco
from dm_control.mujoco import wrapper
from dm_control.rl import control
from dm_env import specs

from tensegrity_sim.config.scenario import Scenario
from tensegrity_sim.envs.core import RcmTracking, RewardWeights, StepResult, load_env_scenario

__all__ = ["OBSERVATION_SPEC", "RcmTrackingTask", "TensegrityPhysics", "make_dm_env"]

OBSERVATION_SPEC = collections.OrderedDict(
    q=4,  # measured actuator lengths rho_b1, rho_b2, rho_c1, rho_c2 [m]
    feedback=3,  # the pose fed back x, y [m], phi [rad]
    ref=3,  # the reference x*(t)
    ref_rate=3,  # its rate [m/s, m/s, rad/s]
    progress=1,  # along the path, 0 to 1 [-]
)
"""The dm_env observation: name -> size, in ``envs.OBSERVATION`` order (a stack: q = 2N)."""


def _spec(core: RcmTracking) -> collections.OrderedDict:
    """The observation spec of a task's robot: ``OBSERVATION_SPEC`` with its n_q."""
    return collections.OrderedDict(OBSERVATION_SPEC, q=len(core.high))


def _slices(core: RcmTracking) -> dict[str, slice]:
    out, start = {}, 0
    for name, n in _spec(core).items():
        out[name] = slice(start, start + n)
        start += n
    return out


class TensegrityPhysics(mujoco.Physics):
    """dm_control Physics of the closed loop's plant; one ``step`` is one control tick.

    Made by ``TensegrityPhysics.of(core)``; ``core`` (``RcmTracking``) owns the loop. A copy
    (``copy.deepcopy``, pickle) is a Physics over the copied core's plant.
    """

    core: RcmTracking
    result: StepResult | None

    @classmethod
    def of(cls, core: RcmTracking) -> TensegrityPhysics:
        """The Physics over ``core.loop.plant``'s model and data (shared, not copied)."""
        physics = cls.__new__(cls)
        physics.__setstate__((core, None, np.zeros(len(core.high))))
        return physics

    def __getstate__(self) -> tuple[RcmTracking, StepResult | None, np.ndarray]:
        """For copy and pickle: the core (its plant holds the state), the last step, qdot."""
        return self.core, self.result, self._qdot

    def __setstate__(self, state: tuple[RcmTracking, StepResult | None, np.ndarray]) -> None:
        core, result, qdot = state
        super().__setstate__(wrapper.MjData(core.loop.plant.data))  # shares the plant's data
        self.core, self.result, self._qdot = core, result, qdot

    def after_reset(self) -> None:
        """Nothing: the closed loop's plant computes its own state (``Plant.reset``, and each
        tick's reading); dm_control's ``forward`` here, on making the Physics or a copy of it,
        would overwrite the constraint solver's warm start that the next step continues from."""

    def set_control(self, control) -> None:
        """The actuator velocities qdot [m/s] of the next tick, shape (n_q,)."""
        self._qdot = np.asarray(control, dtype=float)

    def step(self, nstep: int = 1) -> None:
        """``nstep`` control ticks under the last ``set_control``."""
        for _ in range(nstep):
            self.result = self.core.step(self._qdot)

    def timestep(self) -> float:
        """The control period [s] (a step is one control tick)."""
        return self.core.loop.dt

    @contextlib.contextmanager
    def reset_context(self):
        """The task's ``initialize_episode`` resets the closed loop (``Plant.reset`` at q0);
        unlike dm_control's, no ``mj_resetData`` before and no extra ``mj_forward`` after."""
        self.result = None
        yield self


class RcmTrackingTask(control.Task):
    """RCM path tracking as a dm_control Task: specs, episode start, reward, termination.

    Args:
        seed: Seeds the feedback noise of the first episode (None: the scenario's seed);
            later episodes continue the generator.
    """

    def __init__(self, seed: int | None = None) -> None:
        self._seed = seed
        self._first: np.ndarray | None = None
        self._slices: tuple[tuple[str, slice], ...] = ()

    def initialize_episode(self, physics: TensegrityPhysics) -> None:
        """Reset the closed loop at q0 (the scenario's rule)."""
        seed, self._seed = self._seed, None
        self._first, _ = physics.core.reset(seed)

    def before_step(self, action, physics: TensegrityPhysics) -> None:
        """The action is the actuator velocities qdot [m/s]."""
        physics.set_control(action)

    def action_spec(self, physics: TensegrityPhysics) -> specs.BoundedArray:
        """qdot [m/s], shape (n_q,) (4, or a stack's 2N), within ± the task's bound."""
        high = physics.core.high
        return specs.BoundedArray(high.shape, np.float64, -high, high, name="qdot")

    def observation_spec(self, physics: TensegrityPhysics) -> collections.OrderedDict:
        """``OBSERVATION_SPEC`` (q: the robot's n_q) as float64 arrays."""
        return collections.OrderedDict(
            (k, specs.Array((n,), np.float64, name=k)) for k, n in _spec(physics.core).items()
        )

    def get_observation(self, physics: TensegrityPhysics) -> collections.OrderedDict:
        """The state reached (or the episode's first) as ``OBSERVATION_SPEC``."""
        v = physics.result.observation if physics.result is not None else self._first
        sl = getattr(self, "_slices", ())  # (absent from a task pickled before it was cached)
        if not sl or sl[-1][1].stop != len(v):  # once per robot, not every step
            sl = self._slices = tuple(_slices(physics.core).items())
        return collections.OrderedDict([(k, v[s]) for k, s in sl])

    def get_reward(self, physics: TensegrityPhysics) -> float:
        """The step's reward (``envs.core``)."""
        return physics.result.reward

    def get_termination(self, physics: TensegrityPhysics) -> float | None:
        """0 (terminal) on a failure, 1 (truncated) at the end of the duration, else None."""
        r = physics.result
        if r.terminated:
            return 0.0
        return 1.0 if r.truncated else None


def make_dm_env(
    scenario: str | Path | Scenario,
    overrides: dict[str, Any] | None = None,
    weights: RewardWeights | None = None,
    *,
    seed: int | None = None,
    record: bool = True,
) -> control.Environment:
    """A dm_control ``control.Environment`` for RCM path tracking of a scenario.

    Args:
        scenario: A scenario TOML, a run folder, or a ``Scenario``.
        overrides: Dotted scenario keys -> values (as ``--set``).
        weights: The reward's weights.
        seed: Seeds the first episode's feedback noise (None: the scenario's seed).
        record: Log each episode as a run (``env.physics.core.episode_log()``).

    Returns:
        The environment: ``env.physics`` is a ``TensegrityPhysics``, ``env.task`` a
        ``RcmTrackingTask``; one ``env.step`` is one control tick.
    """
    core = RcmTracking(load_env_scenario(scenario, overrides), weights, record=record)
    physics = TensegrityPhysics.of(core)
    # The task ends episodes itself (failure, or the duration's last tick): no time limit.
    return control.Environment(physics, RcmTrackingTask(seed), n_sub_steps=1)
