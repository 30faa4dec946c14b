"""A small TOML writer for the project's own data (tables, scalars, arrays, arrays of tables).

Reading uses the standard library's ``tomllib``; the writer round-trips exactly what the
project writes (floats with ``repr`` precision).
"""

from __future__ import annotations

import math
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


def _scalar(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return '"' + "".join(_ESCAPES.get(c, c) for c in v) + '"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_scalar(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{_key(k)} = {_scalar(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


# A TOML basic string holds no control character but tab (and no lone surrogate in UTF-8).
_ESCAPES = {chr(i): f"\\u{i:04x}" for i in [*range(0x20), 0x7F] if i != 0x09}
_ESCAPES |= {"\\": "\\\\", '"': '\\"', "\n": "\\n"}


def _key(k: str) -> str:
    ok = k and all(c.isalnum() or c in "_-" for c in k)
    return k if ok else _scalar(k)


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list | tuple) and len(v) > 0 and all(isinstance(x, Mapping) for x in v)


def _emit(table: Mapping[str, Any], prefix: str, out: list[str]) -> None:
    for k, v in table.items():
        if not isinstance(v, Mapping) and not _is_table_array(v):
            out.append(f"{_key(k)} = {_scalar(v)}")
    for k, v in table.items():
        name = f"{prefix}.{_key(k)}" if prefix else _key(k)
        if isinstance(v, Mapping):
            out.append("")
            out.append(f"[{name}]")
            _emit(v, name, out)
        elif _is_table_array(v):
            for item in v:
                out.append("")
                out.append(f"[[{name}]]")
                _emit(item, name, out)


def dumps(data: Mapping[str, Any]) -> str:
    """Serialise a mapping as TOML text."""
    out: list[str] = []
    _emit(data, "", out)
    return "\n".join(out).lstrip("\n") + "\n"
