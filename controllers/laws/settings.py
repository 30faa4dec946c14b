"""Declared settings: frozen dataclasses that declare their own scenario keys.

A settings class is a frozen dataclass whose fields are declared with ``setting(default,
spec)``; the ``Setting`` spec says the key's type, allowed range, unit and meaning. The class
then knows how to read its keys from a scenario table (``from_mapping``: every key validated,
required keys and unknown keys named), how to write them back (``to_dict``, TOML-ready; a key
declared ``omit_default`` only when it differs from its default) and, for a law, how to
describe itself in figures (``label``) and videos (``caption``)::

    @dataclass(frozen=True)
    class MySettings(LawSettings):
        gain: float = setting(1.0, Setting.number(lo=0.0, unit="1/s", doc="my gain"))

        def label(self) -> str:
            return f"my law, gain = {self.gain:g}"

``controllers.laws.registry.register_law(name, controller_class, MySettings)`` makes it a law;
the controller is then built with its settings, ``controller_class(params, settings)``. The
same mechanism declares the scenario's sections (``tensegrity_sim.config.sections``).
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

__all__ = ["REQUIRED", "CostSettings", "LawSettings", "Setting", "Settings", "setting"]

_META = "setting"
_OMIT = "omit_default"
_INF = math.inf


@dataclass(frozen=True)
class Setting:
    """The spec of one scenario key: kind, allowed range or choices, unit and meaning.

    Build one with the constructors ``number``, ``integer``, ``boolean``, ``string``,
    ``choice``, ``vector`` or ``custom``; ``check(value, key, where)`` validates and
    normalises a value.

    Attributes:
        kind: "number", "integer", "boolean", "string", "choice", "vector" or "custom".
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
    def integer(cls, *, lo: int, hi: int | None = None, doc: str = "") -> Setting:
        """An integer in [lo, hi] (no upper bound for None)."""
        return cls("integer", lo, _INF if hi is None else hi, doc=doc)

    @classmethod
    def boolean(cls, *, doc: str = "") -> Setting:
        """true or false."""
        return cls("boolean", doc=doc)

    @classmethod
    def string(cls, *, doc: str = "") -> Setting:
        """Any string."""
        return cls("string", doc=doc)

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
            hi = f", {int(self.hi)}]" if self.hi < _INF else ""
            return f"an integer in [{int(self.lo)}{hi}" if hi else f"an integer >= {int(self.lo)}"
        if k == "boolean":
            return "true or false"
        if k == "string":
            return "a string"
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
            hi = int(self.hi) if self.hi < _INF else None
            return checks.integer(value, key, where, lo=int(self.lo), hi=hi)
        if k == "boolean":
            return checks.boolean(value, key, where)
        if k == "string":
            return checks.string(value, key, where)
        if k == "choice":
            return checks.choice(value, key, self.names(), where)
        if k == "vector":
            return checks.vector(value, key, self.n, where, unit=self.unit, scalar=self.scalar,
                                 **rng)  # fmt: skip
        if k == "custom" and self.func is not None:
            return self.func(value, key, where)
        raise ConfigError(f"{key}: a Setting of unknown kind {k!r}")


REQUIRED: Any = dataclasses.MISSING
"""The default of a key that must be given (``setting(REQUIRED, spec)``; the class is then a
``kw_only`` dataclass, or the field comes before those with defaults)."""


