"""``tensegrity-sim bench``: closed loop against bare physics; sweep throughput."""

from __future__ import annotations

import argparse

from tensegrity_sim.cli.common import (
    add_jobs,
    add_scenario,
    add_set,
    default_scenario,
    int_option,
    load_scenario_arg,
)

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``bench`` sub-command (func = ``run``)."""
    p = subparsers.add_parser("bench", help="closed loop vs bare physics wall time")
    add_scenario(
        p,
        "scenario TOML (default scenarios/paper_fig3.toml)",
        nargs="?",
        default=default_scenario(),
    )
    add_set(p)
    p.add_argument("--repeat", type=int_option(1, 1000), default=3,
                   help="repeats, best kept, 1 to 1000 (default 3)")  # fmt: skip
    p.add_argument(
        "--throughput",
        action="store_true",
        help="instead: a sweep of --points points on --jobs workers vs one run",
    )
    p.add_argument("--points", type=int_option(1, 10_000),
                   help="sweep points M, 1 to 10000 (default 2 x jobs)")  # fmt: skip
    add_jobs(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Time the scenario and print the ratios against their targets; returns 0."""
    import os
    import tempfile

    from tensegrity_sim.bench import bench_closed_loop, bench_throughput

    scenario = load_scenario_arg(args)
    if args.throughput:
        jobs = args.jobs or os.cpu_count() or 1
        points = args.points or 2 * jobs
        with tempfile.TemporaryDirectory(prefix="tensegrity-bench-") as tmp:
            t = bench_throughput(scenario, tmp, points, jobs)
        print(f"throughput {scenario.name}: sweep of {t.points} points on {t.jobs} workers")
        print(f"  one point alone     {t.single_run:8.2f} s (fresh process: start-up, "
              "imports, simulate, write)")  # fmt: skip
        print(f"  one point, warm     {t.single_run_warm:8.2f} s (in this process: no start-up)")
        print(f"  sweep               {t.sweep:8.2f} s (ideal (M/N) x single = "
              f"{t.points / t.jobs * t.single_run:.2f} s)")  # fmt: skip
        print(f"  ratio = {t.ratio:.3f}  (target <= 1.2); against the warm run {t.ratio_warm:.3f}")
        return 0
    r = bench_closed_loop(scenario, repeat=args.repeat)
    sim = scenario.sim
    print(
        f"bench {scenario.name}: {r.sim_time:.2f} s simulated, {r.physics_steps} physics "
        f"steps of {sim.timestep * 1e3:g} ms, control at {sim.control_rate:g} Hz "
        f"(best of {args.repeat})"
    )
    print(
        f"  bare mj_step        {r.bare_physics:8.3f} s  "
        f"({1e6 * r.bare_physics / r.physics_steps:.2f} us/step, "
        f"x{r.sim_time / r.bare_physics:.1f} real time)"
    )
    print(
        f"  closed loop         {r.closed_loop:8.3f} s  (x{r.sim_time / r.closed_loop:.1f} "
        "real time)"
    )
    print(
        f"  closed loop + setup {r.closed_loop_total:8.3f} s  (IK for q0, model, derived columns)"
    )
    print(f"  ratio closed loop / bare physics = {r.ratio:.3f}  (target <= 1.2)")
    print(f"  peak memory {r.peak_rss_mb:.0f} MB")
    return 0
