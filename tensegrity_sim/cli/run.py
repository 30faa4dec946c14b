"""``tensegrity-sim run``: a scenario's closed loop, written as a run folder."""

from __future__ import annotations

import argparse
from pathlib import Path

from tensegrity_sim.cli import common

__all__ = ["add_parser", "print_summary", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``run`` sub-command (func = ``run``)."""
    p = subparsers.add_parser("run", help="run a scenario's closed loop and write a run folder")
    common.add_scenario(p, "scenario TOML (or a run folder)")
    common.add_set(p)
    common.add_out(p, "output folder (default results/<name>)")
    p.add_argument(
        "--viewer",
        action="store_true",
        help="watch the run in MuJoCo's viewer window, paced at real time, with the "
        "reference path, trace and RCM (needs a display; the numbers are unchanged)",
    )
    p.add_argument(
        "--speed",
        type=float,
        metavar="X",
        help="with --viewer: simulated seconds per second (default 1, real time)",
    )
    common.add_quiet(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Simulate, write the run folder, print its summary; exit code 0 ok, 1 failed, 130."""
    from tensegrity_sim.runs.runwriter import check_budget, run_to_folder, size_text

    scenario = common.load_scenario_arg(args)
    _check_viewer(args)  # without a display: fails at once
    out = common.out_dir(args.out, Path("results") / scenario.name)  # checked before simulating
    rows, need = check_budget([scenario], out)
    viewer = _viewer(args, scenario)
    print(f"run {scenario.name} ({scenario.duration:.2f} s simulated, {rows} rows, up to "
          f"{size_text(need)}) -> {out}")  # fmt: skip
    try:
        summary = run_to_folder(scenario, out, progress=not args.quiet, on_tick=viewer)
    finally:
        if viewer is not None:
            viewer.close()
    print_summary(summary)
    print(f"wrote {out}/timeseries.csv, states.npy, summary.json, scenario.toml")
    return {"ok": 0, "warnings": 0, "failed": 1}.get(summary["status"], 130)


def _check_viewer(args: argparse.Namespace) -> None:
    """``--speed`` only with ``--viewer``; ``--viewer`` only with a display (ViewerError)."""
    speed = getattr(args, "speed", None)
    if not getattr(args, "viewer", False):
        if speed is not None:
            from controllers.errors import ConfigError

            raise ConfigError(f"--speed {speed:g} paces the live viewer: add --viewer")
        return
    from tensegrity_sim.render.live import check_display

    check_display()


def _viewer(args: argparse.Namespace, scenario):
    """The live viewer of ``--viewer`` (paced at ``--speed``; its window opens), or None."""
    if not getattr(args, "viewer", False):
        return None
    from tensegrity_sim.render.live import LiveViewer

    speed = getattr(args, "speed", None)
    return LiveViewer(scenario, 1.0 if speed is None else speed)


def print_summary(s: dict) -> None:
    """The headline figures of a run's summary.json (mm, degrees, N, s)."""
    sat = ", ".join(f"{100 * v:.2f} %" for v in s.get("saturation_fraction", []))
    print(f"  status            {s['status']}" + (f": {s['error']}" if s.get("error") else ""))
    for w in s.get("warnings") or ():
        print(f"  warning           {w}")
    if "mean_radius_error_mm" not in s:
        return
    print(
        f"  radius error      mean {s['mean_radius_error_mm']:.4f} mm   "
        f"max {s['max_radius_error_mm']:.4f} mm"
    )
    print(
        f"  angle error       mean {s['mean_angle_error_deg']:.4f} deg  "
        f"max {s['max_angle_error_deg']:.4f} deg"
    )
    print(f"  tool-axis error   mean {s['mean_axis_error_deg']:.4f} deg")
    from tensegrity_sim.runs.tables import actuator_names

    print(f"  saturation        {', '.join(actuator_names(s))}: {sat}")
    pull = round(s["min_cable_tension_N"], 3) + 0.0  # + 0.0: a slack cable is 0, not -0.000
    print(
        f"  min cable tension {pull:.3f} N;  spring-range violations "
        f"{100 * s['spring_range_violations']['any_fraction']:.2f} % of ticks"
    )
    print(
        f"  time              {s['sim_time_s']:.2f} s simulated in {s['wall_time_s']:.2f} s "
        f"(x{s['real_time_factor']:.1f} real time)"
    )
