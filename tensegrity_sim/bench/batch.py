"""``tensegrity-sim bench --batch N``: MuJoCo's batched stepping (``mujoco.batch``) against a
loop over N plants, before adopting it (docs/benchmarks.md, "Batched physics").

Four ways to step N simulations of a scenario's plant for the same ticks, each tick
``substeps`` physics steps under a command per simulation (seeded small offsets about the
preloaded rest, so that every simulation differs):

* ``loop``: N ``MjData`` of one model, ``mj_step(m, d, substeps)`` each, in this thread;
* ``batch``: one ``mujoco.batch.Batch`` of N simulations on a thread per core, one ``step``
  per tick for all (the GIL released), commands written as one array;
* ``batch_law``: the same with the scenario's law computing every simulation's command from
  its readings in Python, one simulation after another (the laws are not vectorised across
  simulations: this is what adopting the batch in the loop would give today);
* ``loop_law``: the loop with the same law (what one worker of a sweep does today, without
  the log).

A sweep already keeps every core busy with one such loop per worker process, so the batch helps
a sweep only where its wall time with the law is below the pool's, ``loop_law`` / ``threads``
(``BatchBench.pool_gain`` > 1).
The four are timed in turn, ``repeat`` rounds, medians (a shared machine's load drifts); the
batch's states are checked bit-equal to the loop's in every round.
"""

from __future__ import annotations

import math
import os
import time
from typing import NamedTuple

import mujoco
import numpy as np

from controllers.model.kinematics import forward_terms
from tensegrity_sim.config.scenario import Scenario
from tensegrity_sim.plant.tick import ClosedLoop
from tensegrity_sim.runs.loop import build_controller, initial_configuration

__all__ = ["BatchBench", "bench_batch"]

SPEC = mujoco.mjtState.mjSTATE_INTEGRATION


class BatchBench(NamedTuple):
    """Wall times [s] of N simulations stepped ``ticks`` control ticks (medians of the rounds).

    Attributes:
        sims: Simulations N.
        ticks: Control ticks each.
        substeps: Physics steps per tick.
        threads: The batch's threads.
        loop: N MjData stepped one after another.
        batch: ``mujoco.batch.Batch.step`` for all, commands as one array.
        batch_law: The batch with the scenario's law per simulation in Python.
        loop_law: The loop with the law.
        identical: The batch's final states equal the loop's bit for bit, with and without
            the law, in every round.
    """

    sims: int
    ticks: int
    substeps: int
    threads: int
    loop: float
    batch: float
    batch_law: float
    loop_law: float
    identical: bool

    def steps_per_s(self, wall: float) -> float:
        """Physics steps per second summed over the simulations."""
        return self.sims * self.ticks * self.substeps / wall

    @property
    def pool_gain(self) -> float:
        """The batch with the law against a pool of ``threads`` processes (no more than there
        are simulations) each running the loop with the law on its own core (a sweep's workers,
        at best: no start-up, free cores): > 1 where the batch would speed a sweep up."""
        return self.loop_law / (min(self.threads, self.sims) * self.batch_law)


def bench_batch(scenario: Scenario, sims: int, ticks: int = 500, threads: int | None = None,
                repeat: int = 1) -> BatchBench:  # fmt: skip
    """Time the four ways (module docstring) on the scenario's plant at its q0, ``repeat``
    rounds in turn, medians."""
    cl = ClosedLoop(scenario)
    cl.reset(initial_configuration(scenario))
    m, n = cl.plant.model, cl.substeps
    state = cl.plant.get_state()
    rng = np.random.default_rng(scenario.seed)
    u = np.asarray(cl.plant.commanded()) + rng.uniform(-1e-4, 1e-4, (sims, m.nu))
    threads = threads or os.cpu_count() or 1
    walls: list[list[float]] = [[], [], [], []]
    identical = True
    for _ in range(repeat):
        t_loop, final = _loop(m, state, u, ticks, n)
        t_batch, s_batch = _batched(m, state, u, ticks, n, threads)
        t_law, s_law = _with_law(scenario, cl, state, sims, ticks, threads)
        t_loop_law, s_loop = _with_law(scenario, cl, state, sims, ticks, 0)
        identical &= bool(np.array_equal(s_batch, final) and np.array_equal(s_law, s_loop))
        for w, t in zip(walls, (t_loop, t_batch, t_law, t_loop_law), strict=True):
            w.append(t)
    med = [float(np.median(w)) for w in walls]
    return BatchBench(sims, ticks, n, threads, *med, identical)


