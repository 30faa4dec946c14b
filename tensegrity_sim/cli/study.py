"""``tensegrity-sim study``: the redundancy study's cases (docs/redundancy-study.md)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from controllers.errors import ConfigError
from tensegrity_sim.cli.common import add_out, out_dir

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
    add_out(
        p, "output folder (default results/redundancy-study)", default="results/redundancy-study"
    )
    p.add_argument("--only", nargs="*", help="case names (default: all)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run the cases, print one line each, write study.json and study.md; returns 0."""
    from tensegrity_sim.study import CASES, run_case, write_study

    names = args.only or list(CASES)
    unknown = [n for n in names if n not in CASES]
    if unknown:
        raise ConfigError(f"--only {unknown[0]}: no such case; allowed: {', '.join(CASES)}")
    out = out_dir(args.out, Path("results/redundancy-study"))
    results: dict[str, Any] = {}
    for name in names:
        r = run_case(CASES[name])
        results[name] = {"case": CASES[name]} | r
        print(_case_line(name, r), flush=True)
    js, md = write_study(out, results)
    print(f"wrote {js} and {md}")
    return 0


def _case_line(name: str, r: dict[str, Any]) -> str:
    """One case's figures on one line (mm, degrees, J)."""
    sat = ", ".join(f"{100 * v:.2f}" for v in r["saturation_fraction"])
    rep = r.get("controller_report", {})
    inf = (
        f"  infeasible {rep['infeasible_ticks']} ticks (min scale {rep['min_scale']:.3f})"
        if "infeasible_ticks" in rep
        else ""
    )
    return (
        f"{name:28s} {r['status']:6s} radius {r['mean_radius_error_mm']:.3f}/"
        f"{r['max_radius_error_mm']:.3f} mm  angle {r['mean_angle_error_deg']:.4f}/"
        f"{r['max_angle_error_deg']:.3f} deg  axis {r['mean_axis_error_deg']:.3f}/"
        f"{r['max_axis_error_deg']:.3f} deg  sat [{sat}] %  margin "
        f"{r['min_joint_margin_mm']:.2f} mm  h_a int {r['h_a_integral']:.2f}  U "
        f"{r['mean_spring_energy_J']:.3f} J{inf}"
    )
