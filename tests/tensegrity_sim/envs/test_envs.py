"""The learning environments (tensegrity_sim.envs): one step is one tick of the run's loop.

The scenario's controller run as a policy through either environment gives ``run``'s numbers
(short runs here; the whole paper path with --slow); Gymnasium's ``check_env`` and dm_env's
conformance mixin pass; seeding, termination, the reward and a vector of environments.
"""

from __future__ import annotations

import copy
import math
import os
import pickle
import unittest
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym
import numpy as np
import pytest
from dm_env import StepType, test_utils

import tensegrity_sim.envs as envs
from controllers.errors import ConfigError
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.runs.loop import simulate
from tensegrity_sim.runs.metrics import log_metrics

SCENARIO = Path(__file__).resolve().parents[3] / "scenarios" / "paper_fig3.toml"
SHORT = {"sim.duration": 1.0, "path.speed": 0.02}  # 251 ticks, the platform moves
TINY = {"sim.duration": 0.04}  # 11 ticks: episodes end within the conformance tests


def _numbers(summary: dict) -> dict[str, float]:
    """Every number of a summary, flattened (lists and nested dicts by key path)."""
    out: dict[str, float] = {}

    def walk(prefix: str, v) -> None:
        if isinstance(v, dict):
            for k, w in v.items():
                walk(f"{prefix}.{k}", w)
        elif isinstance(v, list | tuple):
            for i, w in enumerate(v):
                walk(f"{prefix}[{i}]", w)
        elif isinstance(v, int | float) and not isinstance(v, bool):
            out[prefix] = float(v)

    walk("", summary)
    return out


def _run_gym(scenario, policy_factory=envs.ControllerPolicy):
    env = gym.make(envs.ENV_ID, scenario=scenario)
    policy = policy_factory(scenario, env.unwrapped.task.plan)
    obs, info = env.reset()
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy(obs, info))
        done = terminated or truncated
    log = env.unwrapped.episode_log()
    env.close()
    return log


def _run_dm(scenario):
    env = envs.make_dm_env(scenario)
    policy = envs.ControllerPolicy(scenario, env.physics.core.plan)
    ts = env.reset()
    while not ts.last():
        ts = env.step(policy(ts.observation, {"t": env.physics.core.loop.plant.time}))
    return env.physics.core.episode_log()


def _assert_same_run(scenario, env_log) -> None:
    """The environment's episode is the run: same rows, same summary numbers (1e-9)."""
    run = simulate(scenario, progress=False)
    assert env_log.status == run.status == "ok"
    assert env_log.data.shape == run.data.shape
    assert np.abs(env_log.data - run.data).max() <= 1e-9
    assert np.array_equal(env_log.states, run.states)
    a, b = _numbers(log_metrics(scenario, run)), _numbers(log_metrics(scenario, env_log))
    assert a.keys() == b.keys() and len(a) > 10
    worst = max(abs(a[k] - b[k]) for k in a)
    assert worst <= 1e-9, {k: (a[k], b[k]) for k in a if abs(a[k] - b[k]) > 1e-9}


@pytest.mark.parametrize("k", [0.0, 1e6], ids=["eq13", "eq14"])
def test_controller_policy_reproduces_run_short(k: float) -> None:
    """Eq. 13 (k = 0) and Eq. 14 as policies, through either environment, give run's numbers."""
    scenario = load_scenario(SCENARIO, {**SHORT, "controller.k": k})
    _assert_same_run(scenario, _run_gym(scenario))
    _assert_same_run(scenario, _run_dm(scenario))


def test_controller_policy_tracks_the_blended_reference_as_run_does() -> None:
    """With reference.blend the observed reference is the blended one: a run's numbers still."""
    fast = Path(SCENARIO).parent / "tension_fast.toml"
    # 20 mm/s over corner B (7.2 s): the rates stay inside the default action bound
    scenario = load_scenario(fast, {"sim.duration": 7.6, "path.speed": 0.02,
                                    "reference.blend": 0.2})  # fmt: skip
    assert scenario.path.target(7.19) != scenario.path.reference(7.19)
    _assert_same_run(scenario, _run_gym(scenario))


