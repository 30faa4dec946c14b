"""The project's one set of value validators (parameters, scenario sections, law and cost settings).

Every validator takes the value, its dotted ``key`` (e.g. ``"controller.k"``) and ``where``
(the file, or "" for values built in code), returns the value normalised (ints to floats,
arrays to tuples) and raises ``ConfigError`` with one message shape:

* type: ``FILE: KEY = VALUE: expected a number, got str (allowed: ...)``
* range: ``FILE: KEY = VALUE is out of range: allowed a finite value in [lo, hi] UNIT``
* choice: ``FILE: KEY = VALUE is not one of the choices: allowed one of 'a', 'b'``
* missing / unknown: ``FILE: KEY is missing: allowed ...``, ``FILE: KEY: unknown key; valid
  keys: ...``

NaN and +-inf are rejected wherever a number is expected (every bound is a bound on finite
values: ``[0, inf]`` reads "any finite value >= 0").
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from controllers.errors import ConfigError

__all__ = [
    "TableReader",
    "boolean",
    "choice",
    "fail",
    "integer",
    "missing",
    "nonnegative",
    "positive",
    "range_text",
    "real",
    "string",
    "type_error",
    "unknown_key",
    "vector",
]

_INF = math.inf


def _prefix(where: str) -> str:
    return f"{where}: " if where else ""


def fail(key: str, value: Any, allowed: str, where: str = "") -> ConfigError:
    """The range error: ``FILE: KEY = VALUE is out of range: allowed ALLOWED``."""
    return ConfigError(f"{_prefix(where)}{key} = {value!r} is out of range: allowed {allowed}")


def type_error(
    key: str, value: Any, expected: str, where: str = "", allowed: str = ""
) -> ConfigError:
    """The type error: ``FILE: KEY = VALUE: expected EXPECTED, got TYPE (allowed: ALLOWED)``."""
    tail = f" (allowed: {allowed})" if allowed else ""
    return ConfigError(
        f"{_prefix(where)}{key} = {value!r}: expected {expected}, got {type(value).__name__}{tail}"
    )


def missing(key: str, allowed: str, where: str = "") -> ConfigError:
    """A required key is absent: ``FILE: KEY is missing: allowed ALLOWED``."""
    return ConfigError(f"{_prefix(where)}{key} is missing: allowed {allowed}")


def unknown_key(key: str, valid: Iterable[str], where: str = "") -> ConfigError:
    """``FILE: KEY: unknown key; valid keys: A, B, C``."""
    listed = ", ".join(valid) or "(none)"
    return ConfigError(f"{_prefix(where)}{key}: unknown key; valid keys: {listed}")


def _is_number(v: Any) -> bool:
    return isinstance(v, numbers.Real) and not isinstance(v, bool | np.bool_)


def range_text(
    lo: float = -_INF,
    hi: float = _INF,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
) -> str:
    """What a real validator allows, e.g. ``a finite value in (0, 1] m/s``.

    One-sided ranges read ``a finite value > 0 m, i.e. in (0, inf]``.
    """
    u = f" {unit}" if unit else ""
    interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if lo > -_INF and hi < _INF:
        return f"a finite value in {interval}{u}"
    if lo > -_INF:
        return f"a finite value {'>' if lo_open else '>='} {lo:g}{u}, i.e. in {interval}"
    if hi < _INF:
        return f"a finite value {'<' if hi_open else '<='} {hi:g}{u}, i.e. in {interval}"
    return f"a finite value{u}"


def _in_range(v: float, lo: float, hi: float, lo_open: bool, hi_open: bool) -> bool:
    if not math.isfinite(v) or v < lo or v > hi:
        return False
    return not ((lo_open and v == lo) or (hi_open and v == hi))


def real(
    value: Any,
    key: str,
    where: str = "",
    *,
    lo: float = -_INF,
    hi: float = _INF,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
) -> float:
    """A finite real number in the range (bool is not a number); returned as float."""
    allowed = range_text(lo, hi, lo_open, hi_open, unit)
    if not _is_number(value):
        raise type_error(key, value, "a number", where, allowed)
    v = float(value)
    if not _in_range(v, lo, hi, lo_open, hi_open):
        raise fail(key, value, allowed, where)
    return v


def positive(value: Any, key: str, where: str = "", unit: str = "") -> float:
    """A finite number > 0."""
    return real(value, key, where, lo=0.0, lo_open=True, unit=unit)


def nonnegative(value: Any, key: str, where: str = "", unit: str = "") -> float:
    """A finite number >= 0."""
    return real(value, key, where, lo=0.0, unit=unit)


def integer(
    value: Any, key: str, where: str = "", *, lo: int | None = None, hi: int | None = None
) -> int:
    """An integer (not a bool, not a float with an integral value) in [lo, hi]."""
    if lo is not None and hi is not None:
        allowed = f"an integer in [{lo}, {hi}]"
    elif lo is not None:
        allowed = f"an integer >= {lo}"
    elif hi is not None:
        allowed = f"an integer <= {hi}"
    else:
        allowed = "an integer"
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        raise type_error(key, value, "an integer", where, allowed)
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise fail(key, value, allowed, where)
    return v


def boolean(value: Any, key: str, where: str = "") -> bool:
    """true or false (numpy booleans too; 0 and 1 are not booleans)."""
    if not isinstance(value, bool | np.bool_):
        raise type_error(key, value, "true or false", where)
    return bool(value)


def string(value: Any, key: str, where: str = "") -> str:
    """A string."""
    if not isinstance(value, str):
        raise type_error(key, value, "a string", where)
    return value


def choice(value: Any, key: str, choices: Iterable[str], where: str = "") -> str:
    """One of the given names."""
    names = tuple(choices)
    if not isinstance(value, str) or value not in names:
        listed = ", ".join(repr(c) for c in names)
        raise ConfigError(
            f"{_prefix(where)}{key} = {value!r} is not one of the choices: allowed one of {listed}"
        )
    return value


def vector(
    value: Any,
    key: str,
    n: int,
    where: str = "",
    *,
    lo: float = -_INF,
    hi: float = _INF,
    lo_open: bool = False,
    hi_open: bool = False,
    unit: str = "",
    scalar: bool = False,
) -> tuple[float, ...]:
    """n finite numbers, each in the range; with ``scalar`` one number stands for all n."""
    each = range_text(lo, hi, lo_open, hi_open, unit).removeprefix("a finite value")
    allowed = f"an array of {n} finite values{each}" + (" (or one for all)" if scalar else "")
    if scalar and _is_number(value):
        value_list: Sequence[Any] = [value] * n
    elif isinstance(value, list | tuple) or (isinstance(value, np.ndarray) and value.ndim == 1):
        # (np.ndim of a ragged list raises: a list's items are checked one by one below)
        value_list = list(value)
    else:
        raise type_error(key, value, f"an array of {n} numbers", where, allowed)
    if len(value_list) != n or not all(_is_number(x) for x in value_list):
        raise fail(key, value, allowed, where)
    out = tuple(float(x) for x in value_list)
    if not all(_in_range(x, lo, hi, lo_open, hi_open) for x in out):
        raise fail(key, value, allowed, where)
    return out


class TableReader:
    """Reads one table with typed getters that name file, key and allowed values.

    Args:
        data: The table.
        section: Its dotted name ("" for the top level), prefixed to every key in messages.
        where: The file, for messages.

    Raises:
        ConfigError: if data is not a table (and from the getters, on a bad value).
    """

    def __init__(self, data: Mapping[str, Any], section: str, where: str) -> None:
        if not isinstance(data, Mapping):
            raise ConfigError(f"{where}: [{section}] must be a table, got {data!r}")
        self.data, self.section, self.where = dict(data), section, where
        self.used: set[str] = set()

    def _key(self, k: str) -> str:
        return f"{self.section}.{k}" if self.section else k

    def fail(self, k: str, v: Any, allowed: str) -> ConfigError:
        return fail(self._key(k), v, allowed, self.where)

    def get(self, k: str, default: Any) -> Any:
        self.used.add(k)
        return self.data.get(k, default)

    def number(self, k: str, default: float | None, lo: float = -math.inf,
               hi: float = math.inf, lo_open: bool = False, unit: str = "") -> float:  # fmt: skip
        """A finite number in [lo, hi] (or (lo, hi]); default None makes the key required."""
        v = self.get(k, default)
        if v is None:
            allowed = range_text(lo, hi, lo_open, unit=unit)
            raise missing(self._key(k), allowed, self.where)
        return real(v, self._key(k), self.where, lo=lo, hi=hi, lo_open=lo_open, unit=unit)

    def boolean(self, k: str, default: bool) -> bool:
        return boolean(self.get(k, default), self._key(k), self.where)

    def choice(self, k: str, default: str, choices: tuple[str, ...]) -> str:
        return choice(self.get(k, default), self._key(k), choices, self.where)

    def string(self, k: str, default: str) -> str:
        return string(self.get(k, default), self._key(k), self.where)

    def vector(self, k: str, default: Any, n: int, unit: str = "") -> tuple[float, ...] | None:
        v = self.get(k, default)
        return None if v is None else vector(v, self._key(k), n, self.where, unit=unit)

    def done(self) -> None:
        extra = sorted(set(self.data) - self.used)
        if extra:
            raise unknown_key(self._key(extra[0]), sorted(self.used), self.where)
