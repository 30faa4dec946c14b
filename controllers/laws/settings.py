"""Settings of control laws and costs: frozen dataclasses that declare their own scenario keys.

A settings class is a frozen dataclass whose fields are declared with ``setting(default,
spec)``; the ``Setting`` spec says the key's type, allowed range, unit and meaning. The class
then knows how to read its keys from a scenario table (``from_mapping``: every key validated,
unknown keys listed), how to write them back (``to_dict``, TOML-ready) and how to describe
itself in figures (``label``) and videos (``caption``)::

    @dataclass(frozen=True)
    class MySettings(LawSettings):
        gain: float = setting(1.0, Setting.number(lo=0.0, unit="1/s", doc="my gain"))

        def label(self) -> str:
            return f"my law, gain = {self.gain:g}"

``controllers.laws.registry.register_law(name, controller_class, MySettings)`` makes it a law.
Validation goes through ``controllers.model.checks`` (one message shape everywhere). Numpy only.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Self

from controllers.errors import ConfigError
from controllers.model import checks

if TYPE_CHECKING:
    from controllers.model.params import Params

__all__ = ["CostSettings", "LawSettings", "Setting", "Settings", "setting"]

_META = "setting"
_INF = math.inf


@dataclass(frozen=True)
class Setting:
    """The spec of one scenario key: kind, allowed range or choices, unit and meaning.

    Build one with the constructors ``number``, ``integer``, ``boolean``, ``choice``,
    ``vector`` or ``custom``; ``check(value, key, where)`` validates and normalises a value.

    Attributes:
        kind: "number", "integer", "boolean", "choice", "vector" or "custom".
        lo: Lower bound (number, vector entries, integer).
        hi: Upper bound.
        lo_open: The lower bound is excluded.
        hi_open: The upper bound is excluded.
        n: Length of a vector.
        scalar: A vector may be given as one number for all entries.
        choices: The allowed names, or a function returning them (e.g. a registry's names).
        unit: Unit of the value, as printed, e.g. "m/s".
        doc: One line saying what the key does.
        func: For "custom": ``func(value, key, where) -> value`` validating the value.
        text: For "custom": what is allowed, as printed in error messages and docs.
    """

    kind: str
    lo: float = -_INF
    hi: float = _INF
    lo_open: bool = False
    hi_open: bool = False
    n: int = 0
    scalar: bool = False
    choices: tuple[str, ...] | Callable[[], Iterable[str]] = ()
    unit: str = ""
    doc: str = ""
    func: Callable[[Any, str, str], Any] | None = None
    text: str = ""

    # --- constructors ------------------------------------------------------------------------
    @classmethod
    def number(cls, *, lo: float = -_INF, hi: float = _INF, lo_open: bool = False,
               hi_open: bool = False, unit: str = "", doc: str = "") -> Setting:  # fmt: skip
        """A finite real number in [lo, hi] (brackets opened by ``lo_open``/``hi_open``)."""
        return cls("number", lo, hi, lo_open, hi_open, unit=unit, doc=doc)

    @classmethod
    def integer(cls, *, lo: int, hi: int, doc: str = "") -> Setting:
        """An integer in [lo, hi]."""
        return cls("integer", lo, hi, doc=doc)

    @classmethod
    def boolean(cls, *, doc: str = "") -> Setting:
        """true or false."""
        return cls("boolean", doc=doc)

    @classmethod
    def choice(cls, choices: tuple[str, ...] | Callable[[], Iterable[str]], *,
               doc: str = "") -> Setting:  # fmt: skip
        """One of some names (a tuple, or a function returning the current names)."""
        return cls("choice", choices=choices, doc=doc)

    @classmethod
    def vector(cls, n: int, *, lo: float = -_INF, hi: float = _INF, lo_open: bool = False,
               hi_open: bool = False, scalar: bool = False, unit: str = "",
               doc: str = "") -> Setting:  # fmt: skip
        """n finite numbers, each in the range (a tuple once validated)."""
        return cls("vector", lo, hi, lo_open, hi_open, n, scalar, unit=unit, doc=doc)

    @classmethod
    def custom(cls, func: Callable[[Any, str, str], Any], text: str, *, unit: str = "",
               doc: str = "") -> Setting:  # fmt: skip
        """Validated by ``func(value, key, where)``, which raises ``ConfigError`` (use
        ``controllers.model.checks``); ``text`` says what is allowed."""
        return cls("custom", unit=unit, doc=doc, func=func, text=text)

    # --- use --------------------------------------------------------------------------------
    def names(self) -> tuple[str, ...]:
        """The allowed names of a "choice" (evaluated now: a registry may have grown)."""
        return tuple(self.choices() if callable(self.choices) else self.choices)

    def allowed(self) -> str:
        """What is allowed, as in error messages, e.g. ``a finite value in [0, 0.05] m``."""
        k = self.kind
        if k == "number":
            return checks.range_text(self.lo, self.hi, self.lo_open, self.hi_open, self.unit)
        if k == "integer":
            return f"an integer in [{int(self.lo)}, {int(self.hi)}]"
        if k == "boolean":
            return "true or false"
        if k == "choice":
            return "one of " + ", ".join(repr(c) for c in self.names())
        if k == "vector":
            each = checks.range_text(self.lo, self.hi, self.lo_open, self.hi_open, self.unit)
            return f"an array of {self.n} finite values{each.removeprefix('a finite value')}"
        return self.text

    def check(self, value: Any, key: str, where: str = "") -> Any:
        """The value validated and normalised (ints to floats, arrays to tuples).

        Raises:
            ConfigError: naming ``where``, ``key``, the value and what is allowed.
        """
        k = self.kind
        rng = {"lo": self.lo, "hi": self.hi, "lo_open": self.lo_open, "hi_open": self.hi_open}
        if k == "number":
            return checks.real(value, key, where, unit=self.unit, **rng)
        if k == "integer":
            return checks.integer(value, key, where, lo=int(self.lo), hi=int(self.hi))
        if k == "boolean":
            return checks.boolean(value, key, where)
        if k == "choice":
            return checks.choice(value, key, self.names(), where)
        if k == "vector":
            return checks.vector(value, key, self.n, where, unit=self.unit, scalar=self.scalar,
                                 **rng)  # fmt: skip
        if k == "custom" and self.func is not None:
            return self.func(value, key, where)
        raise ConfigError(f"{key}: a Setting of unknown kind {k!r}")


def setting(default: Any, spec: Setting) -> Any:
    """A dataclass field holding a scenario key: its default and its ``Setting`` spec."""
    return dataclasses.field(default=default, metadata={_META: spec})


@dataclass(frozen=True)
class Settings:
    """Base of the settings dataclasses: keys declared by ``setting`` fields.

    Subclasses are frozen dataclasses. Construction validates every setting (bare key names in
    messages); ``from_mapping`` validates a scenario table first, naming the file and the
    section's dotted keys.
    """

    section: ClassVar[str] = "controller"
    """The scenario section the keys live in (for messages: ``controller.k``)."""

    def __post_init__(self) -> None:
        for name, spec in type(self).specs().items():
            object.__setattr__(self, name, spec.check(getattr(self, name), name))

    @classmethod
    def specs(cls) -> dict[str, Setting]:
        """The declared settings, in declaration order: key -> spec."""
        return {f.name: f.metadata[_META] for f in dataclasses.fields(cls) if _META in f.metadata}

    @classmethod
    def keys(cls, mapping: Mapping[str, Any] | None = None) -> tuple[str, ...]:
        """The keys this class reads from ``mapping`` (its own, and those of nested settings
        chosen by the mapping, e.g. the chosen cost's)."""
        return tuple(cls.specs())

    @classmethod
    def valid_keys(cls, mapping: Mapping[str, Any] | None = None) -> tuple[str, ...]:
        """The keys listed when a key is unknown (``keys``, plus ``law`` for a law)."""
        return cls.keys(mapping)

    @classmethod
    def qualified(cls, key: str) -> str:
        """``section.key``, as named in messages."""
        return f"{cls.section}.{key}" if cls.section else key

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any], where: str = "") -> Self:
        """Validate a table (e.g. a scenario's ``[controller]`` without ``law``) and build.

        Args:
            mapping: Key -> value; absent keys take their defaults.
            where: The file, for messages.

        Raises:
            ConfigError: a value of the wrong type or out of range (naming file, key, value and
                the allowed range), or a key this class does not read (listing the valid keys).
        """
        if not isinstance(mapping, Mapping):
            raise ConfigError(f"{where}: [{cls.section}] must be a table, got {mapping!r}")
        data = dict(mapping)
        kw = {
            name: spec.check(data.pop(name), cls.qualified(name), where)
            for name, spec in cls.specs().items()
            if name in data
        }
        kw |= cls._nested(kw, data, where)
        if data:
            valid = cls.valid_keys(mapping)
            raise checks.unknown_key(cls.qualified(next(iter(data))), valid, where)
        return cls(**kw)

    @classmethod
    def _nested(cls, parsed: dict[str, Any], data: dict[str, Any], where: str) -> dict[str, Any]:
        """Hook: build nested settings from ``data`` (popping the keys used); none here."""
        return {}

    @classmethod
    def default(cls, name: str) -> Any:
        """The default of a declared setting."""
        return next(f.default for f in dataclasses.fields(cls) if f.name == name)

    def to_dict(self) -> dict[str, Any]:
        """The settings as plain TOML-ready data (tuples as lists), keys as in a scenario."""
        return {
            k: list(v) if isinstance(v, tuple) else v
            for k, v in ((name, getattr(self, name)) for name in type(self).specs())
        }