def _loop(m: mujoco.MjModel, state: np.ndarray, u: np.ndarray, ticks: int,
          n: int) -> tuple[float, np.ndarray]:  # fmt: skip
    """N MjData from ``state`` under the commands ``u`` (one row each), stepped one after
    another: (wall time [s], the final states)."""
    datas = _datas(m, state, len(u))
    t0 = time.perf_counter()
    for _ in range(ticks):
        for i, d in enumerate(datas):
            d.ctrl[:] = u[i]
            mujoco.mj_step(m, d, n)
    return time.perf_counter() - t0, np.array([_state(m, d) for d in datas])


def _batched(m: mujoco.MjModel, state: np.ndarray, u: np.ndarray, ticks: int, n: int,
             threads: int) -> tuple[float, np.ndarray]:  # fmt: skip
    """The same by one ``mujoco.batch.Batch`` on ``threads`` threads."""
    batch, ctrl = _batch(m, state, len(u), threads)
    t0 = time.perf_counter()
    for _ in range(ticks):
        ctrl[:] = u
        batch.step(nstep=n)
    wall = time.perf_counter() - t0
    return wall, np.array([_state(m, batch.get_data(i)) for i in range(len(u))])


def _datas(m: mujoco.MjModel, state: np.ndarray, count: int) -> list[mujoco.MjData]:
    """``count`` MjData of m, each set to ``state``."""
    datas = [mujoco.MjData(m) for _ in range(count)]
    for d in datas:
        mujoco.mj_setState(m, d, state, SPEC)
    return datas


def _state(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    out = np.empty(mujoco.mj_stateSize(m, SPEC))
    mujoco.mj_getState(m, d, out, SPEC)
    return out


def _batch(m: mujoco.MjModel, state: np.ndarray, sims: int, threads: int):
    """A batch of ``sims`` copies of ``state`` and its bound ctrl."""
    import mujoco.batch

    batch = mujoco.batch.Batch(m, nsim=sims, nthread=threads)
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, state, SPEC)
    for name in ("qpos", "qvel", "ctrl", "qacc_warmstart"):
        batch.bind(name)[:] = getattr(d, name)
    batch.bind("time")[:] = d.time
    return batch, batch.bind("ctrl")


def _with_law(scenario: Scenario, cl: ClosedLoop, state: np.ndarray, sims: int, ticks: int,
              threads: int) -> tuple[float, np.ndarray]:  # fmt: skip
    """The scenario's law commanding every simulation, one after another, the physics by a
    batch on ``threads`` threads (0: a loop over MjData, mj_step1 reading as the tick does).

    Returns:
        (wall time [s], the final states, shape (sims, nstate)).
    """
    m, n, dt = cl.plant.model, cl.substeps, cl.dt
    if threads:
        batch, ctrl = _batch(m, state, sims, threads)
        qpos, ten = batch.bind("qpos"), batch.bind("ten_length")  # (derived: before a call)
        batch.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)
    else:
        datas = _datas(m, state, sims)
        for d in datas:
            mujoco.mj_step1(m, d)
    (b1, b2), (c1, c2) = cl.plant.ids.bar_qpos, cl.plant.ids.cable_tendon
    laws = [build_controller(scenario) for _ in range(sims)]
    path = scenario.path
    reference = path.target if path.blend else path.reference  # what the laws track
    L, lp = scenario.params.L, scenario.params.lp
    t0 = time.perf_counter()
    for k in range(ticks):
        ref = reference(k * dt)
        for i, law in enumerate(laws):
            if threads:
                q = (qpos[i, b1], qpos[i, b2], ten[i, c1], ten[i, c2])
            else:
                d = datas[i]
                q = (d.qpos[b1], d.qpos[b2], d.ten_length[c1], d.ten_length[c2])
            v = law.velocity_list(q, forward_terms(*q, L, lp, math), ref.x, ref.xdot)
            if threads:
                ctrl[i] += np.asarray(v) * dt
            else:
                d.ctrl[:] += np.asarray(v) * dt
                mujoco.mj_step2(m, d)
                mujoco.mj_step(m, d, n - 1)
                mujoco.mj_step1(m, d)
        if threads:
            batch.step(nstep=n, stage=mujoco.mjtStage.mjSTAGE_VEL)
    wall = time.perf_counter() - t0
    data = [batch.get_data(i) for i in range(sims)] if threads else datas
    return wall, np.array([_state(m, d) for d in data])
