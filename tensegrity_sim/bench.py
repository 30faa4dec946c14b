"""Benchmarks: the closed loop against bare physics for the same simulated time."""

from __future__ import annotations

import resource
import time
from typing import NamedTuple

import mujoco

from tensegrity_sim.loop import initial_configuration, simulate
from tensegrity_sim.mjcf import ModelOptions
from tensegrity_sim.plant import Plant
from tensegrity_sim.scenario import Scenario

__all__ = ["BenchResult", "bench_closed_loop"]


class BenchResult(NamedTuple):
    """Wall times [s] of one benchmark (best of the repeats).

    Attributes:
        sim_time: Simulated time of each run [s].
        physics_steps: Number of mj_step calls.
        bare_physics: ``mj_step(m, d, n)`` alone, commands held.
        closed_loop: The control loop (measure, control, command, step, log).
        closed_loop_total: Including set-up (IK for q0, model build) and derived columns.
        peak_rss_mb: Peak resident memory of the process [MB].
    """

    sim_time: float
    physics_steps: int
    bare_physics: float
    closed_loop: float
    closed_loop_total: float
    peak_rss_mb: float

    @property
    def ratio(self) -> float:
        """closed_loop / bare_physics."""
        return self.closed_loop / self.bare_physics


def bench_closed_loop(scenario: Scenario, repeat: int = 3) -> BenchResult:
    """Time the scenario's closed loop and bare mj_step over the same simulated time."""
    sim = scenario.sim
    n_ticks = int(scenario.duration * sim.control_rate + 1e-9) + 1
    steps = n_ticks * sim.substeps
    plant = Plant(scenario.params, ModelOptions(timestep=sim.timestep, gravity=sim.gravity))
    q0 = initial_configuration(scenario)
    bare, loop, total = [], [], []
    for _ in range(repeat):
        plant.reset(q0)
        t0 = time.perf_counter()
        mujoco.mj_step(plant.model, plant.data, steps)
        bare.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        log = simulate(scenario, progress=False)
        total.append(time.perf_counter() - t0)
        loop.append(log.wall_time)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return BenchResult(steps * sim.timestep, steps, min(bare), min(loop), min(total), rss)
