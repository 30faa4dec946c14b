"""N RCM tracking environments stepped together in worker processes (a Gymnasium VectorEnv).

``gymnasium.vector.AsyncVectorEnv`` runs one process per environment and exchanges one
message per environment and step; an environment step here costs ~0.1-0.15 ms, less than that
exchange, so it is slower than one environment alone. ``RcmTrackingVector`` puts
num_envs / workers environments in each of ``workers`` processes (one per core by default,
this process being one of them), exchanges one message per worker and step (the actions in,
the batched results out), and steps its own share while the workers step theirs. Also made by
``gymnasium.make_vec("tensegrity_sim/RcmTracking-v0", num_envs=N, scenario=PATH,
vectorization_mode="vector_entry_point")``.

Autoreset: next-step (Gymnasium's default): the step after an environment's episode ended
resets it (its action is ignored) and returns its first observation, reward 0.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium.vector import VectorEnv
from gymnasium.vector.utils import batch_space
from gymnasium.vector.vector_env import AutoresetMode

from controllers.errors import ConfigError
from tensegrity_sim.config.scenario import Scenario
from tensegrity_sim.envs.core import (
    RcmTracking,
    RewardWeights,
    load_env_scenario,
    observation_names,
)

__all__ = ["INFO_KEYS", "RcmTrackingVector"]

INFO_KEYS = ("t", "radius_error", "angle_error", "saturated", "slack", "pull_margin",
             "constraint_cost")  # fmt: skip
"""The per-environment entries of a step's info (arrays of num_envs; ``_key``: all True)."""


class _Group:
    """Some of the vector's environments, stepped one after the other (in one process)."""

    def __init__(self, scenario: Scenario, weights: RewardWeights | None, n: int) -> None:
        self.tasks = [RcmTracking(scenario, weights, record=False) for _ in range(n)]
        self.done = [False] * n
        self.width = len(observation_names(scenario))

    def reset(self, seeds: list[int | None]) -> np.ndarray:
        obs = np.empty((len(self.tasks), self.width))
        for i, task in enumerate(self.tasks):
            obs[i] = task.reset(seeds[i])[0]
        self.done = [False] * len(self.tasks)
        return obs

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.tasks)
        obs = np.empty((n, self.width))
        out = np.zeros((n, 3 + len(INFO_KEYS)))  # reward, terminated, truncated, info
        for i, task in enumerate(self.tasks):
            if self.done[i]:  # next-step autoreset: the action is ignored
                obs[i], info = task.reset(None)
                out[i, 3] = info["t"]
                self.done[i] = False
                continue
            r = task.step(actions[i])
            obs[i] = r.observation
            out[i, :3] = r.reward, r.terminated, r.truncated
            out[i, 3:] = [r.info[k] for k in INFO_KEYS]
            self.done[i] = r.terminated or r.truncated
        return obs, out


def _worker(conn, scenario: Scenario, weights: RewardWeights | None, n: int) -> None:
    """Serve a group of n environments: ("reset", seeds), ("step", actions), ("close", _)."""
    group = _Group(scenario, weights, n)
    try:
        while True:
            cmd, arg = conn.recv()
            if cmd == "reset":
                conn.send(group.reset(arg))
            elif cmd == "step":
                conn.send(group.step(arg))
            else:
                return
    except (EOFError, KeyboardInterrupt):
        return
    finally:
        conn.close()


