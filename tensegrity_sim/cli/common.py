"""What the sub-commands share: their common options and option groups (declared once here),
loading the scenario or parameters they name, the (R0, phi) grid of the maps, and the start,
progress and exit code of a batch."""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from controllers.errors import ConfigError
from controllers.model.params import Params
from controllers.model.robotfile import load_robot
from controllers.model.stack import Robot

if TYPE_CHECKING:
    import numpy as np

    from tensegrity_sim.config.scenario import Scenario
    from tensegrity_sim.runs.batch import BatchResult, Point

__all__ = [
    "MAX_JOBS",
    "UsageError",
    "add_batch_options",
    "add_jobs",
    "add_out",
    "add_params",
    "add_physics",
    "add_pose_grid",
    "add_quiet",
    "add_scenario",
    "add_set",
    "batch_events",
    "batch_exit",
    "default_scenario",
    "float_option",
    "int_option",
    "load_params_arg",
    "load_scenario_arg",
    "out_dir",
    "overrides",
    "pose_grid",
    "run_batch",
    "scenario_overrides",
    "scenario_path",
]

MAX_JOBS = 256
"""Most worker processes ``--jobs`` may ask for (more is a fork bomb, not a speed-up)."""


class UsageError(ConfigError):
    """A command-line option is malformed or out of range (the package error, exit 2)."""


def int_option(lo: int, hi: int) -> Callable[[str], int]:
    """An argparse ``type``: an integer in [lo, hi] (the message says so)."""

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            v = None
        if v is None or not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{text!r}: allowed an integer in [{lo}, {hi}]")
        return v

    parse.__name__ = "integer"
    return parse


def float_option(
    lo: float = -math.inf, hi: float = math.inf, unit: str = ""
) -> Callable[[str], float]:
    """An argparse ``type``: a finite number in [lo, hi] (no nan, no inf)."""

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        if not (math.isfinite(v) and lo <= v <= hi):
            raise argparse.ArgumentTypeError(
                f"{text!r}: allowed a finite number in [{lo:g}, {hi:g}]{' ' + unit if unit else ''}"
            )
        return v

    parse.__name__ = "number"
    return parse


def add_scenario(p: argparse.ArgumentParser, help: str = "scenario TOML", **kw: Any) -> None:
    """The positional SCENARIO (a TOML file, or a run folder where the help says so)."""
    p.add_argument("scenario", metavar="SCENARIO", help=help, **kw)


def add_set(p: argparse.ArgumentParser) -> None:
    """``--set KEY=VALUE`` (repeatable): a dotted scenario key overridden before validation;
    ``--physics NAME``: a named physics setting's keys, under the ``--set`` ones."""
    p.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a dotted scenario key, e.g. --set controller.k=0 (repeatable)",
    )
    add_physics(p, "the scenario's physics (step, integrator...) replaced by a named setting")


def add_physics(p: argparse.ArgumentParser, what: str, default: str | None = None) -> None:
    """``--physics NAME``: a named physics setting (``tensegrity_sim.config.physics.NAMED``),
    checked when used (an unknown name is one line, exit 2)."""
    from tensegrity_sim.config.physics import NAMED

    names = ", ".join(NAMED)
    tail = f"; default {default}" if default else ""
    p.add_argument("--physics", metavar="NAME", default=default,
                   help=f"{what}: {names} (docs/integration.md{tail})")  # fmt: skip


def add_out(p: argparse.ArgumentParser, help: str, metavar: str = "DIR", **kw: Any) -> None:
    """``--out``: where the command writes (the help names the default)."""
    p.add_argument("--out", metavar=metavar, help=help, **kw)


def add_jobs(p: argparse.ArgumentParser, what: str = "worker processes") -> None:
    """``--jobs N``: worker processes, 1 to ``MAX_JOBS`` (None: one per core)."""
    p.add_argument("--jobs", type=int_option(1, MAX_JOBS),
                   help=f"{what}, 1 to {MAX_JOBS} (default one per core)")  # fmt: skip


def add_params(p: argparse.ArgumentParser) -> None:
    """``--params FILE``: robot parameters or a robot file (TOML); Table 1 if omitted."""
    p.add_argument("--params", metavar="FILE", help="robot parameters or a robot file of "
                   "[[stage]] tables (TOML); Table 1 if omitted")  # fmt: skip


