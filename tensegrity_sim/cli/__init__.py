"""The ``tensegrity-sim`` command line: one module per sub-command, ``main`` here.

Each sub-command module has ``add_parser(subparsers)`` (its options; the ``func`` default is its
``run(args) -> exit code``) and imports what it runs only when it runs, so ``--help`` is fast.
Options several commands share (``--set``, ``--out``, ``--jobs``, ``--params``, ``--quiet``,
SCENARIO) are declared once, in ``tensegrity_sim.cli.common``.

What reaches the user is one line on stderr, never a Python traceback: the package error
(``TensegrityError``, bad input or option, exit 2), an interruption (Ctrl-C, SIGTERM or SIGHUP:
what finished is kept, exit 128 + signal), the system refusing a write (disk full, exit 74), or
for a bug an "internal error" line naming the file the full trace was written to (exit 70;
``TENSEGRITY_SIM_TRACEBACK=1`` re-raises instead).
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import os
import signal
import sys
import tempfile
import threading
import traceback
from collections.abc import Iterator
from pathlib import Path

from controllers.errors import TensegrityError
from tensegrity_sim.cli import (
    bench,
    compare,
    compliance,
    model,
    physics_study,
    render,
    run,
    study,
    sweep,
    validate,
    workspace,
)
from tensegrity_sim.cli.common import UsageError

__all__ = ["COMMANDS", "EXIT_INTERNAL", "EXIT_OS", "Terminated", "build_parser", "main"]

EXIT_INTERNAL = 70
"""Exit code of an internal error (a bug): sysexits' EX_SOFTWARE."""
EXIT_OS = 74
"""Exit code when the system refuses a read or write (disk full, I/O error): EX_IOERR."""
_TRACE_ENV = "TENSEGRITY_SIM_TRACEBACK"

COMMANDS = (model, validate, run, compare, sweep, bench, render, workspace, compliance, study,
            physics_study)  # fmt: skip
"""The sub-command modules, in the order ``--help`` lists them."""


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, handled as Ctrl-C is (what finished is kept), with its number."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class _Parser(argparse.ArgumentParser):
    """argparse whose usage errors are the package error (one line, exit 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {message} (see {self.prog} --help)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command."""
    ap = _Parser(
        prog="tensegrity-sim",
        description="Testbed for the redundant tensegrity manipulator of Begey et al. (ARK 2021).",
    )
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit code.

    0 success, 1 a run or check failed, 2 a TensegrityError (bad input, before any simulation),
    130 Ctrl-C, 128 + n for signal n (SIGTERM 143, SIGHUP 129), 141 stdout closed by its
    reader, 74 the system refused a write (disk full), 70 an internal error.
    """
    try:
        try:
            return _main(argv)
        finally:  # SystemExit (--help) included
            # Flushed here: at interpreter exit a closed pipe can only be reported as
            # "Exception ignored ... BrokenPipeError" with exit 120 (buffered stdout).
            sys.stdout.flush()
    except BrokenPipeError:
        return _reader_left()


def _reader_left() -> int:
    """stdout's reader has gone (``... | head``): point stdout at devnull, so that what is
    still buffered is dropped quietly at exit; 141 = 128 + SIGPIPE, as a shell reports it."""
    with contextlib.suppress(OSError):
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 141


def _main(argv: list[str] | None) -> int:
    """``main`` without the final flush: the command's exit code."""
    try:
        with _signals_as_interrupts():
            args = build_parser().parse_args(argv)
            return int(args.func(args) or 0)
    except TensegrityError as e:
        print(f"error: {_one_line(str(e))}", file=sys.stderr)
        return 2
    except Terminated as e:
        print(f"interrupted ({e})", file=sys.stderr)
        return 128 + e.signum
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `tensegrity-sim sweep ... | head`: the reader left
        return _reader_left()
    except OSError as e:  # the system refused (disk full, quota, I/O error): not a bug
        what = f"{e.filename}: " if e.filename else ""
        print(f"error: {what}{e.strerror or e} (the system refused a read or write)",
              file=sys.stderr)  # fmt: skip
        return EXIT_OS
    except Exception as e:
        if os.environ.get(_TRACE_ENV):
            raise
        where = _write_trace(argv)
        print(f"internal error (a bug, please report it): {type(e).__name__}: "
              f"{_one_line(str(e))[:300]}; {where}", file=sys.stderr)  # fmt: skip
        return EXIT_INTERNAL


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _write_trace(argv: list[str] | None) -> str:
    """Write the current exception's trace to a file; the phrase naming it for the message."""
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    path = Path(tempfile.gettempdir()) / f"tensegrity-sim-{stamp}-{os.getpid()}.trace.txt"
    cmd = " ".join(sys.argv[:1] + (sys.argv[1:] if argv is None else list(argv)))
    try:
        path.write_text(f"command: {cmd}\n\n{traceback.format_exc()}", encoding="utf-8")
    except OSError as e:
        return f"the full trace could not be written to {path} ({e.strerror or e})"
    return f"full trace in {path}"


@contextlib.contextmanager
def _signals_as_interrupts() -> Iterator[None]:
    """SIGTERM and SIGHUP raise ``Terminated`` (a KeyboardInterrupt) for as long as a command
    runs, so that they stop it as Ctrl-C does; the previous handlers are restored after."""
    if threading.current_thread() is not threading.main_thread():
        yield  # signal handlers can only be set from the main thread
        return

    def handler(signum: int, _frame: object) -> None:
        raise Terminated(signum)

    sigs = [s for s in (signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None]
    old = {s: signal.signal(s, handler) for s in sigs}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)
