"""The RCM path-tracking task on a scenario's closed loop: what both environments share.

One environment step is one control tick of ``tick.ClosedLoop`` — the tick ``tensegrity-sim
run`` makes — with the agent's action in place of the controller's output: the action is the
actuator velocities qdot [m/s], integrated over the tick and clipped to the joint limits
(a clipped set-point is saturation), the physics advances ``sim.substeps`` steps, the plant is
checked. The episode is logged as a run is (``episode_log``), so its summary numbers are
``tensegrity-sim run``'s when the policy is the scenario's controller.

Observation (``OBSERVATION``, SI units): the measured actuator lengths, the fed-back pose, the
reference x*(t) and its rate, and the progress along the path in [0, 1]. Reward (per step, of
the state reached): minus the weighted radius error [mm] and angle error [deg] on the RCM
constraint, minus a penalty per saturated actuator and per slack cable, and ``failure`` once
on a divergence. An episode terminates on a failure (MuJoCo warning, non-finite state, branch
flip) and is truncated at the end of the scenario's duration (the path's end, unless
``sim.duration`` says otherwise).
"""

from __future__ import annotations

import dataclasses
import math
import operator
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from controllers.errors import ConfigError
from controllers.model.checks import nonnegative
from controllers.model.robots import n_actuators
from controllers.model.stack import Stack
from tensegrity_sim.config.scenario import Scenario
from tensegrity_sim.runs.health import is_slack

__all__ = [
    "ENV_ID",
    "OBSERVATION",
    "RcmTracking",
    "RewardWeights",
    "StepResult",
    "action_bound",
    "load_env_scenario",
    "observation_names",
]

# Builds the per-step NamedTuple without its Python-level __new__ (as ``plant.tick``); the
# fields in their declared order.
_new = tuple.__new__

ENV_ID = "tensegrity_sim/RcmTracking-v0"
"""The Gymnasium id (registered when ``tensegrity_sim.envs`` is imported with gymnasium)."""
OBSERVATION = (
    *("rho_b1", "rho_b2", "rho_c1", "rho_c2"),  # measured actuator lengths [m]
    *("x_fb", "y_fb", "phi_fb"),  # the pose fed back [m, m, rad]
    *("x_ref", "y_ref", "phi_ref"),  # the reference x*(t) to track (reference.blend: blended)
    *("xdot_ref", "ydot_ref", "phidot_ref"),  # its rate [m/s, m/s, rad/s]
    "progress",  # along the path, 0 at the start, 1 at its end [-]
)
"""Names of the observation's entries, in order (shape (14,)): the paper's robot's; a stack's
are ``observation_names`` (its 2N actuators, then the same 10)."""
DEFAULT_MAX_SPEED = 0.05
"""Action bound without a scenario speed limit [m/s]: ten times the fastest the paper's
controllers ask for on its path (5.3 mm/s), so they are never clipped by it."""


@dataclass(frozen=True)
class RewardWeights:
    """Weights of the reward's terms (each term is a cost; the reward is minus their sum).

    Attributes:
        radius: Per mm of radius error |‖O_m − O_RCM‖ − R0*| [1/mm].
        angle: Per degree of angle error |φ − φ*| [1/deg].
        saturation: Per actuator whose set-point was clipped this step.
        slack: Per slack cable (``runs.health.is_slack``: pull < 1e-6 N) this step.
        failure: Once, on the step the plant diverges (the episode then terminates).
    """

    radius: float = 1.0
    angle: float = 1.0
    saturation: float = 1.0
    slack: float = 1.0
    failure: float = 100.0

    def __post_init__(self) -> None:
        """Every weight is a finite number >= 0 (each term is a cost, never a bonus)."""
        for f in dataclasses.fields(self):
            nonnegative(getattr(self, f.name), f"weights.{f.name}")


class StepResult(NamedTuple):
    """One step of the task.

    Attributes:
        observation: ``OBSERVATION`` of the state reached, shape (14,).
        reward: Minus the weighted costs of the step.
        terminated: The plant diverged (``info["error"]`` says how).
        truncated: The scenario's duration is over.
        info: ``t`` [s] (of the observation), ``radius_error`` [m], ``angle_error`` [rad],
            ``saturated`` and ``slack`` (counts), ``pull_margin`` (the smaller cable pull of the
            step minus ``tension.min_pull`` [N]), ``constraint_cost`` (max(-pull_margin, 0)
            [N]: a safe-RL cost, 0 while both cables pull at least T_min), ``error`` (str or
            None).
    """

    observation: np.ndarray
    reward: float
    terminated: bool
    truncated: bool
    info: dict[str, Any]


