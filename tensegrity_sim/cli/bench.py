"""``tensegrity-sim bench``: closed loop against bare physics; sweep throughput."""

from __future__ import annotations

import argparse

from tensegrity_sim.cli import common

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``bench`` sub-command (func = ``run``)."""
    p = subparsers.add_parser("bench", help="closed loop vs bare physics wall time")
    common.add_scenario(
        p,
        "scenario TOML (default scenarios/paper_fig3.toml)",
        nargs="?",
        default=common.default_scenario(),
    )
    common.add_set(p)
    p.add_argument("--repeat", type=common.int_option(1, 1000), default=3,
                   help="rounds, 1 to 1000 (default 3): medians of alternating rounds; "
                   "--env keeps the best")  # fmt: skip
    p.add_argument(
        "--throughput",
        action="store_true",
        help="instead: the sweep command (--points runs of --duration s on --jobs workers) "
        "against today's physics alone (--jobs processes stepping the legacy plant as many "
        "simulated seconds), alternating --repeat rounds, wall and CPU",
    )
    p.add_argument("--points", type=common.int_option(1, 10_000),
                   help="sweep points M, 1 to 10000 (default 200)")  # fmt: skip
    p.add_argument("--duration", type=common.float_option(0.01, 3600.0), default=10.0,
                   help="--throughput: simulated time of each run [s] (default 10)")  # fmt: skip
    flag = {"action": "store_true"}
    options = (
        ("--stacks", flag, "instead: the closed loop and bare physics of the scenario with "
         "stacks of N = 2..6 crosses (bench.loop.stack_family) and with the paper's robot"),
        ("--env", flag, "instead: a step of the learning environments (Eq. 14 as the policy) "
         "against a closed-loop tick of run"),
        ("--vector", {"type": common.int_option(2, 256), "metavar": "N"},
         "instead: steps per second of N (and 2) environments stepped together in one worker "
         "process per core, against one environment"),
        ("--tick", flag, "instead: where a control tick's time goes (sensors, law, reference, "
         "checks, log) and what the tick adds to its physics steps"),
        ("--batch", {"type": common.int_option(1, 4096), "metavar": "N"},
         "instead: N simulations of the scenario's plant stepped by mujoco.batch (one thread "
         "per core) against a loop over them, with and without the law, and with the law "
         "against one looping process per batch thread (medians of --repeat rounds)"),
        ("--render", {"metavar": "COMPARE_DIR"},
         "instead: a compare folder's default video with one process and with one per core, "
         "against bare mujoco.Renderer frames of the same size"),
        ("--law", {"metavar": "NAME"}, "instead: this law's closed loop (controller.law = NAME) "
         "against the scenario's own law, alternating --repeat runs of each, medians (e.g. "
         "tension_qp)"),
        ("--goals", flag, "also the accuracy goals of the scenario's physics: slow modes at q "
         "against the legacy plant's, the Fig. 3 means against the converged reference "
         "(minutes)"),
    )  # fmt: skip
    for name, kw, text in options:
        p.add_argument(name, help=text, **kw)
    common.add_jobs(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Time the scenario and print the ratios against their targets; returns 0."""
    from tensegrity_sim.bench.loop import bench_closed_loop

    if args.render:
        return _render(args.render)
    if args.vector:
        return _vector(args)
    scenario = common.load_scenario_arg(args)
    if args.law:
        return _law(scenario, args.law, args.repeat)
    if args.batch:
        return _batch(scenario, args.batch, args.jobs, args.repeat)
    if args.tick:
        return _tick(scenario)
    if args.env:
        return _env(scenario, args.repeat)
    if args.stacks:
        return _stacks(scenario, args.repeat)
    if args.throughput:
        return _throughput(args, scenario)
    r = bench_closed_loop(scenario, repeat=args.repeat)
    _print_loop(scenario, r, args.repeat)
    if args.goals:
        _goals(scenario)
    return 0


