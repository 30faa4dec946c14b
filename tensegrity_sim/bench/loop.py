"""Benchmarks: the closed loop against bare physics for the same simulated time (a sweep's
throughput: ``bench.sweep``)."""

from __future__ import annotations

import dataclasses
import resource
import statistics
import time
from typing import NamedTuple

from controllers.model.params import Params
from controllers.model.stack import Component, Platform, Stack, Stage
from tensegrity_sim.config import physics
from tensegrity_sim.config.scenario import Scenario
from tensegrity_sim.plant.stack_tick import closed_loop
from tensegrity_sim.runs.loop import initial_configuration, simulate

__all__ = [
    "FAMILY_SCALES",
    "BenchResult",
    "LawBench",
    "bench_closed_loop",
    "bench_law",
    "bench_stacks",
    "stack_family",
]

FAMILY_SCALES = {2: 1.0, 3: 0.6914, 4: 0.6056, 5: 0.4821, 6: 0.4602}
"""The length scale of ``stack_family(n)``'s crosses: O_m at the centre of each stack's stroke
box is then at the paper's 382.5 mm (as the design study's stacks), so the paper's path lies
inside (h_a-optimal starts 3.6 to 8 mm from every bound at A)."""
_FAMILY_LP = {2: 0.02, 3: 0.02, 4: 0.01, 5: 0.01, 6: 0.005}  # [m]: thinner components up high


class BenchResult(NamedTuple):
    """Wall times [s] of one benchmark (medians of the alternating repeats).

    Attributes:
        sim_time: Simulated time of each run [s].
        physics_steps: Number of physics steps (mj_step equivalents).
        bare_physics: ``Plant.advance(n)`` alone (mj_step1, mj_step2, mj_step(n - 1)),
            commands held.
        closed_loop: The control loop (measure, control, command, step, log).
        closed_loop_total: Including set-up (IK for q0, model build) and derived columns.
        peak_rss_mb: Peak resident memory of the process [MB].
        bare_legacy: Bare physics of the plant before the integration study (the named
            setting ``legacy``: implicitfast at 0.5 ms) over the same simulated time.
        legacy_steps: Its physics steps.
    """

    sim_time: float
    physics_steps: int
    bare_physics: float
    closed_loop: float
    closed_loop_total: float
    peak_rss_mb: float
    bare_legacy: float
    legacy_steps: int

    @property
    def ratio(self) -> float:
        """closed_loop / bare_physics."""
        return self.closed_loop / self.bare_physics

    @property
    def ratio_to_legacy(self) -> float:
        """closed_loop / bare_legacy: the run against the old plant's bare physics."""
        return self.closed_loop / self.bare_legacy


def bench_closed_loop(scenario: Scenario, repeat: int = 3) -> BenchResult:
    """Time the scenario's closed loop and bare physics over the same simulated time.

    Bare physics is ``Plant.advance`` over all the run's physics steps at once (the same
    integration as the loop's ticks, commands held), under the scenario's physics and under
    the ``legacy`` setting; the closed loop is ``loop.simulate``. The three alternate,
    ``repeat`` times; medians.
    """
    loop = closed_loop(scenario)
    # the robot kept as given: bench_stacks hands a two-stage Stack that a re-parse makes Params
    legacy_scenario = scenario.with_overrides(physics.named("legacy"))
    legacy = closed_loop(dataclasses.replace(legacy_scenario, params=scenario.params))
    steps = loop.ticks * loop.substeps
    sim_time = steps * loop.plant.timestep
    legacy_steps = round(sim_time / legacy.plant.timestep)
    q0 = initial_configuration(scenario)
    bare, old, closed, total = [], [], [], []
    for _ in range(repeat):
        for lp, n, out in ((legacy, legacy_steps, old), (loop, steps, bare)):
            lp.reset(q0)
            t0 = time.perf_counter()
            lp.plant.advance(n)
            out.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        log = simulate(scenario, progress=False)
        total.append(time.perf_counter() - t0)
        closed.append(log.wall_time)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    med = statistics.median
    return BenchResult(sim_time, steps, med(bare), med(closed), med(total), rss, med(old),
                       legacy_steps)  # fmt: skip


def _scaled(stage: Stage, f: float) -> Stage:
    """A stage with every length scaled by f (its stiffness, damping and mass kept)."""
    L = None if stage.L is None else stage.L * f
    return dataclasses.replace(stage, l0=stage.l0 * f, delta=stage.delta * f,
                               rho_min=stage.rho_min * f, rho_max=stage.rho_max * f,
                               rail_half_width=stage.rail_half_width * f, L=L)  # fmt: skip


def stack_family(n: int) -> Stack:
    """The benchmark's stack of n crosses (2 to 6): Table 1's bar cross under n - 1 of its
    cable crosses, every length x ``FAMILY_SCALES[n]`` (n = 2: Table 1's values, run as a
    general stack), the components' lp 20, 20, 10, 10, 5 mm."""
    bars, cables = Stack.from_params(Params()).stages
    s = FAMILY_SCALES[n]
    stages = (_scaled(bars, s), *[_scaled(cables, s) for _ in range(n - 1)])
    return Stack(stages, (Component(0.25, _FAMILY_LP[n]),) * (n - 1), Platform(0.25))


def bench_stacks(scenario: Scenario, repeat: int = 3) -> dict[str, BenchResult]:
    """``bench_closed_loop`` of the scenario with the paper's robot (its closed form) and with
    ``stack_family(n)`` for n = 2..6 on the general path, by label (n = 2 is the paper's
    robot's values: a scenario would read it as ``Params``; here it is kept a ``Stack``)."""
    out = {"paper, closed form": bench_closed_loop(scenario, repeat)}
    for n in FAMILY_SCALES:
        s = scenario.with_overrides({"robot": stack_family(n).to_dict()})
        s = dataclasses.replace(s, params=stack_family(n))  # n = 2: the general path too
        out[f"N = {n}, general"] = bench_closed_loop(s, repeat)
    return out


class LawBench(NamedTuple):
    """The closed loop of another law against the scenario's own, alternating in one process.

    Attributes:
        base_law: The scenario's law.
        law: The other law (the scenario with ``controller.law`` set to it).
        base: Wall times of the scenario's closed loop [s], one per round.
        other: Wall times of the other law's closed loop [s], one per round.
        report: The other law's ``controller_report`` of its last run.
    """

    base_law: str
    law: str
    base: list[float]
    other: list[float]
    report: dict | None

    @property
    def ratio(self) -> float:
        """median(other) / median(base)."""
        import statistics

        return statistics.median(self.other) / statistics.median(self.base)


def bench_law(scenario: Scenario, law: str, repeat: int = 5) -> LawBench:
    """Alternate ``repeat`` closed-loop runs of the scenario and of the scenario with
    ``controller.law = law`` (the same simulated time), in this process."""
    other = scenario.with_overrides({"controller.law": law})
    base_t, other_t, report = [], [], None
    for _ in range(repeat):
        base_t.append(simulate(scenario, progress=False).wall_time)
        log = simulate(other, progress=False)
        other_t.append(log.wall_time)
        report = log.controller_report
    return LawBench(scenario.controller.law, law, base_t, other_t, report)
