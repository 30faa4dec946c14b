"""``tensegrity-sim workspace``: map the reachable workspace and the self-motion range left."""

from __future__ import annotations

import argparse
from pathlib import Path

from controllers.errors import ConfigError
from controllers.model.stack import Stack
from tensegrity_sim.cli import common

__all__ = ["MAX_ROW", "add_parser", "run"]

MAX_ROW = 10**7
"""Most poses x values of a in one R0 row of the map (memory: 32 bytes each, 320 MB)."""


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add ``workspace SCENARIO [--out DIR] [--n-R0 N] [--n-phi N] ...`` (func = ``run``)."""
    p = subparsers.add_parser(
        "workspace",
        help="map the reachable workspace and the self-motion range about the RCM",
        description="Writes workspace.png, workspace.svg and workspace.json for the "
        "scenario's robot, RCM and convention (and the other convention for comparison), "
        "tension.png/.svg (where some self-motion keeps both cables pulling at least "
        "tension.min_pull, with the scenario's gravity and loads), and prints where the "
        "scenario's path comes closest to the workspace boundary and to slack cables.",
    )
    common.add_scenario(p, "scenario TOML (or a run folder)")
    common.add_out(p, "output folder (default results/<name>-workspace)")
    common.add_pose_grid(p, 10_000, (121, 121), (20.0, 320.0), (-50.0, 50.0))
    p.add_argument(
        "--n-a",
        type=common.int_option(3, 1_000_000),
        default=401,
        help="grid points over the self-motion parameter a, 3 to 10^6 (default 401)",
    )
    p.add_argument("--no-compare", action="store_true", help="do not map the other RCM convention")
    p.add_argument(
        "--tension-grid",
        type=common.int_option(2, 1000),
        nargs=2,
        metavar=("N_R0", "N_PHI"),
        default=None,
        help="grid of the tension-feasible map (default: the map's grid; 9 11 with loads, "
        "where each pose costs about 1.5 s of loaded equilibria)",
    )
    p.add_argument("--no-tension", action="store_true", help="do not map the tension region")
    common.add_set(p)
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
    from tensegrity_sim.io.store import atomic_write_json

    src = common.scenario_path(args.scenario)
    scenario = common.load_scenario_arg(args)
    if args.n_phi * args.n_a > MAX_ROW:
        raise ConfigError(f"--n-phi {args.n_phi} x --n-a {args.n_a} = {args.n_phi * args.n_a}"
                          f" poses x values of a per row; allowed at most {MAX_ROW}")  # fmt: skip
    R0, phi = common.pose_grid(args)
    out = common.out_dir(args.out, Path("results") / f"{scenario.name}-workspace")
    path, p = scenario.path, scenario.params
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
    if not args.no_tension:
        data["tension"] = _tension(scenario, args, R0, phi, out)
    atomic_write_json(out / "workspace.json", data)
    print(
        f"workspace {scenario.name}: R0 {'..'.join(f'{v:g}' for v in args.R0_range)} mm x phi "
        f"{'..'.join(f'{v:g}' for v in args.phi_range)} deg, {args.n_R0} x {args.n_phi} poses, "
        f"{args.n_a} values of a"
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
    if not args.no_tension:
        _print_tension(data["tension"])
    tfiles = "" if args.no_tension else ", tension.png, tension.svg"
    print(f"wrote {out}/workspace.png, workspace.svg{tfiles}, workspace.json")
    return 0


def _tension(scenario, args, R0, phi, out) -> dict:
    """The tension-feasible map and path (``analyses.tension_map``), its figure, as JSON."""
    import numpy as np

    from tensegrity_sim.analyses import tension_map as tm

    sampled = isinstance(scenario.params, Stack)  # its self-motion is sampled: a coarser grid
    if args.tension_grid is not None or scenario.has_load() or sampled:
        n_R0, n_phi = args.tension_grid or (9, 11)
        R0 = np.linspace(R0[0], R0[-1], n_R0)
        phi = np.linspace(phi[0], phi[-1], n_phi)
    m = tm.tension_map(scenario, R0, phi)
    pt = tm.path_tension(scenario)
    title = f"{scenario.name}: where some self-motion keeps both cables pulling"
    if sampled:
        title = f"{scenario.name}: the best least pull found (sampled self-motion)"
    tm.plot_tension(m, pt, [out / "tension.png", out / "tension.svg"], title)
    out = {"map": tm.tension_map_to_json(m), "path": tm.path_tension_to_json(pt)}
    if scenario.has_load():  # the load may push the springs out of range at every self-motion
        out["path_strokes_only"] = tm.path_tension_to_json(tm.path_tension(scenario, None, False))
    return out


def _print_tension(t: dict) -> None:
    """The tension lines of the report: the region's share, the path's worst point."""
    m, p = t["map"], t["path"]
    model = "loaded model" if m["loaded_model"] else "free model"
    if "sampled" in m:
        model += f", sampled: {m['sampled']['draws_per_pose']} seeded draws a pose"
    print(f"  tension ({model}, T_min = {m['min_pull_N']:g} N): some self-motion holds T_min on "
          f"{100 * m['fraction_feasible']:.1f} % of the {len(m['R0_mm'])} x {len(m['phi_deg'])} "
          "poses")  # fmt: skip
    if "share_feasible" in p:
        share = [v for v in p["share_feasible"] if v is not None]
        print(f"    share of the sampled self-motion holding T_min on the path: "
              f"{100 * min(share):.0f} % (least) to {100 * max(share):.0f} %")  # fmt: skip
    w = p["worst"]
    at = w["at"]
    print(f"    largest T_min the path admits {_pull(w['largest_feasible_min_pull_N'])} at R0 = "
          f"{at['R0_mm']:.1f} mm, phi = {at['phi_deg']:+.1f} deg ({at['segment']})")  # fmt: skip
    for seg, v in p["by_segment"].items():
        print(f"    {seg:>8s}: least best min pull {_pull(v['best_min_pull_N'])}, at R0 = "
              f"{v['R0_mm']:.1f} mm, phi = {v['phi_deg']:+.1f} deg")  # fmt: skip
    if "path_strokes_only" in t:
        w = t["path_strokes_only"]["worst"]
        at = w["at"]
        print(f"    the springs' ranges set aside: largest T_min "
              f"{_pull(w['largest_feasible_min_pull_N'])} at R0 = {at['R0_mm']:.1f} mm, phi = "
              f"{at['phi_deg']:+.1f} deg ({at['segment']})")  # fmt: skip


def _pull(v: float | None) -> str:
    """A best pull for the report: N, or that no self-motion is admissible there."""
    return "(no admissible self-motion)" if v is None else f"{v:.3f} N"