@pytest.mark.slow
@pytest.mark.parametrize("k", [0.0, 1e6], ids=["eq13", "eq14"])
def test_controller_policy_reproduces_run_paper_path(k: float) -> None:
    """The same over the whole paper path (120 s, 30 073 ticks)."""
    scenario = load_scenario(SCENARIO, {"controller.k": k})
    _assert_same_run(scenario, _run_gym(scenario))
    _assert_same_run(scenario, _run_dm(scenario))


def test_gymnasium_check_env_passes() -> None:
    """Gymnasium's own checker (spaces, reset/step API, seeding determinism, render)."""
    from gymnasium.utils.env_checker import check_env

    env = gym.make(envs.ENV_ID, scenario=str(SCENARIO), overrides=TINY, render_mode="rgb_array",
                   render_size=(160, 120))  # fmt: skip
    check_env(env.unwrapped)
    env.reset(seed=0)
    env.step(env.action_space.sample())
    frame = env.render()
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8 and frame.std() > 10
    env.close()


class DmEnvConformance(test_utils.EnvironmentTestMixin, unittest.TestCase):
    """dm_env's conformance tests on make_dm_env; the action sequence ends two episodes."""

    def make_object_under_test(self):
        return envs.make_dm_env(SCENARIO, TINY)

    def make_action_sequence(self):
        for _ in range(2 * (self.environment.physics.core.steps + 1) + 3):
            yield self.make_action()


def test_dm_env_specs_and_episode_end() -> None:
    """Specs by name; the episode is as long as the run; the last step truncates (discount 1)."""
    env = envs.make_dm_env(SCENARIO, TINY)
    spec = env.observation_spec()
    assert list(spec) == ["q", "feedback", "ref", "ref_rate", "progress"]
    assert sum(s.shape[0] for s in spec.values()) == len(envs.OBSERVATION)
    a = env.action_spec()
    assert a.shape == (4,) and np.all(a.maximum == envs.action_bound(env.physics.core.scenario))
    assert env.physics.timestep() == env.physics.core.loop.dt  # a step is a control tick
    ts, n = env.reset(), 0
    assert ts.step_type is StepType.FIRST and ts.observation["progress"][0] == 0.0
    while not ts.last():
        ts = env.step(np.zeros(4))
        n += 1
    assert n == env.physics.core.steps and ts.discount == 1.0
    assert env.step(np.zeros(4)).step_type is StepType.FIRST  # a new episode


def _copies_step_as_the_original(env, step, state) -> None:
    """A deep copy and a pickled copy of env each step as env does from where it was copied,
    and stepping them leaves env as it was (its plant's state, its noise generator)."""
    actions = np.random.default_rng(7).uniform(-5e-3, 5e-3, (30, 4))
    before = state(env)
    runs = []
    for twin in (copy.deepcopy(env), pickle.loads(pickle.dumps(env))):
        runs.append([step(twin, a) for a in actions])
        assert np.array_equal(state(env), before)  # the original did not move
    ours = [step(env, a) for a in actions]
    for theirs in runs:
        assert all(np.array_equal(x, y) for x, y in zip(ours, theirs, strict=True))


