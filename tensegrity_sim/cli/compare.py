"""``tensegrity-sim compare``: a scenario's variants (k = 0 vs k, or its list) side by side."""

from __future__ import annotations

import argparse
from pathlib import Path

from tensegrity_sim.cli.common import (
    add_jobs,
    add_out,
    add_quiet,
    add_scenario,
    add_set,
    batch_events,
    batch_exit,
    load_scenario_arg,
    out_dir,
)

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``compare`` sub-command (func = ``run``)."""
    p = subparsers.add_parser("compare", help="run a scenario's variants (k = 0 vs k) side by side")
    add_scenario(p)
    add_out(p, "output folder (default results/<name>)")
    add_jobs(p)
    add_set(p)
    add_quiet(p, "less output")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run the variants, write summary.json/.md and the figures; exit code as ``batch_exit``."""
    from tensegrity_sim.io.store import atomic_write_text
    from tensegrity_sim.runs.batch import run_points, variant_points, write_batch_index
    from tensegrity_sim.runs.plots import compare_figures
    from tensegrity_sim.runs.runwriter import check_budget, size_text
    from tensegrity_sim.runs.tables import summary_markdown

    base = load_scenario_arg(args)
    points = variant_points(base)  # every variant validated before anything runs
    out = out_dir(args.out, Path("results") / base.name)
    rows, need = check_budget([p.scenario for p in points], out)
    workers = args.jobs or "one per core"
    print(f"compare {base.name}: variants {', '.join(p.name for p in points)} -> {out} "
          f"({workers} workers; {rows} rows, up to {size_text(need)})")  # fmt: skip
    result = run_points(points, out, jobs=args.jobs, on_event=batch_events(args.quiet))
    index = write_batch_index(out, "compare", base, points, result)
    atomic_write_text(out / "summary.md", summary_markdown(index))
    figures = compare_figures(out, [p.name for p in points])
    print(summary_markdown(index))
    print(f"wrote {out}/summary.json, {out}/summary.md")
    if figures:
        print("figures: " + ", ".join(str(f) for f in figures if f.suffix == ".png")
              + " (and .svg)")  # fmt: skip
    print(f"batch wall time {result.wall_time:.1f} s")
    return batch_exit(result)
