"""``tensegrity-sim model``: write the generated MJCF (robot and scene)."""

from __future__ import annotations

import argparse
from pathlib import Path

from tensegrity_sim.cli import common

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``model`` sub-command (func = ``run``)."""
    p = subparsers.add_parser("model", help="generate models/tensegrity.xml and models/scene.xml")
    common.add_params(p)
    common.add_out(p, "output folder (default: models)", default="models")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Write tensegrity.xml and scene.xml into ``--out``; returns 0."""
    from tensegrity_sim.plant.mjcf import write_models

    params = common.load_params_arg(args.params)
    for f in write_models(common.out_dir(args.out, Path("models")), params):
        print(f"wrote {f}")
    return 0
