"""``tensegrity-sim compliance``: how far a 1 N tool force moves the tool and its RCM point."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from tensegrity_sim.cli import common

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``compliance SCENARIO [--out DIR] [--n-R0 N] [--n-phi N]`` (func = ``run``)."""
    p = subparsers.add_parser(
        "compliance",
        help="Cartesian stiffness at O_m and the tool/RCM motion per 1 N over (R0, phi)",
        description="Writes compliance.png, compliance.svg and compliance.json: the 3x3 "
        "stiffness at O_m (loaded equilibrium: springs, gravity, payload, servos) over a "
        "grid about the scenario's RCM, the worst-direction motion of O_m and of the tool's "
        "RCM point per newton.",
    )
    common.add_scenario(p, "scenario TOML (or a run folder)")
    common.add_out(p, "output folder (default results/<name>-compliance)")
    common.add_set(p)
    common.add_pose_grid(p, 1000, (9, 15), (180.0, 260.0), (-40.0, 40.0))
    common.add_quiet(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Compute, write the figures and the JSON, print a summary; exit code 0."""
    from tensegrity_sim.analyses.compliance import compliance_map, plot_compliance
    from tensegrity_sim.io.store import atomic_write_json

    s = common.load_scenario_arg(args)
    R0, phi = common.pose_grid(args)
    out = common.out_dir(args.out, Path("results") / f"{s.name}-compliance")  # before the work
    cm = compliance_map(s, R0, phi, progress=not args.quiet)
    files = plot_compliance(cm, s, str(out / "compliance"))
    atomic_write_json(out / "compliance.json", cm.to_json())
    ok = np.isfinite(cm.tool_mm_per_n)
    print(f"compliance {s.name}: {int(ok.sum())} of {ok.size} poses admissible under the load")
    if ok.any():
        rows = (("O_m per N at O_m [mm/N]", cm.tool_mm_per_n),
                ("RCM point per N there [mm/N]", cm.rcm_mm_per_n),
                ("smallest stiffness at O_m [N/mm]", cm.min_stiffness_n_per_mm))  # fmt: skip
        for name, a in rows:
            print(f"  {name:34s} min {np.nanmin(a):8.4f}  median {np.nanmedian(a):8.4f}  "
                  f"max {np.nanmax(a):8.4f}")  # fmt: skip
    print("wrote " + ", ".join([*files, str(out / "compliance.json")]))
    return 0
