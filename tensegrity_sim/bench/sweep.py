"""``tensegrity-sim bench --throughput``: a sweep command against today's physics alone.

The issue-20 goal: ``sweep SCENARIO --grid controller.k=<M values> --set sim.duration=D --jobs
N`` (the whole command: interpreter start, checks, workers, runs, run folders, sweep.csv, the
figure) within 1.5 x "today's physics alone": N processes stepping the old plant (the named
setting ``legacy``, implicitfast at 0.5 ms) M / N runs of D s each, commands held, nothing
else. The two alternate (the order swapped every round), ``repeat`` rounds; wall and CPU times
of each, medians. CPU times: the sweep's is its process and workers' (``RUSAGE_CHILDREN``), the
physics' the stepping's own (``time.process_time`` in each process), so the ratio of CPU times
is the work done beside the physics whatever else runs on the machine.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import resource
import shutil
import statistics
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

from tensegrity_sim.config import physics
from tensegrity_sim.config.scenario import Scenario

__all__ = ["SweepRound", "ThroughputResult", "bench_throughput", "legacy_physics", "sweep_command"]


class SweepRound(NamedTuple):
    """One round: the sweep command and the physics alone, wall [s] and CPU [s] of each.

    Attributes:
        sweep_wall: The sweep command, start to exit.
        sweep_cpu: User + system time of the command and its workers.
        physics_wall: The slowest process's stepping.
        physics_cpu: The processes' stepping, summed.
        load: The 1-minute load average before and after the round.
    """

    sweep_wall: float
    sweep_cpu: float
    physics_wall: float
    physics_cpu: float
    load: tuple[float, float]


class ThroughputResult(NamedTuple):
    """The rounds of ``bench_throughput`` and their medians.

    Attributes:
        points: Sweep points M (one run each).
        jobs: Worker processes N, and processes of the physics alone.
        duration: Simulated time of a run [s].
        legacy_steps: Physics steps of the old plant per run (duration / 0.5 ms).
        rounds: Each round's times.
    """

    points: int
    jobs: int
    duration: float
    legacy_steps: int
    rounds: tuple[SweepRound, ...]

    def median(self, field: str) -> float:
        """The median of one ``SweepRound`` field over the rounds."""
        return statistics.median(getattr(r, field) for r in self.rounds)

    @property
    def ratio(self) -> float:
        """Median sweep wall / median physics wall; the goal is <= 1.5."""
        return self.median("sweep_wall") / self.median("physics_wall")

    @property
    def ratio_cpu(self) -> float:
        """The same with CPU times."""
        return self.median("sweep_cpu") / self.median("physics_cpu")


def sweep_command(scenario: str, options: Sequence[str], points: int, jobs: int,
                  duration: float, k_max: float, out: Path) -> list[str]:  # fmt: skip
    """The sweep command line: M values of ``controller.k`` evenly from 0 to ``k_max``, the
    runs ``duration`` [s] long; ``options`` (``--set``, ``--physics``) as the user gave them."""
    ks = ",".join(repr(k_max * i / max(points - 1, 1)) for i in range(points))
    return [sys.executable, "-m", "tensegrity_sim", "sweep", scenario, "--grid",
            f"controller.k={ks}", *options, "--set", f"sim.duration={duration!r}", "--jobs",
            str(jobs), "--quiet", "--out", str(out)]  # fmt: skip


def legacy_physics(scenario: Scenario, runs: int, steps: int) -> tuple[float, float]:
    """Step the scenario's robot under ``legacy`` physics ``runs`` times ``steps`` steps from
    rest at its q0, commands held (bare ``Plant.advance``); (wall [s], CPU [s]) of that."""
    from tensegrity_sim.plant.stack_tick import closed_loop
    from tensegrity_sim.runs.loop import initial_configuration

    legacy = scenario.with_overrides(physics.named("legacy"))
    loop, q0 = closed_loop(legacy), initial_configuration(legacy)
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(runs):
        loop.reset(q0)
        loop.plant.advance(steps)
    return time.perf_counter() - t0, time.process_time() - c0


def _physics_process(data: dict, source: str, runs: int, steps: int, start: object,
                     out: object) -> None:  # fmt: skip
    from tensegrity_sim.config.scenario import scenario_from_dict

    scenario = scenario_from_dict(data, source)
    start.wait()  # type: ignore[attr-defined]  # every process steps in the same seconds
    out.put(legacy_physics(scenario, runs, steps))  # type: ignore[attr-defined]


def _physics_alone(scenario: Scenario, jobs: int, runs: int, steps: int) -> tuple[float, float]:
    """``legacy_physics`` in ``jobs`` spawned processes at once: (slowest wall, summed CPU)."""
    ctx = mp.get_context("spawn")
    start, out = ctx.Barrier(jobs), ctx.Queue()
    args = (scenario.to_dict(), scenario.source, runs, steps, start, out)
    procs = [ctx.Process(target=_physics_process, args=args, daemon=True) for _ in range(jobs)]
    for p in procs:
        p.start()
    times = [out.get() for _ in procs]
    for p in procs:
        p.join()
    return max(w for w, _ in times), sum(c for _, c in times)


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _sweep(cmd: list[str], out: Path) -> tuple[float, float]:
    """Run the sweep command into a fresh ``out``: (wall [s], CPU [s])."""
    shutil.rmtree(out, ignore_errors=True)
    c0, t0 = _children_cpu(), time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, check=False)
    wall, cpu = time.perf_counter() - t0, _children_cpu() - c0
    shutil.rmtree(out, ignore_errors=True)  # (200 run folders: ~350 MB)
    if done.returncode != 0:
        raise RuntimeError(f"the sweep failed (exit {done.returncode}): {done.stderr[-2000:]}")
    return wall, cpu


def bench_throughput(scenario: Scenario, scenario_file: str, options: Sequence[str],
                     out_dir: str, *, points: int, jobs: int, duration: float,
                     repeat: int) -> ThroughputResult:  # fmt: skip
    """Alternate ``repeat`` rounds of the sweep command and of today's physics alone.

    Args:
        scenario: The scenario as the sweep will read it (its overrides applied): the
            baseline steps its robot under ``legacy``; its ``controller.k`` (else 1e6) is the
            sweep's largest k.
        scenario_file: Its file, for the sweep command.
        options: The sweep command's ``--set`` and ``--physics`` options (as given).
        out_dir: A scratch folder (each round's sweep writes there and is removed).
        points: Sweep points M.
        jobs: Workers N of the sweep and processes of the physics alone.
        duration: Simulated time of a run [s].
        repeat: Rounds.
    """
    scenario = scenario.with_overrides({"sim.duration": duration})
    steps = round(duration / physics.named("legacy")["sim.timestep"])
    runs = math.ceil(points / jobs)
    k_max = getattr(scenario.controller, "k", 0.0) or 1e6  # the paper's: 0 to 1e6
    out = Path(out_dir) / "sweep"
    cmd = sweep_command(scenario_file, options, points, jobs, duration, k_max, out)
    rounds = []
    for r in range(repeat):
        load0 = os.getloadavg()[0]
        timed = {}
        for part in ("physics", "sweep") if r % 2 == 0 else ("sweep", "physics"):
            timed[part] = (_physics_alone(scenario, jobs, runs, steps) if part == "physics"
                           else _sweep(cmd, out))  # fmt: skip
        rounds.append(SweepRound(*timed["sweep"], *timed["physics"],
                                 (load0, os.getloadavg()[0])))  # fmt: skip
    return ThroughputResult(points, jobs, duration, steps, tuple(rounds))
