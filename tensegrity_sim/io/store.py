"""Atomic file writes: a reader sees the old file or the whole new one, never half of it.

The bottom layer of the plant's side: everything that writes a file goes through here. Also
here: the up-front checks that an output folder or file can be written (made before any
simulation, so that no finished work is lost to a bad ``--out``), and the removal of the
temporary files an atomic write leaves behind when its process is killed.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

from controllers.errors import ConfigError

__all__ = [
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "check_output_dir",
    "check_output_file",
    "remove_stale_temps",
]

_TEMP_GLOB = ".*.tmp"  # what atomic_write_bytes names its temporary files


_UMASK = os.umask(0)
os.umask(_UMASK)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write data to path so that readers see the old file or the whole new one, never half."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the file normal permissions
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    """Atomic write of UTF-8 text."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | Path, obj: Any) -> None:
    """Atomic write of JSON (sorted keys, indented, NaN written as null is not allowed)."""
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n")


def check_output_dir(path: str | Path, option: str = "--out") -> Path:
    """Make sure ``path`` is (or can be made) a folder this process can write into.

    The folder is created if needed and a file is created and removed in it, so the check is
    the real thing (permissions, read-only file systems, a file in the way), not a guess.

    Args:
        path: The output folder.
        option: What named it, for the message (e.g. ``"--out"``).

    Raises:
        ConfigError: naming the option, the path and why it cannot be written.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{option} {path}: is an existing file; allowed: a folder (new or "
                          "existing) to write into")  # fmt: skip
    _probe(path, f"{option} {path}")
    return path


def check_output_file(path: str | Path, option: str = "--out") -> Path:
    """Make sure the file ``path`` can be written: not a folder, its folder writable.

    Raises:
        ConfigError: naming the option, the path and why it cannot be written.
    """
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{option} {path}: is an existing folder; allowed: a file name")
    _probe(path.parent, f"{option} {path}")
    return path


def _probe(folder: Path, label: str) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-check.", suffix=".tmp", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise ConfigError(f"{label}: cannot write in {folder} ({e.strerror or e}); allowed: "
                          "a folder this user can create and write into") from None  # fmt: skip


def remove_stale_temps(folder: str | Path) -> list[Path]:
    """Delete the temporary files of atomic writes that were killed before their rename.

    Only the caller knows no write is in progress in ``folder`` (e.g. a batch point about to
    run again); the files matched are the ``.<name>.<random>.tmp`` of ``atomic_write_bytes``.

    Returns:
        The files removed.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return []
    removed = [p for p in folder.glob(_TEMP_GLOB) if p.is_file()]
    for p in removed:
        p.unlink(missing_ok=True)
    return removed
