"""``tensegrity-sim compare``: a scenario's variants (k = 0 vs k, or its list) side by side."""

from __future__ import annotations

import argparse
from pathlib import Path

from tensegrity_sim.cli import common

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``compare`` sub-command (func = ``run``)."""
    p = subparsers.add_parser("compare", help="run a scenario's variants (k = 0 vs k) side by side")
    common.add_scenario(p)
    common.add_batch_options(p, "output folder (default results/<name>)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run the variants, write summary.json/.md and the figures; exit code as ``batch_exit``."""
    from tensegrity_sim.io.store import atomic_write_text
    from tensegrity_sim.runs.batch import variant_points
    from tensegrity_sim.runs.plots import compare_figures
    from tensegrity_sim.runs.tables import summary_markdown

    base = common.load_scenario_arg(args)
    points = variant_points(base)  # every variant validated before anything runs
    out = common.out_dir(args.out, Path("results") / base.name)
    result, index = common.run_batch("compare", base, points, out, args,
                              f"variants {', '.join(p.name for p in points)}",
                              f"{args.jobs or 'one per core'} workers")  # fmt: skip
    atomic_write_text(out / "summary.md", summary_markdown(index))
    figures = compare_figures(out, [p.name for p in points])
    print(summary_markdown(index))
    print(f"wrote {out}/summary.json, {out}/summary.md")
    if figures:
        print("figures: " + ", ".join(str(f) for f in figures if f.suffix == ".png")
              + " (and .svg)")  # fmt: skip
    return common.batch_exit(result)
