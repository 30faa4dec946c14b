"""Learning environments for RCM path tracking, built from any scenario file.

* ``make_dm_env(scenario)``: a dm_control ``control.Environment`` (``dm_env`` specs; Physics of
  the generated model, a Task for RCM path tracking) — dm_control is a dependency.
* ``gymnasium.make("tensegrity_sim/RcmTracking-v0", scenario=PATH)``: a Gymnasium ``Env`` on
  the same task, registered when this package is imported and gymnasium is installed (extra
  ``rl``).

Both are a task on top of the scenario's closed loop (``tick.ClosedLoop``), not a second loop:
one step is one control tick of ``tensegrity-sim run`` with the action (actuator velocities)
in place of the controller's output, so the scenario's controller run as a policy
(``ControllerPolicy``) reproduces the run's numbers. Observation, reward, termination and
truncation: ``envs.core``. docs/environments.md shows the loop with a random policy, an Eq. 14
policy and a learner.
"""

from __future__ import annotations

from tensegrity_sim.envs.core import (
    ENV_ID,
    OBSERVATION,
    RcmTracking,
    RewardWeights,
    StepResult,
    action_bound,
    load_env_scenario,
)
from tensegrity_sim.envs.dm import RcmTrackingTask, TensegrityPhysics, make_dm_env
from tensegrity_sim.envs.policies import ControllerPolicy

__all__ = [
    "ENV_ID",
    "OBSERVATION",
    "ControllerPolicy",
    "RcmTracking",
    "RcmTrackingTask",
    "RewardWeights",
    "StepResult",
    "TensegrityPhysics",
    "action_bound",
    "load_env_scenario",
    "make_dm_env",
]

try:
    import gymnasium  # noqa: F401
except ImportError:  # the rl extra is not installed: the dm_env environment still works
    pass
else:
    from tensegrity_sim.envs.gym import register

    register()
