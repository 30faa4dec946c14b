"""``tensegrity-sim study``: the redundancy study's cases (docs/redundancy-study.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from tensegrity_sim.cli import common

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``study`` sub-command (func = ``run``)."""
    p = subparsers.add_parser(
        "study",
        help="the redundancy study: every case, study.json and study.md",
        description="Runs the redundancy study's cases (Eqs. 13/14, spring energy, global plan, "
        "SNS; scenario + overrides through loop.simulate) on the paper's path in both RCM "
        "conventions, prints one line per case and writes study.json (every figure) and "
        "study.md (the tables of docs/redundancy-study.md).",
    )
    common.add_out(
        p, "output folder (default results/redundancy-study)", default="results/redundancy-study"
    )
    p.add_argument("--only", nargs="*", help="case names (default: all)")
    common.add_jobs(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run what is missing, print one line per case, write study.json and study.md."""
    from tensegrity_sim.analyses.study import study

    out = common.out_dir(args.out, Path("results/redundancy-study"))  # writable, before any run
    return study(out, args.only, jobs=args.jobs)