def _throughput(args: argparse.Namespace, scenario) -> int:
    import os
    import tempfile

    import mujoco

    from tensegrity_sim.bench.sweep import bench_throughput

    jobs = args.jobs or os.cpu_count() or 1
    options = [a for s in args.set or () for a in ("--set", s)]
    options += ["--physics", args.physics] if args.physics else []
    with tempfile.TemporaryDirectory(prefix="tensegrity-bench-") as tmp:
        t = bench_throughput(scenario, str(common.scenario_path(args.scenario)), options, tmp,
                             points=args.points or 200, jobs=jobs, duration=args.duration,
                             repeat=args.repeat)  # fmt: skip
    print(f"throughput: sweep of {t.points} runs of {t.duration:g} s on {t.jobs} workers "
          f"against today's physics alone ({t.jobs} processes, {t.points} x {t.legacy_steps} "
          f"steps of the legacy plant); {len(t.rounds)} alternating rounds, MuJoCo "
          f"{mujoco.__version__}")  # fmt: skip
    print("  round  sweep wall  sweep CPU  physics wall  physics CPU  ratio wall  ratio CPU  load")
    for i, r in enumerate(t.rounds, 1):
        print(f"  {i:5d} {r.sweep_wall:10.2f} s {r.sweep_cpu:8.2f} s {r.physics_wall:11.2f} s "
              f"{r.physics_cpu:10.2f} s {r.sweep_wall / r.physics_wall:10.3f} "
              f"{r.sweep_cpu / r.physics_cpu:10.3f}  {r.load[0]:.1f}-{r.load[1]:.1f}")  # fmt: skip
    print(
        f"  medians: sweep {t.median('sweep_wall'):.2f} s (CPU {t.median('sweep_cpu'):.2f} s), "
        f"physics {t.median('physics_wall'):.2f} s (CPU {t.median('physics_cpu'):.2f} s)"
    )
    print(
        f"  ratio sweep / physics alone = {t.ratio:.3f} wall, {t.ratio_cpu:.3f} CPU  (goal <= 1.5)"
    )
    return 0


def _print_loop(scenario, r, repeat: int) -> None:
    import mujoco

    sim, ph = scenario.sim, scenario.physics
    print(
        f"bench {scenario.name}: {r.sim_time:.2f} s simulated, {r.physics_steps} physics "
        f"steps of {sim.timestep * 1e3:g} ms ({ph.integrator}), control at "
        f"{sim.control_rate:g} Hz (medians of {repeat}, alternating; MuJoCo "
        f"{mujoco.__version__})"
    )
    for label, t, n in (("bare mj_step", r.bare_physics, r.physics_steps),
                        ("bare mj_step, legacy", r.bare_legacy, r.legacy_steps)):  # fmt: skip
        print(f"  {label:22s}{t:8.3f} s  ({1e6 * t / n:.2f} us/step, "
              f"x{r.sim_time / t:.1f} real time)")  # fmt: skip
    print(f"  {'closed loop':22s}{r.closed_loop:8.3f} s  (x{r.sim_time / r.closed_loop:.1f} "
          "real time)")  # fmt: skip
    print(f"  {'closed loop + setup':22s}{r.closed_loop_total:8.3f} s  (IK for q0, model, "
          "derived columns)")  # fmt: skip
    print(f"  ratio closed loop / bare physics = {r.ratio:.3f}  (target <= 1.2)")
    print(f"  ratio closed loop / legacy bare physics (implicitfast 0.5 ms) = "
          f"{r.ratio_to_legacy:.3f}  (goal <= 0.7)")  # fmt: skip
    print(f"  peak memory {r.peak_rss_mb:.0f} MB")


def _goals(scenario) -> None:
    """The accuracy goals of the scenario's physics (docs/integration.md): slow modes at
    q = (300, 260, 100, 70) mm against legacy's, Fig. 3 means against the reference."""
    from tensegrity_sim.analyses import physics_cases, physics_runs
    from tensegrity_sim.analyses.physics_grid import PhysicsPoint, named_point

    ph = scenario.physics
    extra = tuple((k, v) for k, v in ph.values().items()
                  if k != "integrator" and v != type(ph).default(k))  # fmt: skip
    point = PhysicsPoint(ph.integrator, scenario.sim.timestep, extra, "scenario")
    modes = physics_cases.modes_case([point, named_point("legacy")], samples=0)
    print(f"  slow modes at q = (300, 260, 100, 70) mm: {100 * modes[0]['error_at_q']:.3f} % "
          f"(legacy {100 * modes[1]['error_at_q']:.3f} %; goal: no worse)")  # fmt: skip
    rows = physics_runs.run_case("fig3", [point])
    for r in rows:
        if r["name"] != "scenario":
            continue
        rel = r.get("relative") or {}
        worst = max(abs(rel[k]) for k in ("mean_radius_error_mm", "mean_angle_error_deg"))
        print(f"  Fig. 3 {r['variant']}: mean radius {r['mean_radius_error_mm']:.4f} mm, mean "
              f"angle {r['mean_angle_error_deg']:.4f} deg: {100 * worst:.3f} % from the "
              "reference (RK4 0.0625 ms; goal <= 1 %)")  # fmt: skip


