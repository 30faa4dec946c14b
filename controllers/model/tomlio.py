"""TOML in and out: the reader's checks (size, UTF-8, syntax: one clear message naming the
file) around the standard library's ``tomllib``; the writer is tomli-w.

tomli-w writes floats with ``repr`` precision (``nan`` and ``inf`` included), so what the
project writes reads back equal, value for value. Its layout (short arrays and arrays of tables
inline or one item a line) is its own and may change with its version; nothing reads the text
but ``tomllib``, and a scenario's hash is computed from the data, not from this text.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from controllers.errors import ConfigError

__all__ = ["MAX_BYTES", "dumps", "read_toml"]

MAX_BYTES = 4 * 2**20
"""Largest TOML input read [bytes] (the project's files are a few kB)."""


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """Parse a TOML file (data only), or raise ConfigError naming the file.

    Args:
        path: The file (UTF-8 text of at most ``MAX_BYTES``).
        what: What the file is, for the message ("scenario", "parameter").

    Raises:
        ConfigError: the file is missing, a folder, unreadable, too large, not UTF-8 text or
            not valid TOML (the message says which, and where).
    """
    path = Path(path)
    try:
        with path.open("rb") as f:
            raw = f.read(MAX_BYTES + 1)
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such {what} file") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a folder; expected a {what} file (TOML)") from None
    except OSError as e:
        raise ConfigError(f"{path}: cannot read the {what} file: {e.strerror or e}") from None
    if len(raw) > MAX_BYTES:
        raise ConfigError(f"{path}: larger than {MAX_BYTES // 2**20} MiB; a {what} file is "
                          "a short TOML text")  # fmt: skip
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(
            f"{path}: not UTF-8 text (byte 0x{raw[e.start]:02x} at offset {e.start}); a "
            f"{what} file is TOML, UTF-8 encoded"
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{path}: not valid TOML: {e}") from None
    except RecursionError:
        raise ConfigError(f"{path}: not valid TOML: arrays or tables nested too deeply") from None


def dumps(data: Mapping[str, Any]) -> str:
    """Serialise a mapping as TOML text (tomli-w).

    Args:
        data: Tables (any ``Mapping``), arrays (lists or tuples), strings, booleans, integers
            and floats.

    Raises:
        TypeError: a value TOML cannot hold (e.g. None, a numpy integer).
    """
    import tomli_w  # only writers need it: reading is the standard library's

    return tomli_w.dumps(_plain(data))


def _plain(v: Any) -> Any:
    """``v`` with every Mapping a dict (tomli-w writes dicts as tables, other mappings not)."""
    if isinstance(v, Mapping):
        return {k: _plain(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    return v
