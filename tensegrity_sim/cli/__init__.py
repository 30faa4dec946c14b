"""The ``tensegrity-sim`` command line: one module per sub-command, ``main`` here.

Each sub-command module has ``add_parser(subparsers)`` (its options; the ``func`` default is its
``run(args) -> exit code``) and imports what it runs only when it runs, so ``--help`` is fast.
Options several commands share (``--set``, ``--out``, ``--jobs``, ``--params``, ``--quiet``,
SCENARIO) are declared once, in ``tensegrity_sim.cli.common``.
"""

from __future__ import annotations

import argparse
import sys

from controllers.errors import TensegrityError
from tensegrity_sim.cli import (
    bench,
    compare,
    compliance,
    model,
    render,
    run,
    study,
    sweep,
    validate,
    workspace,
)

__all__ = ["COMMANDS", "build_parser", "main"]

COMMANDS = (model, validate, run, compare, sweep, bench, render, workspace, compliance, study)
"""The sub-command modules, in the order ``--help`` lists them."""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command."""
    ap = argparse.ArgumentParser(
        prog="tensegrity-sim",
        description="Testbed for the redundant tensegrity manipulator of Begey et al. (ARK 2021).",
    )
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code (2 for a TensegrityError, 130 when interrupted)."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except TensegrityError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
