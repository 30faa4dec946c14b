"""The agent-environment loop on the RCM tracking task: a random policy, the paper's Eq. 14 as
a policy, and a (tiny) learner plugged into the same loop.

    python docs/examples/rl_loop.py [SCENARIO] [DURATION_S]

Trains nothing heavy: the learner is a random search over one number (a gain on the Eq. 14
action), a few short episodes; docs/environments.md shows where a real learner goes.
"""

from __future__ import annotations

import sys

import gymnasium as gym
import numpy as np

import tensegrity_sim.envs as envs  # registers tensegrity_sim/RcmTracking-v0


def episode(env, policy, seed=None):
    """Run one episode; returns (return, mean radius error [mm], mean angle error [deg])."""
    obs, info = env.reset(seed=seed)
    total, radius, angle, n = 0.0, 0.0, 0.0, 0
    done = False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy(obs, info))
        total += reward
        if not terminated:
            radius, angle, n = radius + info["radius_error"], angle + info["angle_error"], n + 1
        done = terminated or truncated
    return total, 1e3 * radius / max(n, 1), np.degrees(angle / max(n, 1))


def main(scenario: str = "scenarios/paper_fig3.toml", duration: float = 10.0) -> None:
    env = gym.make(envs.ENV_ID, scenario=scenario, overrides={"sim.duration": duration})
    task = env.unwrapped.task
    print(
        f"{task.scenario.name}: {task.steps} steps of {task.loop.dt * 1e3:g} ms, "
        f"actions within +-{task.high[0] * 1e3:g} mm/s"
    )

    # 1. A random policy: uniform actuator velocities within the action space.
    env.action_space.seed(0)
    random_policy = lambda obs, info: env.action_space.sample()  # noqa: E731
    print(
        "random   return {:10.1f}  radius {:.3f} mm  angle {:.3f} deg".format(
            *episode(env, random_policy)
        )
    )

    # 2. Eq. 14 (the scenario's controller, k = 1e6) as a policy: the run's numbers.
    eq14 = envs.ControllerPolicy(task.scenario, task.plan)
    print(
        "Eq. 14   return {:10.1f}  radius {:.3f} mm  angle {:.3f} deg".format(*episode(env, eq14))
    )

    # 3. A learner in the same loop: random search over a gain c on Eq. 14's action.
    rng, best_c, best = np.random.default_rng(1), 1.0, episode(env, eq14)[0]
    for _ in range(4):
        c = best_c * np.exp(rng.normal(0.0, 0.3))
        ret = episode(env, lambda obs, info, c=c: c * eq14(obs, info))[0]
        if ret > best:
            best_c, best = c, ret
    print(f"learned  gain c = {best_c:.3f} on Eq. 14, return {best:10.1f}")
    env.close()


if __name__ == "__main__":
    main(*(sys.argv[1:2] or []), *(float(a) for a in sys.argv[2:3]))
