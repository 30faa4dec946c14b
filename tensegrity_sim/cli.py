"""The ``tensegrity-sim`` command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from controllers.errors import ConfigError, TensegrityError
from controllers.params import Params, load_params

__all__ = ["main"]


def _params(path: str | None) -> Params:
    return load_params(path) if path else Params()


def cmd_model(args: argparse.Namespace) -> int:
    from tensegrity_sim.mjcf import write_models

    for f in write_models(args.out, _params(args.params)):
        print(f"wrote {f}")
    return 0


def cmd_validate_dynamics(args: argparse.Namespace) -> int:
    from tensegrity_sim.store import atomic_write_json
    from tensegrity_sim.validate_dynamics import format_report, validate_dynamics

    samples = 30 if args.samples is None else args.samples
    r = validate_dynamics(_params(args.params), samples, args.seed, progress=not args.quiet)
    print(format_report(r, args.params or "Table 1"))
    if args.out:
        atomic_write_json(args.out, r.to_json())
        print(f"wrote {args.out}")
    return 0 if r.passed() else 1


def cmd_validate(args: argparse.Namespace) -> int:
    from tensegrity_sim.validate import BOUNDS, validate

    if args.dynamics:
        return cmd_validate_dynamics(args)
    if args.out:
        raise ConfigError("validate --out: only with --dynamics")
    p = _params(args.params)
    samples = 100 if args.samples is None else args.samples
    r = validate(p, samples=samples, seed=args.seed, progress=not args.quiet)
    ok = np.isfinite(r.position_error)
    print(
        f"static validation: {len(r.q)} samples, seed {args.seed}, "
        f"params {args.params or 'Table 1'}"
    )
    if ok.any():
        print(
            f"  position error  max {r.position_error[ok].max() * 1e3:.6f} mm   "
            f"mean {r.position_error[ok].mean() * 1e3:.6f} mm   "
            f"(bound {BOUNDS['position_m'] * 1e3:g} mm)"
        )
        print(
            f"  angle error     max {np.degrees(r.angle_error[ok].max()):.7f} deg  "
            f"mean {np.degrees(r.angle_error[ok].mean()):.7f} deg  "
            f"(bound {np.degrees(BOUNDS['angle_rad']):g} deg)"
        )
        print(
            f"  actuator tracking |measured - commanded|  max "
            f"{r.tracking_error[ok].max() * 1e3:.4f} mm  mean "
            f"{r.tracking_error[ok].mean() * 1e3:.4f} mm (servo compliance)"
        )
        print(f"  min cable tension {r.min_cable_tension.min():.4f} N (must be > 0)")
    print(f"  failures (warnings, flips): {len(r.failures)}")
    for f in r.failures[:10]:
        print(f"    {f}")
    passed = r.passed()
    print("PASS" if passed else "FAIL")
    return 0 if passed else 1


def _default_scenario() -> str:
    local = Path("scenarios/paper_fig3.toml")
    if local.exists():
        return str(local)
    return str(Path(__file__).resolve().parents[1] / "scenarios" / "paper_fig3.toml")


def _scenario_path(arg: str) -> Path:
    p = Path(arg)
    return p / "scenario.toml" if p.is_dir() else p


def _overrides(items: list[str] | None) -> dict:
    from tensegrity_sim.scenario import parse_override

    return dict(parse_override(s) for s in items or [])


def _print_summary(s: dict) -> None:
    sat = ", ".join(f"{100 * v:.2f} %" for v in s.get("saturation_fraction", []))
    print(f"  status            {s['status']}" + (f": {s['error']}" if s.get("error") else ""))
    if "mean_radius_error_mm" not in s:
        return
    print(
        f"  radius error      mean {s['mean_radius_error_mm']:.4f} mm   "
        f"max {s['max_radius_error_mm']:.4f} mm"
    )
    print(
        f"  angle error       mean {s['mean_angle_error_deg']:.4f} deg  "
        f"max {s['max_angle_error_deg']:.4f} deg"
    )
    print(f"  tool-axis error   mean {s['mean_axis_error_deg']:.4f} deg")
    print(f"  saturation        b1, b2, c1, c2: {sat}")
    print(
        f"  min cable tension {s['min_cable_tension_N']:.3f} N;  spring-range violations "
        f"{100 * s['spring_range_violations']['any_fraction']:.2f} % of ticks"
    )
    print(
        f"  time              {s['sim_time_s']:.2f} s simulated in {s['wall_time_s']:.2f} s "
        f"(x{s['real_time_factor']:.1f} real time)"
    )


def cmd_run(args: argparse.Namespace) -> int:
    from tensegrity_sim.loop import simulate
    from tensegrity_sim.results import write_run
    from tensegrity_sim.scenario import load_scenario

    scenario = load_scenario(_scenario_path(args.scenario), _overrides(args.set))
    out = Path(args.out) if args.out else Path("results") / scenario.name
    print(f"run {scenario.name} ({scenario.duration:.2f} s simulated) -> {out}")
    log = simulate(scenario, progress=not args.quiet)
    summary = write_run(out, scenario, log)
    _print_summary(summary)
    print(f"wrote {out}/timeseries.csv, states.npy, summary.json, scenario.toml")
    return {"ok": 0, "failed": 1, "interrupted": 130}[log.status]


def cmd_bench(args: argparse.Namespace) -> int:
    import os
    import tempfile

    from tensegrity_sim.bench import bench_closed_loop, bench_throughput
    from tensegrity_sim.scenario import load_scenario

    scenario = load_scenario(_scenario_path(args.scenario), _overrides(args.set))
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
    print(f"  ratio closed loop / bare physics = {r.ratio:.3f}  (target <= 1.5)")
    print(f"  peak memory {r.peak_rss_mb:.0f} MB")
    return 0


def _batch_events(quiet: bool):
    def on_event(event: str, name: str, s: dict | None) -> None:
        if quiet:
            return
        if event == "skip":
            print(f"  {name}: already done (same scenario hash), kept", flush=True)
        elif event == "done":
            err = f" — {s.get('error')}" if s and s.get("error") else ""
            radius = s.get("mean_radius_error_mm") if s else None
            more = f", mean radius error {radius:.4f} mm" if radius is not None else ""
            print(f"  {name}: {s.get('status') if s else '?'}{more}{err}", flush=True)
        elif event == "error":
            print(f"  {name}: ERROR {s['error'] if s else ''}", flush=True)

    return on_event


def _batch_exit(result) -> int:
    if result.missing:
        print(f"missing (interrupted; rerun the same command to do only these): "
              f"{', '.join(result.missing)}")  # fmt: skip
    if result.errors:
        print(f"errors: {', '.join(result.errors)}")
    failed = [n for n, s in result.summaries.items() if s.get("status") != "ok"]
    if failed:
        print(f"failed runs: {', '.join(failed)}")
    if result.missing:
        return 130
    return 1 if (result.errors or failed) else 0


def cmd_compare(args: argparse.Namespace) -> int:
    from tensegrity_sim.batch import (
        run_points,
        summary_markdown,
        variant_points,
        write_batch_index,
    )
    from tensegrity_sim.plots import compare_figures
    from tensegrity_sim.scenario import load_scenario
    from tensegrity_sim.store import atomic_write_text

    base = load_scenario(_scenario_path(args.scenario), _overrides(args.set))
    out = Path(args.out) if args.out else Path("results") / base.name
    points = variant_points(base)
    print(f"compare {base.name}: variants {', '.join(p.name for p in points)} -> {out} "
          f"({args.jobs or 'one per core'} workers)")  # fmt: skip
    result = run_points(points, out, jobs=args.jobs, on_event=_batch_events(args.quiet))
    index = write_batch_index(out, "compare", base, points, result)
    atomic_write_text(out / "summary.md", summary_markdown(index))
    figures = compare_figures(out, [p.name for p in points])
    print(summary_markdown(index))
    print(f"wrote {out}/summary.json, {out}/summary.md")
    if figures:
        print("figures: " + ", ".join(str(f) for f in figures if f.suffix == ".png")
              + " (and .svg)")  # fmt: skip
    print(f"batch wall time {result.wall_time:.1f} s")
    return _batch_exit(result)


def cmd_sweep(args: argparse.Namespace) -> int:
    from tensegrity_sim.batch import (
        grid_points,
        parse_grid,
        rows_csv,
        run_points,
        sweep_rows,
        write_batch_index,
    )
    from tensegrity_sim.plots import sweep_figure
    from tensegrity_sim.scenario import load_scenario
    from tensegrity_sim.store import atomic_write_text

    base = load_scenario(_scenario_path(args.scenario), _overrides(args.set))
    grid = parse_grid(args.grid)
    points = grid_points(base, grid)  # every point validated before anything runs
    out = Path(args.out) if args.out else Path("results") / f"{base.name}_sweep"
    print(f"sweep {base.name}: {len(points)} points over {', '.join(grid)} -> {out} "
          f"(backend {args.backend})")  # fmt: skip
    result = run_points(points, out, jobs=args.jobs, backend=args.backend,
                        scheduler=args.scheduler, on_event=_batch_events(args.quiet))  # fmt: skip
    index = write_batch_index(out, "sweep", base, points, result)
    rows = sweep_rows(index, list(grid))
    atomic_write_text(out / "sweep.csv", rows_csv(rows))
    x_key = args.x or next(iter(grid))
    if x_key not in grid:
        raise ConfigError(f"--x {x_key}: not a swept key; swept: {', '.join(grid)}")
    figs = sweep_figure(out, rows, x_key, args.metric, [k for k in grid if k != x_key])
    print(rows_csv(rows))
    print(f"wrote {out}/sweep.csv, {out}/summary.json, {figs[0]} (and .svg)")
    print(f"batch wall time {result.wall_time:.1f} s")
    return _batch_exit(result)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command."""
    ap = argparse.ArgumentParser(
        prog="tensegrity-sim",
        description="Testbed for the redundant tensegrity manipulator of Begey et al. (ARK 2021).",
    )
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("model", help="generate models/tensegrity.xml and models/scene.xml")
    p.add_argument("--params", metavar="FILE", help="robot parameters (TOML); Table 1 if omitted")
    p.add_argument("--out", metavar="DIR", default="models", help="output folder (default: models)")
    p.set_defaults(func=cmd_model)

    p = sub.add_parser("validate", help="settled MuJoCo poses vs the analytic forward model")
    p.add_argument(
        "--dynamics",
        action="store_true",
        help="instead: MuJoCo's linearisation and step responses vs controllers.dynamics",
    )
    p.add_argument(
        "--samples", type=int, help="random configurations (default 100; 30 with --dynamics)"
    )
    p.add_argument("--out", metavar="REPORT.json", help="write the report (--dynamics only)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--params", metavar="FILE", help="robot parameters (TOML); Table 1 if omitted")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("run", help="run a scenario's closed loop and write a run folder")
    p.add_argument("scenario", metavar="SCENARIO", help="scenario TOML (or a run folder)")
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a dotted scenario key, e.g. --set controller.k=0 (repeatable)",
    )
    p.add_argument("--out", metavar="DIR", help="output folder (default results/<name>)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("compare", help="run a scenario's variants (k = 0 vs k) side by side")
    p.add_argument("scenario", metavar="SCENARIO", help="scenario TOML")
    p.add_argument("--out", metavar="DIR", help="output folder (default results/<name>)")
    p.add_argument("--jobs", type=int, help="worker processes (default one per core)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key")
    p.add_argument("--quiet", action="store_true", help="less output")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("sweep", help="Cartesian product of overrides, one table of metrics")
    p.add_argument("scenario", metavar="SCENARIO", help="scenario TOML")
    p.add_argument(
        "--grid",
        action="append",
        required=True,
        metavar="KEY=V1,V2,...",
        help="a swept key and its values, e.g. controller.k=0,1e4,1e5,1e6",
    )
    p.add_argument(
        "--backend",
        choices=["local", "dask"],
        default="local",
        help="local process pool, or Dask distributed (optional extra)",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="a running Dask scheduler (default: a local cluster of --jobs workers)",
    )
    p.add_argument("--jobs", type=int, help="workers (default one per core)")
    p.add_argument("--metric", default="mean_radius_error_mm", help="metric to plot")
    p.add_argument("--x", metavar="KEY", help="swept key on the plot's x axis (default first)")
    p.add_argument("--out", metavar="DIR", help="output folder (default results/<name>_sweep)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key")
    p.add_argument("--quiet", action="store_true", help="less output")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("bench", help="closed loop vs bare physics wall time")
    p.add_argument(
        "scenario",
        metavar="SCENARIO",
        nargs="?",
        default=_default_scenario(),
        help="scenario TOML (default scenarios/paper_fig3.toml)",
    )
    p.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a key")
    p.add_argument("--repeat", type=int, default=3, help="repeats, best kept (default 3)")
    p.add_argument(
        "--throughput",
        action="store_true",
        help="instead: a sweep of --points points on --jobs workers vs one run",
    )
    p.add_argument("--points", type=int, help="sweep points M (default 2 x jobs)")
    p.add_argument("--jobs", type=int, help="workers N (default one per core)")
    p.set_defaults(func=cmd_bench)

    from tensegrity_sim.render import add_render_parser
    from tensegrity_sim.workspace import add_workspace_parser

    add_render_parser(sub)
    add_workspace_parser(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except TensegrityError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
