"""``tensegrity-sim workspace``: map the reachable workspace and the self-motion range left."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from controllers.errors import ConfigError
from tensegrity_sim.cli.common import (
    add_out,
    add_scenario,
    add_set,
    float_option,
    int_option,
    out_dir,
    overrides,
    scenario_path,
)

__all__ = ["MAX_ROW", "add_parser", "run"]

MAX_ROW = 10**7
"""Most poses x values of a in one R0 row of the map (memory: 32 bytes each, 320 MB)."""


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``workspace SCENARIO [--out DIR] [--n-R0 N] [--n-phi N] ...`` (func = ``run``)."""
    p = subparsers.add_parser(
        "workspace",
        help="map the reachable workspace and the self-motion range about the RCM",
        description="Writes workspace.png, workspace.svg and workspace.json for the "
        "scenario's robot, RCM and convention (and the other convention for comparison), and "
        "prints where the scenario's path comes closest to the workspace boundary.",
    )
    add_scenario(p, "scenario TOML (or a run folder)")
    add_out(p, "output folder (default results/<name>-workspace)")
    p.add_argument("--n-R0", type=int_option(2, 10_000), default=121,
                   help="grid points over R0, 2 to 10000 (default 121)")  # fmt: skip
    p.add_argument("--n-phi", type=int_option(2, 10_000), default=121,
                   help="grid points over phi, 2 to 10000 (default 121)")  # fmt: skip
    p.add_argument(
        "--n-a",
        type=int_option(3, 1_000_000),
        default=401,
        help="grid points over the self-motion parameter a, 3 to 10^6 (default 401)",
    )
    p.add_argument(
        "--R0-range",
        type=float_option(0.0, 1e4, "mm"),
        nargs=2,
        metavar=("MIN", "MAX"),
        default=(20.0, 320.0),
        help="R0 range [mm] (default 20 320)",
    )
    p.add_argument(
        "--phi-range",
        type=float_option(-180.0, 180.0, "deg"),
        nargs=2,
        metavar=("MIN", "MAX"),
        default=(-50.0, 50.0),
        help="phi range [deg] (default -50 50)",
    )
    p.add_argument("--no-compare", action="store_true", help="do not map the other RCM convention")
    add_set(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Write workspace.png/.svg/.json and print where the path is closest; returns 0."""
    from tensegrity_sim.analyses.workspace import (
        RADIAL_SPAN,
        clearance_to_json,
        map_to_json,
        path_clearance,
        workspace_map,
    )
    from tensegrity_sim.analyses.workspace_figures import plot_workspace
    from tensegrity_sim.config.path import CONVENTIONS
    from tensegrity_sim.config.scenario import load_scenario
    from tensegrity_sim.io.store import atomic_write_json

    src = scenario_path(args.scenario)
    scenario = load_scenario(src, overrides(args.set))
    if args.n_R0 < 2 or args.n_phi < 2 or args.n_a < 3:
        raise ConfigError("--n-R0 and --n-phi must be >= 2, --n-a >= 3")
    if args.n_phi * args.n_a > MAX_ROW:
        raise ConfigError(f"--n-phi {args.n_phi} x --n-a {args.n_a} = {args.n_phi * args.n_a}"
                          f" poses x values of a per row; allowed at most {MAX_ROW}")  # fmt: skip
    lo_r, hi_r = args.R0_range
    if not 0 < lo_r < hi_r:
        raise ConfigError(f"--R0-range {lo_r:g} {hi_r:g}: allowed 0 < MIN < MAX [mm]")
    if not args.phi_range[0] < args.phi_range[1]:
        raise ConfigError(f"--phi-range {args.phi_range[0]:g} {args.phi_range[1]:g}: allowed "
                          "-180 <= MIN < MAX <= 180 [deg]")  # fmt: skip
    out = out_dir(args.out, Path("results") / f"{scenario.name}-workspace")
    path, p = scenario.path, scenario.params
    R0 = np.linspace(lo_r, hi_r, args.n_R0) * 1e-3
    phi = np.radians(np.linspace(args.phi_range[0], args.phi_range[1], args.n_phi))
    conv = path.convention
    convs = [conv] + ([] if args.no_compare else [c for c in CONVENTIONS if c != conv])
    maps = [workspace_map(p, path.rcm, c, R0, phi, args.n_a) for c in convs]
    pc = path_clearance(path, p, n_a=args.n_a)
    plot_workspace(
        maps,
        path,
        [out / "workspace.png", out / "workspace.svg"],
        clearance=pc,
        title=f"{scenario.name}: reachable workspace about the RCM",
    )
    data = {
        "scenario": scenario.name,
        "source": str(src),
        "params": p.to_dict(),
        "maps": [map_to_json(m) for m in maps],
        "path": clearance_to_json(pc, conv),
    }
    closest = data["path"]["closest"]
    atomic_write_json(out / "workspace.json", data)
    print(
        f"workspace {scenario.name}: R0 {lo_r:g}..{hi_r:g} mm x phi {args.phi_range[0]:g}.."
        f"{args.phi_range[1]:g} deg, {args.n_R0} x {args.n_phi} poses, {args.n_a} values of a"
    )
    for m in maps:
        tag = " (scenario)" if m.convention == conv else ""
        print(f"  convention {m.convention!r}{tag}: {100 * m.fraction_reachable:.1f} % reachable")
    print(f"  path ({path.length * 1e3:.0f} mm, convention {conv!r}), closest to the boundary:")
    what = {
        "self_motion_arc_mm": "least self-motion left (q-space arc)",
        "best_joint_margin_mm": "least best-case distance to an actuator limit",
        "radial_clearance_out_mm": "least room to increase R0",
        "radial_clearance_in_mm": "least room to decrease R0",
    }
    for k, label in what.items():
        c = closest[k]
        if c["value"] is None:
            print(f"    {label:46s} > {1e3 * RADIAL_SPAN:g} mm everywhere on the path")
            continue
        v = f"{c['value']:.2f} mm"
        print(
            f"    {label:46s} {v:>10s} at R0 = {c['R0_mm']:.1f} mm, phi = "
            f"{c['phi_deg']:+.1f} deg ({c['segment']})"
        )
    print(f"wrote {out}/workspace.png, workspace.svg, workspace.json")
    return 0
