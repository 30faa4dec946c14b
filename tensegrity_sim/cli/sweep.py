"""``tensegrity-sim sweep``: the Cartesian product of overrides, one table of metrics."""

from __future__ import annotations

import argparse
from pathlib import Path

from controllers.errors import ConfigError
from tensegrity_sim.cli import common

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``sweep`` sub-command (func = ``run``)."""
    p = subparsers.add_parser("sweep", help="Cartesian product of overrides, one table of metrics")
    common.add_scenario(p)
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
    p.add_argument(
        "--metric",
        default="mean_radius_error_mm",
        help="metric to plot (a column of sweep.csv, e.g. max_radius_error_mm)",
    )
    p.add_argument("--x", metavar="KEY", help="swept key on the plot's x axis (default first)")
    common.add_batch_options(p, "output folder (default results/<name>_sweep)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run every point, write sweep.csv, summary.json and the plot; exit code as ``batch_exit``."""
    from tensegrity_sim.io.store import atomic_write_text
    from tensegrity_sim.runs.batch import check_scheduler, grid_points, parse_grid
    from tensegrity_sim.runs.plots import sweep_figure
    from tensegrity_sim.runs.tables import PLOT_METRICS, rows_csv, sweep_rows

    base = common.load_scenario_arg(args)
    grid = parse_grid(args.grid)
    # every option, point and output checked before anything runs
    x_key = args.x or next(iter(grid))
    if x_key not in grid:
        raise ConfigError(f"--x {x_key}: not a swept key; allowed: {', '.join(grid)}")
    if args.metric not in PLOT_METRICS:
        raise ConfigError(f"--metric {args.metric}: no such metric; allowed: "
                          f"{', '.join(PLOT_METRICS)}")  # fmt: skip
    if args.scheduler and args.backend != "dask":
        raise ConfigError(f"--scheduler {args.scheduler}: applies to --backend dask only")
    points = grid_points(base, grid)
    out = common.out_dir(args.out, Path("results") / f"{base.name}_sweep")
    if args.scheduler:
        check_scheduler(args.scheduler)
    result, index = common.run_batch("sweep", base, points, out, args,
                              f"{len(points)} points over {', '.join(grid)}",
                              f"backend {args.backend}", backend=args.backend,
                              scheduler=args.scheduler)  # fmt: skip
    rows = sweep_rows(index, list(grid))
    atomic_write_text(out / "sweep.csv", rows_csv(rows))
    figs = sweep_figure(out, rows, x_key, args.metric, [k for k in grid if k != x_key])
    print(rows_csv(rows))
    print(f"wrote {out}/sweep.csv, {out}/summary.json, {figs[0]} (and .svg)")
    return common.batch_exit(result)