class RcmTrackingVector(VectorEnv):
    """num_envs RCM tracking environments in ``workers`` processes, stepped together.

    Args:
        scenario: A scenario TOML, a run folder, or a ``Scenario`` (the same for all).
        num_envs: Environments.
        overrides: Dotted scenario keys -> values (as ``--set``).
        weights: The reward's weights.
        workers: Processes stepping them, this one included (default: one per available
            core, at most num_envs); environment i lives in process i mod workers (0: here).
    """

    metadata: ClassVar[dict[str, Any]] = {"autoreset_mode": AutoresetMode.NEXT_STEP,
                                          "render_modes": []}  # fmt: skip

    def __init__(
        self,
        scenario: str | Path | Scenario,
        num_envs: int = 2,
        overrides: dict[str, Any] | None = None,
        weights: RewardWeights | dict[str, float] | None = None,
        workers: int | None = None,
    ) -> None:
        from tensegrity_sim.envs.core import action_bound
        from tensegrity_sim.render.parallel import available_cores

        if not (isinstance(num_envs, int) and num_envs >= 1):
            raise ConfigError(f"num_envs = {num_envs!r}: allowed a whole number >= 1")
        if isinstance(weights, dict):
            weights = RewardWeights(**weights)
        self.scenario = load_env_scenario(scenario, overrides)
        w = min(num_envs, workers if workers is not None else available_cores())
        if w < 1:
            raise ConfigError(f"workers = {workers!r}: allowed a whole number >= 1")
        self.num_envs, self.workers = num_envs, w
        high = action_bound(self.scenario)
        self._n_q = len(high)  # 4, or a stack's 2N
        self.single_action_space = gym.spaces.Box(-high, high, dtype=np.float64)
        self._width = len(observation_names(self.scenario))  # 14; a stack's 2N + 10
        self.single_observation_space = gym.spaces.Box(-np.inf, np.inf, (self._width,),
                                                       dtype=np.float64)  # fmt: skip
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        # Group 0 is stepped in this process while the workers step theirs: a worker's
        # wake-up and the exchange hide behind this process's share of the steps.
        self._groups = [list(range(i, num_envs, w)) for i in range(w)]
        self._local = _Group(self.scenario, weights, len(self._groups[0]))
        ctx = mp.get_context("spawn")  # a fresh interpreter: no forked MuJoCo or GL state
        self._conns, self._procs = [], []
        for group in self._groups[1:]:
            parent, child = ctx.Pipe()
            p = ctx.Process(target=_worker, args=(child, self.scenario, weights, len(group)),
                            daemon=True)  # fmt: skip
            p.start()
            child.close()
            self._conns.append(parent)
            self._procs.append(p)
        self._first = True
        self.closed = False

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset every environment; environment i gets seed + i (a list: its own seed; None:
        the scenario's seed + i on the first reset, afterwards the generators go on)."""
        n = self.num_envs
        if isinstance(seed, list | tuple):
            if len(seed) != n:
                raise ConfigError(f"reset(seed=...): {len(seed)} seeds for {n} environments")
            seeds = list(seed)
        elif seed is not None:
            seeds = [seed + i for i in range(n)]
        elif self._first:
            seeds = [self.scenario.seed + i for i in range(n)]
        else:
            seeds = [None] * n
        self._first = False
        remote = self._groups[1:]
        for conn, group in zip(self._conns, remote, strict=True):
            conn.send(("reset", [seeds[i] for i in group]))
        obs = np.empty((n, self._width))
        obs[self._groups[0]] = self._local.reset([seeds[i] for i in self._groups[0]])
        for conn, group in zip(self._conns, remote, strict=True):
            obs[group] = conn.recv()
        return obs, {}

    def step(self, actions) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict]:
        """One control tick of every environment; actions [m/s], shape (num_envs, n_q)."""
        a = np.asarray(actions, dtype=float).reshape(self.num_envs, self._n_q)
        remote = self._groups[1:]
        for conn, group in zip(self._conns, remote, strict=True):
            conn.send(("step", a[group]))
        obs = np.empty((self.num_envs, self._width))
        out = np.empty((self.num_envs, 3 + len(INFO_KEYS)))
        obs[self._groups[0]], out[self._groups[0]] = self._local.step(a[self._groups[0]])
        for conn, group in zip(self._conns, remote, strict=True):
            obs[group], out[group] = conn.recv()
        info: dict[str, Any] = {}
        for k, key in enumerate(INFO_KEYS):
            v = out[:, 3 + k]
            info[key] = v.astype(int) if key in ("saturated", "slack") else v
            info[f"_{key}"] = np.ones(self.num_envs, dtype=bool)
        return obs, out[:, 0].copy(), out[:, 1] > 0, out[:, 2] > 0, info

    def close_extras(self, **kwargs: Any) -> None:
        """Stop the workers."""
        for conn in self._conns:
            with contextlib.suppress(BrokenPipeError, OSError):
                conn.send(("close", None))
        for p in self._procs:
            p.join(timeout=10.0)
            if p.is_alive():
                p.kill()
                p.join()
        for conn in self._conns:
            conn.close()
