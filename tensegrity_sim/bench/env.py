"""Benchmarks of the environments: a step against a closed-loop tick of ``run``, and the
throughput of N environments stepped together in worker processes (``envs.vector``, and
``gymnasium.vector.AsyncVectorEnv`` for reference).

Each figure is the best of ``repeat`` episodes of the scenario, timed in turn (wall time per
step or tick, the policy or controller included: Eq. 14 in both, so the difference is the
environment's).
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np

from tensegrity_sim.config.scenario import Scenario

__all__ = ["EnvBench", "VectorBench", "bench_env", "bench_vector"]


class EnvBench(NamedTuple):
    """Wall time per control tick [s] of the loop and per step of each environment.

    Attributes:
        ticks: Ticks (steps) of an episode.
        loop_tick: ``simulate`` (run's loop, its logging included), per tick.
        gym_step: ``gymnasium.make(...)`` (its wrappers included) stepped by the scenario's
            controller as a policy, per step, the policy included.
        gym_step_bare: The same on the unwrapped environment.
        dm_step: ``make_dm_env`` (``control.Environment``), per step, the policy included.
    """

    ticks: int
    loop_tick: float
    gym_step: float
    gym_step_bare: float
    dm_step: float


class VectorBench(NamedTuple):
    """Environment steps per second, one environment against N stepped together.

    Attributes:
        steps: Steps timed per environment.
        single: One environment (the task, unwrapped) in this process [1/s].
        vector: num_envs -> ``RcmTrackingVector`` (its workers: one per core), total
            environment steps per second [1/s].
        workers: Worker processes of ``RcmTrackingVector``.
        gymnasium_async: ``gymnasium.vector.AsyncVectorEnv`` of 2 (one process each) [1/s].
    """

    steps: int
    single: float
    vector: dict[int, float]
    workers: int
    gymnasium_async: float


def _episode_gym(env, policy) -> float:
    obs, info = env.reset()
    t0 = time.perf_counter()
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy(obs, info))
        done = terminated or truncated
    return time.perf_counter() - t0


def bench_env(scenario: Scenario, repeat: int = 3) -> EnvBench:
    """Time the loop's tick and both environments' steps on the scenario.

    The four are timed in turn, ``repeat`` rounds, best of each kept: a shared machine's load
    drifts, and interleaving gives each the same chances.
    """
    import gymnasium as gym

    import tensegrity_sim.envs as envs
    from tensegrity_sim.runs.loop import simulate

    wrapped = gym.make(envs.ENV_ID, scenario=scenario, record=True)
    bare = wrapped.unwrapped
    policy = envs.ControllerPolicy(scenario, bare.task.plan)
    dm = envs.make_dm_env(scenario)
    n = bare.task.steps

    def episode_dm() -> float:
        ts = dm.reset()
        t0 = time.perf_counter()
        while not ts.last():
            ts = dm.step(policy(ts.observation))
        return time.perf_counter() - t0

    best = [np.inf] * 4
    for _ in range(repeat):
        times = (simulate(scenario, progress=False).wall_time, _episode_gym(wrapped, policy),
                 _episode_gym(bare, policy), episode_dm())  # fmt: skip
        best = [min(b, t) for b, t in zip(best, times, strict=True)]
    return EnvBench(n, *(b / n for b in best))


def _make(scenario_path: str, overrides: dict):
    import gymnasium as gym

    import tensegrity_sim.envs as envs

    return gym.make(envs.ENV_ID, scenario=scenario_path, overrides=overrides, record=False)


def bench_vector(scenario_path: str, overrides: dict | None = None,
                 sizes: tuple[int, ...] = (2, 4, 8), steps: int = 3000) -> VectorBench:  # fmt: skip
    """Environment steps per second of one environment and of N together, random actions.

    Args:
        scenario_path: A scenario TOML (each worker loads it).
        overrides: Dotted scenario keys -> values; the duration should cover ``steps`` ticks.
        sizes: The numbers of environments of ``RcmTrackingVector`` timed.
        steps: Steps per environment timed (after reset; the workers' start-up excluded).
    """
    import functools

    import gymnasium as gym

    from tensegrity_sim.config.scenario import load_scenario
    from tensegrity_sim.envs.core import RcmTracking
    from tensegrity_sim.envs.vector import RcmTrackingVector

    overrides = dict(overrides or {})
    scenario = load_scenario(scenario_path, overrides)
    task = RcmTracking(scenario, record=False)
    rng = np.random.default_rng(0)
    n_max = max((*sizes, 2))
    # Small random velocities (a random walk of about a millimetre): the plant stays admissible.
    actions = rng.uniform(-0.1, 0.1, (steps, n_max, 4)) * task.high
    task.reset()
    t0 = time.perf_counter()
    for k in range(steps):
        task.step(actions[k, 0])
    single = steps / (time.perf_counter() - t0)
    rates, workers = {}, 1
    for n in sizes:
        vec = RcmTrackingVector(scenario, n)
        workers = vec.workers
        try:
            vec.reset(seed=0)
            t0 = time.perf_counter()
            for k in range(steps):
                vec.step(actions[k, :n])
            rates[n] = n * steps / (time.perf_counter() - t0)
        finally:
            vec.close()
    make = functools.partial(_make, scenario_path, overrides)
    ref = gym.vector.AsyncVectorEnv([make] * 2)
    try:
        ref.reset(seed=0)
        t0 = time.perf_counter()
        for k in range(steps):
            ref.step(actions[k, :2])
        async_rate = 2 * steps / (time.perf_counter() - t0)
    finally:
        ref.close()
    return VectorBench(steps, single, rates, workers, async_rate)
