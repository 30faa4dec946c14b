"""``tensegrity-sim bench --tick``: where a control tick's time goes (docs/benchmarks.md).

Each part of ``tick.ClosedLoop``'s tick is timed alone on a live loop of the scenario (best of
5 x ``number`` calls): reading the sensors (``Plant._reading``, after ``mj_step1``), the law
(``velocity_list``), the reference, the joint feedback (``forward_terms``), the checks
(``Plant.failure``), the log (``Plant.record`` + ``TickBuffer.append``); then whole ticks
against bare physics over the same steps, at rest and under the commands the ticks gave
(replayed: the physics of the run's motion, the same MuJoCo calls per tick), process CPU
time, alternating ``rounds`` times, medians: what the tick adds to its physics steps.
"""

from __future__ import annotations

import math
import statistics
import time
import timeit
from typing import NamedTuple

import mujoco

from controllers.model.kinematics import forward_terms
from tensegrity_sim.config.scenario import Scenario
from tensegrity_sim.plant.runlog import group
from tensegrity_sim.plant.tick import ClosedLoop
from tensegrity_sim.runs.loop import build_controller, initial_configuration

__all__ = ["TickProfile", "profile_tick"]


class TickProfile(NamedTuple):
    """A tick's parts and totals [us].

    Attributes:
        parts: Name -> CPU time of one call [us], each timed alone.
        tick: A whole tick (observe, law, step) [us], CPU time.
        physics: Bare physics of the tick's steps [us], CPU time, commands held (at rest).
        substeps: Physics steps per tick.
        replayed: Bare physics of the tick's steps under the ticks' own commands [us].
        in_situ: Name -> what each part adds to the replayed physics when called between its
            steps, once a tick [us] (cold caches: more than alone).
    """

    parts: dict[str, float]
    tick: float
    physics: float
    substeps: int
    replayed: float
    in_situ: dict[str, float]

    @property
    def overhead(self) -> float:
        """What the tick adds to its physics [us]."""
        return self.tick - self.physics


def _each(stmt, number: int) -> float:
    return 1e6 * min(timeit.repeat(stmt, number=number, repeat=5, timer=time.process_time)) / number


def _replay(plant, commands: list, substeps: int, part=None) -> float:
    """CPU time [s] of bare physics under ``commands`` ((cmd, qdot) per tick), with the same
    MuJoCo calls per tick as ``ClosedLoop`` and ``part()`` called where the tick's Python runs
    (the logged qdot is the one given: under ``drive.velocity_limit`` a ramp's rate may differ
    where the loop clamped it, its cost does not)."""
    m, d = plant.model, plant.data
    step1, step2, step, rest = mujoco.mj_step1, mujoco.mj_step2, mujoco.mj_step, substeps - 1
    ramp, command = plant.options.drive == "ramp", plant.command
    rk4 = m.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    part = part or (lambda: None)
    t0 = time.process_time()
    for cmd, qdot in commands:
        if rk4:  # (mj_step2 would integrate with Euler)
            part()
            command(cmd, qdot if ramp else None)
            step(m, d, substeps)
            continue
        step1(m, d)
        part()
        command(cmd, qdot if ramp else None)
        step2(m, d)
        if rest:
            step(m, d, rest)
    return time.process_time() - t0


def profile_tick(scenario: Scenario, number: int = 20_000, ticks: int = 3000,
                 rounds: int = 5) -> TickProfile:  # fmt: skip
    """Profile the scenario's tick (module docstring)."""
    loop = ClosedLoop(scenario, log=True)
    q0 = initial_configuration(scenario)
    law = build_controller(scenario)
    plant, log = loop.plant, loop.log
    loop.reset(q0)
    obs = loop.observe()
    r, ref = obs.reading, obs.target
    rec = loop.step(law.velocity_list(r.q, obs.feedback, ref.x, ref.xdot))
    m, d = plant.model, plant.data
    L, lp = scenario.params.L, scenario.params.lp

    def logging() -> None:
        plant.record(log.geometry_view, 0)
        log.rows = 0
        log.append(rec)

    calls = {
        "sensors (Plant._reading)": plant._reading,
        "joint feedback (forward_terms)": lambda: forward_terms(*r.q, L, lp, math),
        "reference (RcmPath.reference)": lambda: scenario.path.reference(1.0),
        "law (velocity_list)": lambda: law.velocity_list(r.q, obs.feedback, ref.x, ref.xdot),
        "checks (Plant.failure)": plant.failure,
        "log (record + append)": logging,
    }  # fmt: skip
    parts = {"mj_step1 (physics: positions and velocities at t)":
             _each(lambda: mujoco.mj_step1(m, d), number // 4)}  # fmt: skip
    parts |= {name: _each(fn, number) for name, fn in calls.items()}
    tick, bare, replayed = [], [], []
    situ: dict[str, list[float]] = {name: [] for name in calls}
    for _ in range(rounds):
        loop.reset(q0)
        t0 = time.process_time()
        for _ in range(ticks):
            o = loop.observe()
            rr, rf = o.reading, o.ref
            law.set_time(rr.t)
            loop.step(law.velocity_list(rr.q, o.feedback, rf.x, rf.xdot))
        tick.append(time.process_time() - t0)
        D = log.data()  # the ticks' commands, as logged
        commands = list(zip(group(D, "cmd").tolist(), group(D, "qdot").tolist(), strict=True))
        loop.reset(q0)
        t0 = time.process_time()
        plant.advance(ticks * loop.substeps)
        bare.append(time.process_time() - t0)
        loop.reset(q0)
        replayed.append(_replay(plant, commands, loop.substeps))
        for name, fn in calls.items():  # each part between the physics steps, as in a tick
            loop.reset(q0)
            situ[name].append(_replay(plant, commands, loop.substeps, fn) - replayed[-1])
    med = statistics.median
    return TickProfile(parts, 1e6 * med(tick) / ticks, 1e6 * med(bare) / ticks, loop.substeps,
                       1e6 * med(replayed) / ticks,
                       {name: 1e6 * med(v) / ticks for name, v in situ.items()})  # fmt: skip