def _tick(scenario) -> int:
    import mujoco

    from tensegrity_sim.bench.tick import profile_tick

    t = profile_tick(scenario)
    print(f"tick {scenario.name}: {t.substeps} physics steps of "
          f"{scenario.sim.timestep * 1e3:g} ms ({scenario.physics.integrator}) per tick; CPU "
          f"time per call, each part alone and between the physics steps of replayed ticks "
          f"(MuJoCo {mujoco.__version__})")  # fmt: skip
    for name, us in t.parts.items():
        situ = f"  {t.in_situ[name]:7.2f} us in situ" if name in t.in_situ else ""
        print(f"  {name:52s} {us:7.2f} us{situ}")
    print(f"  whole tick {t.tick:.1f} us = bare physics {t.physics:.1f} us + {t.overhead:.1f} us "
          "(the parts above but mj_step1, the tick's own code, and the physics slowed by "
          "the Python between its steps)")  # fmt: skip
    print(f"  bare physics under the ticks' commands (replayed) {t.replayed:.1f} us: the run's "
          f"motion costs {t.replayed - t.physics:.1f} us of physics, the tick's Python "
          f"{t.tick - t.replayed:.1f} us")  # fmt: skip
    return 0


def _batch(scenario, sims: int, threads: int | None, repeat: int) -> int:
    import importlib.util

    import mujoco

    from tensegrity_sim.bench.batch import bench_batch

    if importlib.util.find_spec("mujoco.batch") is None:
        raise common.UsageError(f"bench --batch: needs mujoco.batch (MuJoCo >= 3.17); "
                                f"MuJoCo {mujoco.__version__} is installed")  # fmt: skip

    b = bench_batch(scenario, sims, threads=threads, repeat=repeat)
    print(f"batch {scenario.name}: {sims} simulations x {b.ticks} ticks of {b.substeps} "
          f"physics steps; physics steps per second (summed; medians of {repeat} alternating "
          f"rounds), mujoco.batch on {b.threads} threads, MuJoCo {mujoco.__version__}")  # fmt: skip
    for label, wall in (("loop over MjData", b.loop), ("mujoco.batch", b.batch),
                        ("loop, with the law", b.loop_law),
                        ("mujoco.batch, with the law", b.batch_law)):  # fmt: skip
        print(f"  {label:28s} {b.steps_per_s(wall):10.0f}  ({wall:.3f} s)")
    print(
        f"  batch / loop x{b.loop / b.batch:.2f}; with the law x{b.loop_law / b.batch_law:.2f};"
        f" states bit-identical: {'yes' if b.identical else 'NO'}"
    )
    print(f"  with the law, against {min(b.threads, sims)} processes each looping on its own "
          f"core (a sweep's workers, at best): x{b.pool_gain:.2f}")  # fmt: skip
    return 0


def _stacks(scenario, repeat: int) -> int:
    import mujoco

    from tensegrity_sim.bench.loop import bench_stacks

    rows = bench_stacks(scenario, repeat)
    first = next(iter(rows.values()))
    print(f"bench --stacks {scenario.name}: {first.sim_time:.2f} s simulated at "
          f"{scenario.sim.control_rate:g} Hz, {first.physics_steps} physics steps (medians of "
          f"{repeat}, MuJoCo {mujoco.__version__})")  # fmt: skip
    print("  robot               bare us/step  closed loop [s]  bare [s]  ratio  loop us/tick")
    ticks = first.physics_steps * scenario.sim.control_rate * scenario.sim.timestep
    for label, r in rows.items():
        tick = 1e6 * (r.closed_loop - r.bare_physics) / ticks  # [us] the loop adds per tick
        step = 1e6 * r.bare_physics / r.physics_steps
        print(
            f"  {label:19s} {step:12.2f} {r.closed_loop:16.3f} {r.bare_physics:9.3f} "
            f"{r.ratio:6.2f} {tick:13.1f}"
        )
    return 0


