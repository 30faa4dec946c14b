"""The ``tensegrity-sim`` command line."""

from __future__ import annotations

import argparse
import sys

import numpy as np

from tensegrity_sim.errors import TensegrityError
from tensegrity_sim.params import Params, load_params

__all__ = ["main"]


def _params(path: str | None) -> Params:
    return load_params(path) if path else Params()


def cmd_model(args: argparse.Namespace) -> int:
    from tensegrity_sim.mjcf import write_models

    for f in write_models(args.out, _params(args.params)):
        print(f"wrote {f}")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    from tensegrity_sim.validate import BOUNDS, validate

    p = _params(args.params)
    r = validate(p, samples=args.samples, seed=args.seed, progress=not args.quiet)
    ok = np.isfinite(r.position_error)
    print(
        f"static validation: {len(r.q)} samples, seed {args.seed}, "
        f"params {args.params or 'Table 1'}"
    )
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
        print(f"  min cable tension {r.min_cable_tension.min():.4f} N (must be > 0)")
    print(f"  failures (warnings, flips): {len(r.failures)}")
    for f in r.failures[:10]:
        print(f"    {f}")
    passed = r.passed()
    print("PASS" if passed else "FAIL")
    return 0 if passed else 1


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command."""
    ap = argparse.ArgumentParser(
        prog="tensegrity-sim",
        description="Testbed for the redundant tensegrity manipulator of Begey et al. (ARK 2021).",
    )
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("model", help="generate models/tensegrity.xml and models/scene.xml")
    p.add_argument("--params", metavar="FILE", help="robot parameters (TOML); Table 1 if omitted")
    p.add_argument("--out", metavar="DIR", default="models", help="output folder (default: models)")
    p.set_defaults(func=cmd_model)

    p = sub.add_parser("validate", help="settled MuJoCo poses vs the analytic forward model")
    p.add_argument("--samples", type=int, default=100, help="random configurations (default 100)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--params", metavar="FILE", help="robot parameters (TOML); Table 1 if omitted")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_validate)
    return ap


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except TensegrityError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