@dataclass(frozen=True)
class LawSettings(Settings):
    """Base of a control law's settings (the scenario's ``[controller]`` section but ``law``).

    Override ``controller_settings`` (the constructor's keyword arguments, SI), ``label`` and,
    when useful, ``caption``, ``objective``, ``paper_curve`` and ``check_context``.
    """

    law: ClassVar[str] = ""
    """The registry name (set by ``register_law``)."""

    @classmethod
    def valid_keys(cls, mapping: Mapping[str, Any] | None = None) -> tuple[str, ...]:
        """``law`` and the keys of this law (with the chosen cost's)."""
        return ("law", *cls.keys(mapping))

    def controller_settings(self) -> dict[str, Any]:
        """Keyword arguments of the law's controller class (after ``params``), SI units.

        Default: every setting as declared.
        """
        return {name: getattr(self, name) for name in type(self).specs()}

    def objective(self) -> CostSettings | None:
        """The secondary cost the law minimises (None: none)."""
        return None

    def label(self) -> str:
        """Short text for figure legends, e.g. "Eq. 14, h_a, k = 1e+06". Default: the name."""
        return self.law

    def caption(self) -> str:
        """One line for video captions (law and gain). Default: ``label()``."""
        return self.label()

    def paper_curve(self) -> str | None:
        """Which curve of the paper's Fig. 3 this reproduces ("eq13", "eq14") or None; figures
        draw those in the paper's styles."""
        return None

    def check_context(self, params: Params, control_period: float, where: str = "") -> None:
        """Checks that need the robot or the loop (e.g. a horizon of at least one control
        period [s]); raises ConfigError. Default: none."""


@dataclass(frozen=True)
class CostSettings(Settings):
    """Base of a cost's settings (its keys in the scenario's ``[controller]`` section)."""

    cost: ClassVar[str] = ""
    """The registry name (set by ``register_cost``)."""

    symbol: ClassVar[str] = ""
    """Short symbol for legends, e.g. "h_a" (default: the name)."""

    def label(self) -> str:
        """Short text for legends: the symbol, or the name."""
        return self.symbol or self.cost