def setting(default: Any, spec: Setting, *, omit_default: bool = False) -> Any:
    """A dataclass field holding a scenario key: its default and its ``Setting`` spec.

    Args:
        default: The value when the key is absent (``REQUIRED``: the key must be given; None:
            "not set", accepted as a value too).
        spec: What the key accepts.
        omit_default: Write the key to the resolved scenario only when its value differs from
            the default (a key added later then leaves older scenarios' files and hashes as
            they were).
    """
    meta = {_META: spec, _OMIT: omit_default}
    if default is REQUIRED:
        return dataclasses.field(metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def _plain(v: Any) -> Any:
    """A value as TOML-ready data: tuples as lists, nested settings as tables."""
    if isinstance(v, Settings):
        return v.to_dict()
    if isinstance(v, tuple | list):
        return [_plain(x) for x in v]
    return v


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
        cls = type(self)
        defaults = cls._defaults()
        for name in cls.specs():
            value = getattr(self, name)
            if value is None and defaults[name] is None:  # "not set"
                continue
            spec = cls.spec_for(name, self.__dict__)
            object.__setattr__(self, name, spec.check(value, name))

    @classmethod
    def _defaults(cls) -> dict[str, Any]:
        return {f.name: f.default for f in dataclasses.fields(cls) if _META in f.metadata}

    @classmethod
    def specs(cls) -> dict[str, Setting]:
        """The declared settings, in declaration order: key -> spec."""
        return {f.name: f.metadata[_META] for f in dataclasses.fields(cls) if _META in f.metadata}

    @classmethod
    def spec_for(cls, name: str, values: Mapping[str, Any]) -> Setting:
        """The spec of key ``name`` given the values of the keys declared before it (in
        ``values``). Default: as declared; override where a range depends on another key
        (e.g. a control rate of at most 1/timestep)."""
        return cls.specs()[name]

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
    def qualified(cls, key: str, section: str | None = None) -> str:
        """``section.key``, as named in messages (``section`` default: the class's)."""
        section = cls.section if section is None else section
        return f"{section}.{key}" if section else key

    @classmethod
    def from_mapping(
        cls, mapping: Mapping[str, Any], where: str = "", *, section: str | None = None
    ) -> Self:
        """Validate a table (e.g. a scenario's ``[controller]`` without ``law``) and build.

        Args:
            mapping: Key -> value; absent keys take their defaults.
            where: The file, for messages.
            section: The table's dotted name in messages (default: the class's ``section``),
                e.g. ``"path.waypoint[2]"`` for one table of an array.

        Raises:
            ConfigError: a value of the wrong type or out of range (naming file, key, value and
                the allowed range), a required key missing, or a key this class does not read
                (listing the valid keys).
        """
        sec = cls.section if section is None else section
        if not isinstance(mapping, Mapping):
            raise ConfigError(f"{where}: [{sec}] must be a table, got {mapping!r}")
        data = dict(mapping)
        wanted = set(cls.keys(mapping))
        defaults = cls._defaults()
        kw: dict[str, Any] = {}
        for name in cls.specs():
            spec = cls.spec_for(name, defaults | kw)
            if name in data and name in wanted:
                kw[name] = spec.check(data.pop(name), cls.qualified(name, sec), where)
            elif defaults[name] is REQUIRED:
                raise checks.missing(cls.qualified(name, sec), spec.allowed(), where)
        kw |= cls._nested(kw, data, where)
        if data:
            valid = cls.valid_keys(mapping)
            raise checks.unknown_key(cls.qualified(next(iter(data)), sec), valid, where)
        return cls(**kw)

    @classmethod
    def _nested(cls, parsed: dict[str, Any], data: dict[str, Any], where: str) -> dict[str, Any]:
        """Hook: build nested settings from ``data`` (popping the keys used); none here."""
        return {}

    @classmethod
    def default(cls, name: str) -> Any:
        """The default of a declared setting."""
        return cls._defaults()[name]

    def values(self) -> dict[str, Any]:
        """Every declared setting as held (tuples stay tuples): key -> value."""
        return {name: getattr(self, name) for name in type(self).specs()}

    def to_dict(self) -> dict[str, Any]:
        """The settings as plain TOML-ready data (tuples as lists, nested settings as tables),
        keys as in a scenario: those ``keys`` reads, an ``omit_default`` key only when it
        differs from its default, a key that is not set (None) never."""
        omit = {f.name for f in dataclasses.fields(self) if f.metadata.get(_OMIT)}
        defaults = type(self)._defaults()
        values = self.values()
        wanted = set(type(self).keys(values))  # what from_mapping reads back
        return {
            k: _plain(v)
            for k, v in values.items()
            if k in wanted and v is not None and not (k in omit and v == defaults[k])
        }


@dataclass(frozen=True)
class LawSettings(Settings):
    """Base of a control law's settings (the scenario's ``[controller]`` section but ``law``).

    The law's controller is built from it (``controller(params, settings)``) and reads its
    values there (SI conversions included, e.g. ``TaskLawSettings.gains_si``). Override
    ``label`` and, when useful, ``caption``, ``objective``, ``paper_curve``, ``check_params``
    and ``check_context``.
    """

    law: ClassVar[str] = ""
    """The registry name (set by ``register_law``)."""

    @classmethod
    def valid_keys(cls, mapping: Mapping[str, Any] | None = None) -> tuple[str, ...]:
        """``law`` and the keys of this law (with the chosen cost's)."""
        return ("law", *cls.keys(mapping))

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

    def check_params(self, params: Params, where: str = "") -> None:
        """Checks that need the robot (e.g. a margin below half a stroke [m]); raises
        ConfigError. Called when a controller is built and when a scenario is read. Default:
        none."""

    def check_context(self, params: Params, control_period: float, where: str = "") -> None:
        """Checks that need the loop (e.g. a horizon of at least one control period [s]);
        raises ConfigError. Called when a scenario is read. Default: none."""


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