def _law(scenario, law: str, repeat: int) -> int:
    import statistics

    import mujoco

    from controllers.laws import registry
    from tensegrity_sim.bench.loop import bench_law

    registry.law_entry(law)  # ConfigError listing the laws
    b = bench_law(scenario, law, repeat)
    print(f"bench {scenario.name}: closed loop of {b.law} against {b.base_law}, {repeat} "
          f"alternating runs each (MuJoCo {mujoco.__version__})")  # fmt: skip
    for name, ts in ((b.base_law, b.base), (b.law, b.other)):
        print(f"  {name:20s} median {statistics.median(ts):7.3f} s  "
              f"({', '.join(f'{t:.3f}' for t in ts)})")  # fmt: skip
    rep = b.report or {}
    if "qp_ticks" in rep:
        print(f"  {b.law}: a limit active on {rep['qp_ticks']} of {rep['ticks']} ticks "
              f"(QP solved), fallbacks {rep['fallback_ticks']}")  # fmt: skip
    print(f"  ratio {b.law} / {b.base_law} = {b.ratio:.3f}  (target <= 1.15)")
    return 0


def _render(compare_dir: str) -> int:
    from tensegrity_sim.bench.render import bench_render

    b = bench_render(compare_dir, progress=True)
    w, h = b.frame_size
    print(f"render --compare {compare_dir}: default video {b.frames} frames of {w}x{h} "
          f"(x{b.speed:g}, {b.video_seconds:.1f} s)")  # fmt: skip
    pw, ph = b.panel_size
    print(f"  bare mujoco.Renderer {w}x{h}: {b.bare_fps:6.2f} frames/s; at one panel's "
          f"{pw}x{ph}: {b.bare_panel_fps:.2f} frames/s")  # fmt: skip
    for label, wall, cpu in (("1 process", b.one_process, b.one_process_cpu),
                             (f"{b.workers} processes", b.default, b.default_cpu)):  # fmt: skip
        print(f"  {label:12s} {wall:7.1f} s  ({b.frames / wall:5.2f} frames/s, CPU {cpu:.1f} s)")
    return 0


def _env(scenario, repeat: int) -> int:
    from tensegrity_sim.bench.env import bench_env

    b = bench_env(scenario, repeat)
    print(f"env {scenario.name}: {b.ticks} ticks per episode, per tick or step (best of "
          f"{repeat}, the controller or policy included)")  # fmt: skip
    print(f"  closed loop (run)        {1e6 * b.loop_tick:7.1f} us")
    for label, v in (("gymnasium.make", b.gym_step), ("gymnasium, unwrapped", b.gym_step_bare),
                     ("dm_control Environment", b.dm_step)):  # fmt: skip
        print(f"  {label:24s} {1e6 * v:7.1f} us  ratio {v / b.loop_tick:.3f} (target <= 1.3)")
    return 0


def _vector(args: argparse.Namespace) -> int:
    from tensegrity_sim.bench.env import bench_vector

    sets = {"sim.duration": 30.0, **common.scenario_overrides(args)}
    sizes = tuple(sorted({2, 8, args.vector}))
    b = bench_vector(str(common.scenario_path(args.scenario)), sets, sizes)
    print(f"vector: environment steps per second, random actions, {b.steps} steps each")
    print(f"  one environment (this process)          {b.single:8.0f}")
    for n, rate in b.vector.items():
        print(f"  {n} in RcmTrackingVector ({b.workers} workers)  {rate:8.0f}  "
              f"(x{rate / b.single:.2f})")  # fmt: skip
    print(f"  2 in gymnasium AsyncVectorEnv           {b.gymnasium_async:8.0f}  "
          f"(x{b.gymnasium_async / b.single:.2f})")  # fmt: skip
    return 0
