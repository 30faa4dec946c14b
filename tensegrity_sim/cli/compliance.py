"""``tensegrity-sim compliance``: how far a 1 N tool force moves the tool and its RCM point."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from controllers.errors import ConfigError
from tensegrity_sim.cli.common import (
    add_out,
    add_quiet,
    add_scenario,
    add_set,
    float_option,
    int_option,
    out_dir,
    overrides,
    scenario_path,
)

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
    add_scenario(p, "scenario TOML (or a run folder)")
    add_out(p, "output folder (default results/<name>-compliance)")
    add_set(p)
    p.add_argument("--n-R0", type=int_option(2, 1000), default=9,
                   help="grid points over R0, 2 to 1000 (default 9)")  # fmt: skip
    p.add_argument("--n-phi", type=int_option(2, 1000), default=15,
                   help="grid points over phi, 2 to 1000 (default 15)")  # fmt: skip
    p.add_argument(
        "--R0-range", type=float_option(0.0, 1e4, "mm"), nargs=2, metavar=("MIN", "MAX"),
        default=(180.0, 260.0),
        help="R0 range [mm] (default 180 260)",
    )  # fmt: skip
    p.add_argument(
        "--phi-range", type=float_option(-180.0, 180.0, "deg"), nargs=2, metavar=("MIN", "MAX"),
        default=(-40.0, 40.0),
        help="phi range [deg] (default -40 40)",
    )  # fmt: skip
    add_quiet(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Compute, write the figures and the JSON, print a summary; exit code 0."""
    from tensegrity_sim.analyses.compliance import compliance_map, plot_compliance
    from tensegrity_sim.config.scenario import load_scenario
    from tensegrity_sim.io.store import atomic_write_json

    if args.n_R0 < 2 or args.n_phi < 2:
        raise ConfigError(f"compliance --n-R0 {args.n_R0} --n-phi {args.n_phi}: allowed >= 2")
    s = load_scenario(scenario_path(args.scenario), overrides(args.set))
    for name, (lo, hi) in (("--R0-range", args.R0_range), ("--phi-range", args.phi_range)):
        if not lo < hi or (name == "--R0-range" and lo <= 0):
            raise ConfigError(f"compliance {name} {lo:g} {hi:g}: allowed MIN < MAX (R0 > 0)")
    out = out_dir(args.out, Path("results") / f"{s.name}-compliance")  # before the work
    R0 = np.linspace(*args.R0_range, args.n_R0) * 1e-3
    phi = np.radians(np.linspace(*args.phi_range, args.n_phi))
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