def observation_names(scenario: Scenario) -> tuple[str, ...]:
    """The observation's entries for the scenario's robot: ``OBSERVATION`` for the paper's,
    a stack's measured lengths ``rho_stage<k>_...`` (2N) then the same 10."""
    from tensegrity_sim.plant.layout import layout_of

    return (*layout_of(scenario.params).groups["q"], *OBSERVATION[4:])


def action_bound(scenario: Scenario) -> np.ndarray:
    """Largest |qdot| per actuator [m/s], shape (n_q,) (4, or a stack's 2N): the scenario's
    speed limit, if any, else ``DEFAULT_MAX_SPEED``."""
    n = n_actuators(scenario.params)
    limit = getattr(scenario.controller, "speed_limit_si", None)  # laws of the task family
    v = limit() if limit is not None else None
    v = DEFAULT_MAX_SPEED if v is None else (v[0] if len(set(v)) == 1 else v)
    return np.broadcast_to(np.asarray(v, float), (n,)).copy()


def load_env_scenario(
    scenario: str | Path | Scenario, overrides: dict[str, Any] | None = None
) -> Scenario:
    """A scenario object, a scenario TOML (with dotted-key ``overrides``), or a run folder."""
    if isinstance(scenario, Scenario):
        if overrides:
            raise ConfigError("overrides apply to a scenario file, not to a Scenario object")
        return scenario
    from tensegrity_sim.config.scenario import load_scenario

    path = Path(scenario)
    return load_scenario(path / "scenario.toml" if path.is_dir() else path, overrides)