def test_environments_deep_copy_and_pickle() -> None:
    """The Gymnasium env (as learners copy it: ``env.unwrapped``), the dm_env environment and
    the task under both: copies are independent and step bit for bit as the original (noisy,
    delayed pose feedback: the generator and the delay line are copied too)."""
    noisy = {**SHORT, "feedback.kind": "pose", "feedback.noise_position": 1e-4,
             "feedback.latency": 0.008}  # fmt: skip
    g = gym.make(envs.ENV_ID, scenario=SCENARIO, overrides=noisy, render_mode="rgb_array",
                 render_size=(80, 60)).unwrapped  # fmt: skip
    g.reset()
    for _ in range(5):
        g.step(np.zeros(4))
    g.render()  # a copy opens its own renderer
    _copies_step_as_the_original(g, lambda e, a: e.step(a)[0],
                                 lambda e: e.task.loop.plant.get_state())  # fmt: skip
    assert copy.deepcopy(g).render().shape == (60, 80, 3)
    g.close()
    d = envs.make_dm_env(SCENARIO, noisy)
    d.reset()
    _copies_step_as_the_original(d, lambda e, a: e.step(a).observation["feedback"],
                                 lambda e: e.physics.core.loop.plant.get_state())  # fmt: skip
    core = envs.RcmTracking(load_scenario(SCENARIO, noisy))
    core.reset()
    _copies_step_as_the_original(core, lambda e, a: e.step(a).observation,
                                 lambda e: e.loop.plant.get_state())  # fmt: skip


