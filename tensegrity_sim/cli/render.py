"""``tensegrity-sim render``: a video (MP4 or GIF) of a run folder, a scenario or a comparison."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from tensegrity_sim.cli import common

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``render`` sub-command (func = ``run``)."""
    p = subparsers.add_parser(
        "render",
        help="video (MP4 or GIF) of a run folder, a scenario, or a comparison",
        description=(
            "Replay a run folder as a video; a scenario TOML is run first (run folder "
            "results/<name>); --compare DIR puts the variants' runs side by side. Defaults, "
            "chosen for a video a person watches to the end: the whole run in about 20 s "
            "(--speed auto; the paper's 120 s run at x6, the tool moving 30 mm/s on screen), "
            "30 frames/s, 720 pixels high (captions legible, a two-run comparison 1920x720), "
            "frames rendered by one process per core (the paper comparison: 602 frames, "
            "about 2 minutes of CPU, shared by the cores)."
        ),
    )
    p.add_argument(
        "source",
        metavar="SCENARIO_OR_RUN_DIR",
        nargs="?",
        help="a run folder, or a scenario TOML to run first (optional with --compare)",
    )
    common.add_out(p, "video file, .mp4 or .gif (default: <run_dir>/video.mp4, <DIR>/compare.mp4)",
            metavar="FILE")  # fmt: skip
    p.add_argument("--fps", type=common.float_option(0.0, 240.0),
                   help="frames per second, at most 240 (default 30; GIF 10)")  # fmt: skip
    p.add_argument("--size", metavar="WxH", help="frame size per run (default 1280x720; "
                   "compare 960x720 per panel; GIF 640x360), at most 1920x1080")  # fmt: skip
    p.add_argument("--speed", type=_speed, default=None, metavar="X|auto",
                   help="simulated seconds per video second (default auto: the whole run in "
                   "about 20 s, a whole number >= 1)")  # fmt: skip
    p.add_argument("--camera", default="front",
                   help="camera: front (default), close, or fit (framed to the run)")  # fmt: skip
    p.add_argument("--gif", action="store_true", help="write a looping GIF (for slides)")
    p.add_argument("--compare", metavar="DIR", help="a compare folder: runs side by side")
    common.add_jobs(p, "rendering processes (the frames are the same; by default at most one "
                    "per 60 frames)")  # fmt: skip
    common.add_set(p)
    p.add_argument("--shadows", action="store_true", help="shadows and reflections (slower)")
    common.add_quiet(p)
    p.set_defaults(func=run)
    return p


def _speed(text: str) -> float | None:
    """``--speed``: a number in (0, 1e6], or ``auto`` (None: ``render.auto_speed``)."""
    if text.strip().lower() == "auto":
        return None
    try:
        return common.float_option(0.0, 1e6)(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: allowed a number in (0, 1e6], or auto"
        ) from None


def run(args: argparse.Namespace) -> int:
    """Render what ``source`` or ``--compare`` names; returns 0 (errors raise RenderError)."""
    from tensegrity_sim.render import (
        RenderError,
        parse_size,
        render_compare,
        render_run,
        render_scenario,
    )

    size = parse_size(args.size) if getattr(args, "size", None) else None
    progress = False if getattr(args, "quiet", False) else None
    opts = {
        "fps": args.fps,
        "size": size,
        "speed": args.speed,
        "camera": args.camera,
        "progress": progress,
        "gif": args.gif,
        "shadows": getattr(args, "shadows", False),
        "workers": getattr(args, "jobs", None),
    }
    sets = getattr(args, "set", None)
    t0 = time.perf_counter()
    if args.compare:
        if args.source:
            raise RenderError(f"give --compare {args.compare} or {args.source}, not both")
        out = render_compare(args.compare, args.out, **opts)
    elif not args.source:
        raise RenderError("render: give a run folder, a scenario TOML, or --compare DIR")
    else:
        src = Path(args.source)
        if src.is_dir():
            if sets:
                raise RenderError("--set applies to a scenario TOML, not to a finished run")
            if not (src / "states.npy").exists() and any(
                (c / "states.npy").exists() for c in src.iterdir() if c.is_dir()
            ):
                out = render_compare(src, args.out, **opts)  # a compare folder
            else:
                out = render_run(src, args.out, **opts)
        elif src.is_file():
            out = render_scenario(src, args.out, overrides=common.overrides(sets), **opts)
        else:
            raise RenderError(f"{src}: no such run folder or scenario file")
    print(f"wrote {out} ({time.perf_counter() - t0:.1f} s)")
    return 0