class RcmTracking:
    """RCM path tracking of a scenario, one step per control tick of its closed loop.

    Args:
        scenario: The robot, path, feedback (kind, noise), seed and timing.
        weights: The reward's weights.
        record: Log every step as a run does (``episode_log``); off saves the copying.

    Attributes:
        loop: The closed loop (``tick.ClosedLoop``): its plant is the environment's physics.
        q0: The initial configuration [m], shape (4,) (the scenario's rule, as ``run``).
        plan: The law's preparation (``laws.prepare``: global_plan's plan), or None.
        high: The action bound [m/s], shape (4,) (actions are clipped to [-high, high]).
        steps: Steps of an episode (the run's rows).
        last_record: The last step's ``tick.TickRecord`` (None after reset).
    """

    def __init__(
        self, scenario: Scenario, weights: RewardWeights | None = None, *, record: bool = True
    ) -> None:
        from tensegrity_sim.plant.stack_tick import closed_loop
        from tensegrity_sim.preparation.registry import prepare
        from tensegrity_sim.runs.loop import initial_configuration

        self.scenario = scenario
        self.weights = weights or RewardWeights()
        self.record = record
        self.loop = closed_loop(scenario, log=record)
        # As ``run``: the law's offline work (global_plan: its plan, where the run starts),
        # kept for the controller policy.
        self.plan = prepare(scenario)
        self.q0 = initial_configuration(scenario, self.plan)
        self.high = action_bound(scenario)
        self.steps = self.loop.ticks
        path = scenario.path
        self._rx, self._ry = float(path.rcm[0]), float(path.rcm[1])
        self._start, self._speed_len = path.start_time, path.speed / path.length
        self._hi = self.high.tolist()
        # one bound for every actuator (the usual case): the in-box check is min and max
        self._h = self._hi[0] if len(set(self._hi)) == 1 else None
        act = self.loop.plant.ids.actuator
        p = scenario.params
        cables = p.cable_actuators if isinstance(p, Stack) else (2, 3)
        # the cables' servo forces (minus their pulls) out of a tick's actuator forces: a tuple,
        # for cables come in pairs and a robot that runs has a cable cross (phi needs one)
        self._cable_forces = operator.itemgetter(*(int(act[i]) for i in cables))
        self._n = len(act)
        self._t_min = scenario.tension.min_pull
        self._first_reset = True
        self._count = 0
        self._done = True
        self._error: str | None = None
        self.last_record = None
        self._t0: float = 0.0
        self._t_end: float | None = None

    # --- episode ---------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode at q0 (at rest, servos preloaded); returns (observation, info).

        Args:
            seed: Seeds the feedback noise (the task's only randomness). None: the scenario's
                seed on the first reset, afterwards the generator goes on.
        """
        if seed is None and self._first_reset:
            seed = self.scenario.seed
        self._first_reset = False
        obs = self.loop.reset(self.q0, seed=seed)
        self._count = 0
        self._done = False
        self._error = None
        self.last_record = None
        self._t0, self._t_end = time.perf_counter(), None
        return self._vector(obs), {"t": obs.reading.t}

    def step(self, action) -> StepResult:
        """Apply the actuator velocities ``action`` [m/s] (clipped to ±high) over one tick.

        Raises:
            ConfigError: if the episode is over (reset first) or the action is not 4 numbers.
        """
        if self._done:
            raise ConfigError("step() after the episode ended: call reset() first")
        n = self._n
        if type(action) is np.ndarray and action.shape == (n,):
            a = action.tolist()  # the usual case, fast
        else:
            arr = np.asarray(action, dtype=float).reshape(-1)
            if arr.shape != (n,):
                raise ConfigError(
                    f"action: expected {n} actuator velocities [m/s], got shape {arr.shape}"
                )
            a = arr.tolist()
        # Clip to the action box (a NaN stays NaN: the tick then fails on it). The usual
        # in-box action is checked by two C calls, not clipped element by element: between
        # MuJoCo steps Python costs about 1.7 x its cost alone (docs/benchmarks.md).
        h = self._h
        if h is None or not -h <= min(a) or not max(a) <= h:
            a = [h if v > h else (-h if v < -h else v) for v, h in zip(a, self._hi, strict=True)]
        rec = self.last_record = self.loop.step(a)  # logs it when recording
        self._count += 1
        pulls = [-f for f in self._cable_forces(rec.actuator_force)]  # servo forces: -pulls
        slack = sum(map(is_slack, pulls))
        margin = min(pulls) - self._t_min  # the pull margin over T_min [N]
        saturated = int(sum(rec.sat))
        w = self.weights
        cost = w.saturation * saturated + w.slack * slack
        if rec.error is not None:
            self._done, self._error = True, rec.error
            self._t_end = time.perf_counter()
            info = {"t": rec.obs.reading.t, "radius_error": math.nan, "angle_error": math.nan,
                    "saturated": saturated, "slack": slack, "pull_margin": margin,
                    "constraint_cost": max(-margin, 0.0), "error": rec.error}  # fmt: skip
            return _new(StepResult, (self._vector(rec.obs), -(cost + w.failure), True, False,
                                     info))  # fmt: skip
        obs = self.loop.observe()
        r, ref = obs.reading, obs.ref
        x, y, phi = r.pose
        radius = abs(math.hypot(x - self._rx, y - self._ry) - ref.R0)
        angle = abs(phi - ref.phi)
        cost += w.radius * radius * 1e3 + w.angle * math.degrees(angle)
        truncated = self._count >= self.steps
        if truncated:
            self._done, self._t_end = True, time.perf_counter()
        info = {"t": r.t, "radius_error": radius, "angle_error": angle, "saturated": saturated,
                "slack": slack, "pull_margin": margin, "constraint_cost": max(-margin, 0.0),
                "error": None}  # fmt: skip
        return _new(StepResult, (self._vector(obs), -cost, False, truncated, info))

    def _vector(self, obs) -> np.ndarray:
        r, ref = obs.reading, obs.target  # the reference to track (the blended path, if set)
        s = (r.t - self._start) * self._speed_len
        progress = 0.0 if s <= 0.0 else (1.0 if s >= 1.0 else s)
        return np.array([*r.q, *obs.feedback, *ref.x, *ref.xdot, progress])

    # --- what the episode produced -------------------------------------------------------
    def episode_log(self):
        """The episode so far as a run's log (``runlog.RunLog``: the same columns, derived
        ones included), for ``metrics.log_metrics`` or ``results.write_run``.

        Raises:
            ConfigError: if the task does not record, or no episode was started.
        """
        from tensegrity_sim.plant.runlog import RunLog
        from tensegrity_sim.runs.loop import derive_log

        log = self.loop.log
        if log is None or self._first_reset:
            raise ConfigError("episode_log(): the task was made with record=False, or not reset")
        if self._error is not None:
            status = "failed"
        else:
            status = "ok" if self._count >= self.steps else "interrupted"
        # Wall time from reset to the episode's end (or now): the agent's time included, as a
        # run's includes its controller's.
        wall = (self._t_end if self._t_end is not None else time.perf_counter()) - self._t0
        return RunLog(derive_log(self.scenario, self.loop.plant, log), log.states, status,
                      self._error, wall, np.asarray(self.q0, dtype=float))  # fmt: skip