def add_quiet(p: argparse.ArgumentParser, help: str = "no progress bar") -> None:
    """``--quiet``: no progress bar (or less output, as the help says)."""
    p.add_argument("--quiet", action="store_true", help=help)


def add_batch_options(p: argparse.ArgumentParser, out_help: str) -> None:
    """What every batch command takes: ``--out``, ``--jobs``, ``--set``, ``--quiet``."""
    add_out(p, out_help)
    add_jobs(p)
    add_set(p)
    add_quiet(p, "less output")


def add_pose_grid(
    p: argparse.ArgumentParser,
    n_max: int,
    n: tuple[int, int],
    R0_range: tuple[float, float],
    phi_range: tuple[float, float],
) -> None:
    """The (R0, phi) grid of a map about the RCM: ``--n-R0``, ``--n-phi`` (2 to ``n_max``
    each; defaults ``n``), ``--R0-range MIN MAX`` [mm] and ``--phi-range MIN MAX`` [deg]."""
    for flag, default in zip(("--n-R0", "--n-phi"), n, strict=True):
        what = f"grid points over {flag.removeprefix('--n-')}"
        p.add_argument(flag, type=int_option(2, n_max), default=default,
                       help=f"{what}, 2 to {n_max} (default {default})")  # fmt: skip
    ranges = (("--R0-range", 0.0, 1e4, "mm", R0_range),
              ("--phi-range", -180.0, 180.0, "deg", phi_range))  # fmt: skip
    for flag, lo, hi, unit, (a, b) in ranges:
        what = f"{flag.removeprefix('--').removesuffix('-range')} range [{unit}]"
        p.add_argument(flag, type=float_option(lo, hi, unit), nargs=2, metavar=("MIN", "MAX"),
                       default=(a, b), help=f"{what} (default {a:g} {b:g})")  # fmt: skip


def pose_grid(args: argparse.Namespace) -> tuple[np.ndarray, np.ndarray]:
    """The grid of ``add_pose_grid``'s options: R0 [m], shape (n_R0,), and phi [rad], shape
    (n_phi,).

    Raises:
        ConfigError: a range is not MIN < MAX, or R0's MIN is not > 0.
    """
    import numpy as np

    for name, (lo, hi) in (("--R0-range", args.R0_range), ("--phi-range", args.phi_range)):
        if not lo < hi or (name == "--R0-range" and lo <= 0):
            raise ConfigError(f"{name} {lo:g} {hi:g}: allowed MIN < MAX (R0 > 0)")
    return (np.linspace(*args.R0_range, args.n_R0) * 1e-3,
            np.radians(np.linspace(*args.phi_range, args.n_phi)))  # fmt: skip


def load_params_arg(path: str | None) -> Robot:
    """The robot of ``--params`` (Table 1 when not given): a parameter file (``[params]``) or
    a robot file (``[[stage]]``: a stack, or the paper's ``Params`` for one of its form)."""
    return load_robot(path) if path else Params()


def default_scenario() -> str:
    """scenarios/paper_fig3.toml: in the working directory if there, else in this checkout."""
    local = Path("scenarios/paper_fig3.toml")
    if local.exists():
        return str(local)
    return str(Path(__file__).resolve().parents[2] / "scenarios" / "paper_fig3.toml")


def out_dir(arg: str | None, default: Path) -> Path:
    """The output folder of ``--out`` (``default`` when not given), checked writable now.

    Raises:
        ConfigError: the folder is an existing file or cannot be created or written.
    """
    from tensegrity_sim.io.store import check_output_dir

    return check_output_dir(Path(arg) if arg else default, "--out" if arg else "output folder")


def scenario_path(arg: str) -> Path:
    """A scenario TOML as given, or a run folder's scenario.toml."""
    p = Path(arg)
    return p / "scenario.toml" if p.is_dir() else p


def overrides(items: list[str] | None) -> dict[str, Any]:
    """``--set`` items (KEY=VALUE) as dotted key -> parsed value."""
    from tensegrity_sim.config.scenario import parse_override

    return dict(parse_override(s) for s in items or [])


