"""``tensegrity-sim physics-study``: the integration study (docs/integration.md)."""

from __future__ import annotations

import argparse
from pathlib import Path

from tensegrity_sim.cli import common

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``physics-study`` sub-command (func = ``run``)."""
    p = subparsers.add_parser(
        "physics-study",
        help="the integration study: integrators x steps x solver settings against a converged "
        "reference",
        description="Runs the cases of docs/integration.md (modes, stability, cost, solver, "
        "statics, fig3, fast, gravity, tissue, finalists) one setting after another in this "
        "process, writes DIR/<case>.json per case, then physics.md (the tables) and "
        "pareto-<case>.png (error against CPU cost) from every case file in DIR.",
    )
    common.add_out(p, "output folder (default results/physics-study)",
                   default="results/physics-study")  # fmt: skip
    p.add_argument("--only", nargs="*", metavar="CASE", help="cases to run (default: all)")
    p.add_argument(
        "--report",
        action="store_true",
        help="run nothing: write physics.md and the figures from DIR's case files",
    )
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run the cases, printing one line per case; returns 0."""
    from tensegrity_sim.analyses.physics_report import write_report
    from tensegrity_sim.analyses.physics_study import run_cases

    out = common.out_dir(args.out, Path("results/physics-study"))
    if args.report:
        for path in write_report(out):
            print(f"wrote {path}")
        return 0
    run_cases(out, args.only, on_case=lambda name, s: print(f"{name}: {s:.1f} s", flush=True))
    print(f"wrote {out / 'physics.md'}")
    return 0
