"""``tensegrity-sim validate``: the plant against the analytic models.

Static (default): settled MuJoCo poses against the analytic forward model. ``--dynamics``:
MuJoCo's linearisation and step responses against ``controllers.model.dynamics``. ``--gravity``:
settled poses under gravity, a payload and tool loads against ``controllers.model.equilibrium``.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from controllers.errors import ConfigError
from controllers.model.stack import Stack
from tensegrity_sim.cli import common

__all__ = ["DEFAULT_PHYSICS", "add_parser", "run"]

DEFAULT_PHYSICS = "standard"
"""The physics the validations run under unless ``--physics`` names another."""


def _options(args: argparse.Namespace):
    """The plant's options of ``--physics`` (an unknown name: ConfigError, exit 2)."""
    from tensegrity_sim.plant.mjcf import ModelOptions

    return ModelOptions.named(args.physics)


def _physics_line(args: argparse.Namespace) -> str:
    o = _options(args)
    return f"  physics {args.physics}: {o.integrator}, step {o.timestep * 1e3:g} ms"


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``validate`` sub-command (func = ``run``)."""
    p = subparsers.add_parser("validate", help="settled MuJoCo poses vs the analytic forward model")
    p.add_argument(
        "--dynamics",
        action="store_true",
        help="instead: MuJoCo's linearisation and step responses vs controllers.model.dynamics",
    )
    p.add_argument(
        "--gravity",
        action="store_true",
        help="instead: settled poses under gravity and loads vs controllers.model.equilibrium",
    )
    p.add_argument(
        "--samples",
        type=common.int_option(1, 100_000),
        help="random configurations, 1 to 100000 (default 100; 30 with --dynamics, 50 with "
        "--gravity)",
    )
    p.add_argument("--payload", type=common.float_option(0.0, 10.0, "kg"), default=0.0,
                   help="--gravity: mass at O_m [kg]")  # fmt: skip
    p.add_argument(
        "--gravity-direction",
        type=common.float_option(-4 * math.pi, 4 * math.pi, "rad"),
        default=-math.pi / 2,
        help="--gravity: direction of gravity in the plane [rad from +x] (default -pi/2)",
    )
    p.add_argument(
        "--force", type=common.float_option(-1e4, 1e4, "N"), nargs=2, default=(0.0, 0.0),
        metavar=("FX", "FY"),
        help="--gravity: constant force at O_m [N]",
    )  # fmt: skip
    p.add_argument("--torque", type=common.float_option(-1e3, 1e3, "N m"), default=0.0,
                   help="--gravity: torque [N m]")  # fmt: skip
    p.add_argument(
        "--tissue", type=common.float_option(0.0, 1e7), nargs=2, default=(0.0, 0.0),
        metavar=("K", "C"),
        help="--gravity: tissue spring [N/m] and damper [N s/m] beside each sample's tool axis",
    )  # fmt: skip
    p.add_argument("--out", metavar="REPORT.json", help="write the report (--dynamics only)")
    p.add_argument("--seed", type=common.int_option(0, 2**63 - 1), default=0,
                   help="random seed >= 0 (default 0)")  # fmt: skip
    common.add_params(p)
    common.add_physics(p, "the plant's physics", default=DEFAULT_PHYSICS)
    common.add_quiet(p)
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Validate and print the errors against their bounds; exit code 0 (PASS) or 1 (FAIL)."""
    from tensegrity_sim.analyses.validate import BOUNDS, validate

    if args.dynamics and args.gravity:
        raise ConfigError("validate: --dynamics and --gravity exclude each other")
    if args.dynamics:
        return _run_dynamics(args)
    if args.gravity:
        return _run_gravity(args)
    if args.out:
        raise ConfigError("validate --out: only with --dynamics")
    p = common.load_params_arg(args.params)
    samples = 100 if args.samples is None else args.samples
    options = _options(args)
    r = validate(p, samples=samples, seed=args.seed, options=options, progress=not args.quiet)
    ok = np.isfinite(r.position_error)
    what = f" ({p.label()})" if isinstance(p, Stack) else ""
    print(
        f"static validation: {len(r.q)} samples, seed {args.seed}, "
        f"params {args.params or 'Table 1'}{what}"
    )
    print(_physics_line(args))
    if ok.any():
        print(
            f"  position error  max {r.position_error[ok].max() * 1e3:.6f} mm   "
            f"mean {r.position_error[ok].mean() * 1e3:.6f} mm   "
            f"(bound {BOUNDS['position_m'] * 1e3:g} mm)"
        )
        print(
            f"  angle error     max {np.degrees(r.angle_error[ok].max()):.7f} deg  "
            f"mean {np.degrees(r.angle_error[ok].mean()):.7f} deg  "
            f"(bound {np.degrees(BOUNDS['angle_rad']):g} deg)"
        )
        print(
            f"  actuator tracking |measured - commanded|  max "
            f"{r.tracking_error[ok].max() * 1e3:.4f} mm  mean "
            f"{r.tracking_error[ok].mean() * 1e3:.4f} mm (servo compliance)"
        )
        cab = r.min_cable_tension.min()
        print(f"  min cable tension {cab:.4f} N (must be > 0)" if np.isfinite(cab) else
              "  min cable tension: no cables (a stack of bar crosses)")  # fmt: skip
    print(f"  failures (warnings, flips): {len(r.failures)}")
    for f in r.failures[:10]:
        print(f"    {f}")
    passed = r.passed()
    print("PASS" if passed else "FAIL")
    return 0 if passed else 1


def _run_dynamics(args: argparse.Namespace) -> int:
    """The dynamic validation; writes the JSON report with --out; exit 0 (PASS) or 1."""
    from tensegrity_sim.analyses.validate_dynamics import format_report, validate_dynamics
    from tensegrity_sim.io.store import atomic_write_json, check_output_file

    samples = 30 if args.samples is None else args.samples
    params = common.load_params_arg(args.params)
    if args.out:
        check_output_file(args.out)  # before the work, not after it
    options = _options(args)
    r = validate_dynamics(params, samples, args.seed, options, progress=not args.quiet)
    print(_physics_line(args).strip())
    print(format_report(r, args.params or "Table 1"))
    if args.out:
        atomic_write_json(args.out, r.to_json())
        print(f"wrote {args.out}")
    return 0 if r.passed() else 1


def _run_gravity(args: argparse.Namespace) -> int:
    """The validation under gravity and loads; exit 0 (PASS) or 1 (a bound missed)."""
    from controllers.model.loads import Load, gravity_vector
    from tensegrity_sim.analyses.validate_gravity import format_report, validate_gravity

    if args.out:
        raise ConfigError("validate --out: only with --dynamics")
    robot = common.load_params_arg(args.params)
    if not (math.isfinite(args.payload) and 0.0 <= args.payload <= 10.0):
        raise ConfigError(f"validate --payload {args.payload}: allowed 0 to 10 kg")
    load = Load(
        gravity=gravity_vector(args.gravity_direction),
        force=tuple(args.force),
        torque=args.torque,
        tissue_stiffness=args.tissue[0],
        tissue_damping=args.tissue[1],
    )
    samples = 50 if args.samples is None else args.samples
    options = _options(args)
    r = validate_gravity(
        robot, samples, args.seed, args.payload, load,
        options, progress=not args.quiet,
    )  # fmt: skip
    print(_physics_line(args).strip())
    print(format_report(r, args.params or "Table 1", args.payload, load))
    return 0 if r.passed() else 1