def scenario_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The overrides of ``--physics`` (a named setting's keys) and ``--set`` (which win)."""
    from tensegrity_sim.config.physics import named

    name = getattr(args, "physics", None)
    return (named(name) if name else {}) | overrides(args.set)


def load_scenario_arg(args: argparse.Namespace) -> Scenario:
    """The scenario of ``args.scenario`` with the overrides of ``--physics`` and ``--set``."""
    from tensegrity_sim.config.scenario import load_scenario

    return load_scenario(scenario_path(args.scenario), scenario_overrides(args))


def batch_events(quiet: bool) -> Callable[[str, str, dict | None], None]:
    """The ``on_event`` callback of ``batch.run_points``: one line per finished point."""

    def on_event(event: str, name: str, s: dict | None) -> None:
        if quiet:
            return
        if event == "skip":
            print(f"  {name}: already done (same scenario hash), kept", flush=True)
        elif event == "done":
            err = f" — {s.get('error')}" if s and s.get("error") else ""
            radius = s.get("mean_radius_error_mm") if s else None
            more = f", mean radius error {radius:.4f} mm" if radius is not None else ""
            print(f"  {name}: {s.get('status') if s else '?'}{more}{err}", flush=True)
            for w in (s or {}).get("warnings") or ():
                print(f"    warning: {w}", flush=True)
        elif event == "error":
            print(f"  {name}: ERROR {s['error'] if s else ''}", flush=True)

    return on_event


def run_batch(
    kind: str, base: Scenario, points: list[Point], out: Path, args: argparse.Namespace,
    what: str, how: str, **backend: Any,
) -> tuple[BatchResult, dict]:  # fmt: skip
    """Check the disk budget, print the batch's first line, run the points (``--jobs``,
    ``--quiet``) and write summary.json.

    Args:
        kind: "compare" or "sweep" (the line's first word, summary.json's kind).
        base: The scenario the points derive from.
        points: The batch's points, validated.
        out: The output folder, checked writable.
        args: The command's options (``jobs``, ``quiet``).
        what: What runs, e.g. "variants k0, k1e6".
        how: How, e.g. "2 workers".
        backend: More keywords for ``batch.run_points`` (backend, scheduler).

    Returns:
        The batch's result and its index (summary.json's content).
    """
    from tensegrity_sim.runs.batch import run_points, write_batch_index
    from tensegrity_sim.runs.runwriter import check_budget, size_text

    rows, need = check_budget([p.scenario for p in points], out)
    print(f"{kind} {base.name}: {what} -> {out} ({how}; {rows} rows, up to {size_text(need)})")
    events = _figures_early(batch_events(args.quiet), len(points), args.jobs or os.cpu_count() or 1)
    result = run_points(points, out, jobs=args.jobs, on_event=events, **backend)
    return result, write_batch_index(out, kind, base, points, result)


def _figures_early(on_event: Callable[[str, str, dict | None], None], points: int,
                   jobs: int) -> Callable[[str, str, dict | None], None]:  # fmt: skip
    """``on_event`` that also imports the figures' modules (matplotlib: ~0.5 s of CPU) when a
    point finishes with fewer points left than workers: a core is then free, and the figures
    follow the batch (docs/benchmarks.md, "Where a sweep's time goes")."""
    left = [points]

    def event(kind: str, name: str, s: dict | None) -> None:
        on_event(kind, name, s)
        left[0] -= 1
        if kind != "skip" and 0 < left[0] < jobs:
            import tensegrity_sim.runs.plots  # noqa: F401

    return event


def batch_exit(result: BatchResult) -> int:
    """Print the batch's wall time and what is missing, in error or failed; exit code 128 +
    the signal that stopped the batch (130 for Ctrl-C, 143 for SIGTERM) if any is missing,
    else 1 or 0."""
    print(f"batch wall time {result.wall_time:.1f} s")
    if result.missing:
        print(f"missing (interrupted; rerun the same command to do only these): "
              f"{', '.join(result.missing)}")  # fmt: skip
    if result.errors:
        print(f"errors: {', '.join(result.errors)}")
    from tensegrity_sim.runs.health import finished

    failed = [n for n, s in result.summaries.items() if not finished(s.get("status"))]
    if failed:
        print(f"failed runs: {', '.join(failed)}")
    warned = [n for n, s in result.summaries.items() if s.get("warnings")]
    if warned:
        print(f"runs with warnings (finished; see summary.md): {', '.join(warned)}")
    if result.missing:
        return 128 + (result.stopped_by or 2)
    return 1 if (result.errors or failed) else 0