def test_seeding_the_feedback_noise() -> None:
    """With noisy pose feedback: the same seed gives the same episode, another seed another."""
    noisy = {**TINY, "feedback.kind": "pose", "feedback.noise_position": 1e-4}
    env = gym.make(envs.ENV_ID, scenario=SCENARIO, overrides=noisy)

    def episode(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(5):
            out.append(env.step(np.zeros(4))[0])
        return np.array(out)

    a, b, c = episode(1), episode(1), episode(2)
    assert np.array_equal(a, b)
    assert not np.array_equal(a[:, 4:7], c[:, 4:7])  # the fed-back pose differs
    assert np.array_equal(a[:, :4], c[:, :4])  # the plant does not (zero action)


def test_reward_terms_and_termination_on_failure() -> None:
    """The reward is minus the weighted costs of the step; a divergence terminates."""
    w = envs.RewardWeights(radius=2.0, angle=0.5, saturation=3.0, slack=4.0, failure=50.0)
    task = envs.RcmTracking(load_scenario(SCENARIO, TINY), w)
    task.reset()
    r = task.step(np.zeros(4))
    i = r.info
    cost = (2.0 * i["radius_error"] * 1e3 + 0.5 * math.degrees(i["angle_error"])
            + 3.0 * i["saturated"] + 4.0 * i["slack"])  # fmt: skip
    assert r.reward == pytest.approx(-cost, rel=1e-12) and r.reward < 0
    assert not r.terminated and not r.truncated
    # Push a bar beyond its limit: the set-point is clipped (saturation), the action bounded.
    task.reset()
    q_min = task.scenario.params.q_min
    n = math.ceil((task.q0[0] - q_min[0]) / (task.high[0] * task.loop.dt)) + 1
    for _ in range(min(n, task.steps - 1)):
        r = task.step([-1.0, 0.0, 0.0, 0.0])  # clipped to -high
    if n < task.steps:
        assert r.info["saturated"] >= 1
    task.reset()
    task.loop.plant.failure = lambda: "branch flip (test)"  # the plant reports a divergence
    r = task.step(np.zeros(4))
    assert r.terminated and not r.truncated and r.info["error"] == "branch flip (test)"
    assert r.reward <= -50.0
    assert task.episode_log().status == "failed"
    with pytest.raises(ConfigError, match="reset"):
        task.step(np.zeros(4))


@pytest.mark.parametrize("limit", [None, (0.01, 0.02, 0.005, 0.03)])
def test_the_action_applied_is_the_action_clipped_to_the_box(limit) -> None:
    """Whatever the action (inside the box, beyond it, NaN), the tick gets it clipped
    elementwise to +-high, for one bound for all actuators and for one per actuator."""
    over = dict(TINY, **{"sim.duration": 0.2})
    if limit is not None:
        over |= {"controller.law": "sns", "controller.speed_limit": limit}
    task = envs.RcmTracking(load_scenario(SCENARIO, over))
    high = task.high
    assert (len(set(high.tolist())) == 1) == (limit is None)
    rng = np.random.default_rng(5)
    task.reset()
    for k in range(40):
        a = rng.uniform(-1.5, 1.5, 4) * high * (0.5 if k % 2 else 1.0)  # half inside the box
        if k == 39:
            a[1] = np.nan  # the tick fails on it, unclipped
        r = task.step(a)
        want = np.where(np.isnan(a), a, np.clip(a, -high, high))
        np.testing.assert_array_equal(np.asarray(task.last_record.qdot), want)
        if r.terminated or r.truncated:
            break
    assert k == 39 and r.terminated, "the NaN action ends the episode"


def test_bad_inputs_fail_clearly() -> None:
    """Wrong action shapes, negative weights, unknown render modes raise ConfigError."""
    task = envs.RcmTracking(load_scenario(SCENARIO, TINY))
    task.reset()
    with pytest.raises(ConfigError, match="4 actuator velocities"):
        task.step([0.0, 0.0])
    with pytest.raises(ConfigError, match="radius"):
        envs.RewardWeights(radius=-1.0)
    from tensegrity_sim.envs.gym import RcmTrackingEnv

    with pytest.raises(ConfigError, match="render_mode"):
        RcmTrackingEnv(SCENARIO, TINY, render_mode="human")


def test_vector_of_environments() -> None:
    """N environments stepped together (gymnasium.vector, processes): batched observations."""
    make = [lambda: gym.make(envs.ENV_ID, scenario=str(SCENARIO), overrides=TINY)] * 2
    vec = gym.vector.AsyncVectorEnv(make)
    try:
        obs, _ = vec.reset(seed=[0, 1])
        assert obs.shape == (2, len(envs.OBSERVATION))
        for _ in range(3):
            obs, reward, terminated, _, _ = vec.step(np.zeros((2, 4)))
        assert obs.shape == (2, 14) and reward.shape == (2,) and not terminated.any()
        assert np.array_equal(obs[0], obs[1])  # same scenario, joint feedback: no noise
    finally:
        vec.close()


def test_vector_env_batches_and_autoresets() -> None:
    """RcmTrackingVector (and make_vec): batched spaces, next-step autoreset at the end."""
    from tensegrity_sim.envs.vector import RcmTrackingVector

    vec = gym.make_vec(envs.ENV_ID, num_envs=3, vectorization_mode="vector_entry_point",
                       scenario=str(SCENARIO), overrides=TINY, workers=2)  # fmt: skip
    try:
        assert isinstance(vec.unwrapped, RcmTrackingVector) and vec.unwrapped.workers == 2
        obs, _ = vec.reset(seed=0)
        assert obs.shape == (3, 14) and vec.action_space.shape == (3, 4)
        steps = vec.unwrapped._local.tasks[0].steps
        for _ in range(steps):
            obs, reward, terminated, truncated, info = vec.step(np.zeros((3, 4)))
        assert truncated.all() and not terminated.any() and (reward < 0).all()
        assert info["t"].shape == (3,)
        obs, reward, terminated, truncated, info = vec.step(np.zeros((3, 4)))  # autoreset
        assert (obs[:, 13] == 0.0).all() and (reward == 0).all() and (info["t"] == 0).all()
    finally:
        vec.close()


def test_example_loop_runs(tmp_path: Path) -> None:
    """docs/examples/rl_loop.py: random policy, Eq. 14 policy and the learner, on a short run."""
    import subprocess
    import sys

    root = SCENARIO.parents[1]
    env = dict(
        os.environ, PYTHONPATH=os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])
    )
    r = subprocess.run([sys.executable, str(root / "docs" / "examples" / "rl_loop.py"),
                        str(SCENARIO), "0.5"], env=env, capture_output=True, text=True,
                       timeout=300)  # fmt: skip
    assert r.returncode == 0, r.stderr
    for word in ("random", "Eq. 14", "learned"):
        assert word in r.stdout
