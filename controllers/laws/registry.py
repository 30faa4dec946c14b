"""The one registry of control laws and secondary costs, by name.

A law is a ``Controller`` subclass plus its ``LawSettings`` dataclass (the scenario keys); a
cost is a class with ``value``/``gradient``/``gradient_list`` plus its ``CostSettings``::

    register_law("my_law", MyController, MySettings)
    register_cost("my_cost", MyCost, MyCostSettings)

Laws and costs register when their module is imported (the built-in ones are imported by
``controllers/__init__``; a plug-in module is named in a scenario's ``plugins`` key).
Scenario parsing, the closed loop, figures and captions only look names up here. This module
imports no law: laws import it.
"""

from __future__ import annotations

import inspect
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from controllers.errors import ConfigError
from controllers.laws.base import Controller
from controllers.laws.settings import CostSettings, LawSettings

if TYPE_CHECKING:
    from controllers.model.params import Params

__all__ = [
    "CONTROLLERS",
    "COSTS",
    "CostEntry",
    "LawEntry",
    "check_robot",
    "cost_entry",
    "cost_names",
    "law_entry",
    "law_names",
    "make_controller",
    "make_cost",
    "register_cost",
    "register_law",
    "stack_laws",
    "unregister_cost",
    "unregister_law",
]


@dataclass(frozen=True)
class LawEntry:
    """A registered control law.

    Attributes:
        name: Registry name (the scenario's ``controller.law``).
        controller: The ``Controller`` subclass; ``controller(params, settings, **inputs)``.
        settings: Its ``LawSettings`` dataclass.
    """

    name: str
    controller: type[Controller]
    settings: type[LawSettings]


@dataclass(frozen=True)
class CostEntry:
    """A registered secondary cost.

    Attributes:
        name: Registry name (the scenario's ``controller.cost``).
        cost: The cost class; ``cost(params, **settings)``.
        settings: Its ``CostSettings`` dataclass.
    """

    name: str
    cost: type
    settings: type[CostSettings]


_LAWS: dict[str, LawEntry] = {}
_COSTS: dict[str, CostEntry] = {}


class _Classes(Mapping[str, type]):
    """Read-only live view name -> class of one registry."""

    def __init__(self, entries: Mapping[str, LawEntry | CostEntry], attr: str) -> None:
        self._entries, self._attr = entries, attr

    def __getitem__(self, name: str) -> type:
        return getattr(self._entries[name], self._attr)

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"{{{', '.join(f'{k!r}: {v.__name__}' for k, v in self.items())}}}"


CONTROLLERS: Mapping[str, type] = _Classes(_LAWS, "controller")
"""Controller classes by law name (a live view of the registry)."""

COSTS: Mapping[str, type] = _Classes(_COSTS, "cost")
"""Cost classes by name (a live view of the registry)."""


def _claim(cls: type, attr: str, value: Any) -> None:
    """Give ``cls.attr`` its registered value (a name, a settings class), or check it has it."""
    have = cls.__dict__.get(attr)
    if have and have != value:
        raise ConfigError(f"{cls.__name__}.{attr} = {have!r} but it is registered as {value!r}")
    if not have:
        setattr(cls, attr, value)


def _check_entry(table: Mapping[str, Any], kind: str, entry: Any, base: type) -> None:
    """The entry's settings class derives from ``base``, and its name is free (or taken by
    the same classes: registering again is harmless)."""
    if not (isinstance(entry.settings, type) and issubclass(entry.settings, base)):
        raise ConfigError(f"{kind} {entry.name!r}: {entry.settings!r} is not a "
                          f"controllers.laws.settings.{base.__name__}")  # fmt: skip
    have = table.get(entry.name, entry)
    if have != entry:
        cls = have.controller if kind == "law" else have.cost
        raise ConfigError(f"{kind} {entry.name!r} is already registered ({cls!r})")


def _check_name(name: Any, what: str) -> None:
    if not isinstance(name, str) or not name.isidentifier():
        raise ConfigError(f"{what} name {name!r}: expected an identifier (letters, digits, _)")


def register_law(name: str, controller: type[Controller], settings: type[LawSettings]) -> None:
    """Register a control law (idempotent for the same classes).

    Args:
        name: The scenario's ``controller.law`` value (an identifier).
        controller: A ``Controller`` subclass built as ``controller(params, settings,
            **inputs)`` (its ``settings_class`` becomes ``settings``).
        settings: Its ``LawSettings`` frozen dataclass.

    Raises:
        ConfigError: the name is taken by other classes, or a class is of the wrong kind.
    """
    _check_name(name, "law")
    if not (isinstance(controller, type) and issubclass(controller, Controller)):
        raise ConfigError(f"law {name!r}: {controller!r} is not a controllers.laws.base.Controller")
    if not controller.defines_velocity():
        raise ConfigError(f"law {name!r}: {controller!r} defines no velocity_list or velocity")
    entry = LawEntry(name, controller, settings)
    _check_entry(_LAWS, "law", entry, LawSettings)
    _claim(controller, "name", name)
    _claim(controller, "settings_class", settings)
    _claim(settings, "law", name)
    _LAWS[name] = entry


def register_cost(name: str, cost: type, settings: type[CostSettings]) -> None:
    """Register a secondary cost (idempotent for the same classes).

    Args:
        name: The scenario's ``controller.cost`` value (an identifier).
        cost: A class ``cost(params, **settings)`` with ``value(q)``, ``gradient(q)`` and
            ``gradient_list(q)``, and class attributes ``unit`` (of h), ``h_paper_to_si``
            (factor taking h from the paper's units to SI, for ``units = "paper"``) and
            ``k_units`` (the unit of k in the paper's units and in SI, for captions).
        settings: Its ``CostSettings`` frozen dataclass (the keys after ``params``).

    Raises:
        ConfigError: the name is taken by other classes, or a class lacks what is needed.
    """
    _check_name(name, "cost")
    for attr in ("value", "gradient", "gradient_list"):
        if not callable(getattr(cost, attr, None)):
            raise ConfigError(f"cost {name!r}: {cost!r} has no {attr}()")
    for attr in ("unit", "h_paper_to_si", "k_units"):
        if not hasattr(cost, attr):
            raise ConfigError(f"cost {name!r}: {cost!r} has no class attribute {attr}")
    entry = CostEntry(name, cost, settings)
    _check_entry(_COSTS, "cost", entry, CostSettings)
    _claim(cost, "name", name)
    _claim(settings, "cost", name)
    _COSTS[name] = entry


def unregister_law(name: str) -> None:
    """Remove a law (e.g. a test's plug-in, once the test is done); unknown names are ignored."""
    _LAWS.pop(name, None)


def unregister_cost(name: str) -> None:
    """Remove a cost; unknown names are ignored."""
    _COSTS.pop(name, None)


def law_names() -> tuple[str, ...]:
    """Registered law names, sorted."""
    return tuple(sorted(_LAWS))


def cost_names() -> tuple[str, ...]:
    """Registered cost names, sorted."""
    return tuple(sorted(_COSTS))


def _lookup(table: Mapping[str, Any], name: str, what: str) -> Any:
    """``table[name]``, or ConfigError listing the valid names."""
    try:
        return table[name]
    except (KeyError, TypeError):
        valid = ", ".join(sorted(table))
        raise ConfigError(f"unknown {what} {name!r}; valid {what}s: {valid}") from None


def law_entry(name: str) -> LawEntry:
    """The registered law, or ConfigError listing the valid names."""
    return _lookup(_LAWS, name, "controller")


def cost_entry(name: str) -> CostEntry:
    """The registered cost, or ConfigError listing the valid names."""
    return _lookup(_COSTS, name, "cost")


def _unknown(what: str, name: str, given: Mapping[str, Any], valid: list[str]) -> None:
    unknown = [k for k in given if k not in valid]
    if unknown:
        raise ConfigError(
            f"{what} {name!r}: unknown setting(s) {', '.join(map(repr, unknown))}; "
            f"valid settings: {', '.join(valid) if valid else '(none)'}"
        )


def make_cost(name: str, params: Params, **settings: Any) -> Any:
    """Build a secondary objective by registry name.

    Args:
        name: A registered cost ("joint_limits", "spring_energy", "distance_to_limits", ...).
        params: Robot parameters.
        **settings: The cost's own settings, e.g. ``p1``, ``p2`` for "joint_limits".

    Raises:
        ConfigError: unknown name (the message lists the valid names), unknown setting (the
            message lists the valid settings of that cost), or a value out of range.
    """
    entry = cost_entry(name)
    _unknown("cost", name, settings, list(entry.settings.specs()))
    return entry.cost(params, **settings)


def stack_laws() -> tuple[str, ...]:
    """The laws that run any stack of crosses (their controller supports stacks or has a
    ``stack_variant``), sorted."""
    return tuple(n for n in law_names()
                 if _LAWS[n].controller.supports_stacks
                 or getattr(_LAWS[n].controller, "stack_variant", None) is not None)  # fmt: skip


def check_robot(name: str, params: Any, where: str = "") -> None:
    """Raise ConfigError if the law cannot run the robot: a stack (``Stack``) needs a law of
    ``stack_laws`` (the laws built on the paper's one-dimensional null space, e.g. ``sns``'s
    closed form and ``global_plan``'s search, refuse it); the message names those that apply.
    """
    from controllers.model.stack import Stack

    if isinstance(params, Stack) and name not in stack_laws():
        head = f"{where}: " if where else ""
        raise ConfigError(
            f"{head}controller.law = {name!r} is defined for the paper's two-stage robot only "
            f"(its one-dimensional null space); this robot is a {params.label()} "
            f"(null space of dimension {params.n_actuators - 3}): allowed one of "
            f"{', '.join(repr(n) for n in stack_laws())}"
        )


def make_controller(
    name: str,
    params: Params,
    settings: LawSettings | Mapping[str, Any] | None = None,
    **inputs: Any,
) -> Controller:
    """Build a controller by law name from its settings.

    Args:
        name: A registered law.
        params: Robot parameters.
        settings: The law's settings object, or a mapping of its scenario keys (read by
            ``from_mapping``: validated, unknown keys listed; e.g. ``{"units": "si", "P":
            [2, 2, 5], "k": 0.5, "cost": "joint_limits", "p1": 2}``), or None: the defaults.
        **inputs: The controller's other arguments, which are not scenario keys (a plan's
            arrays, a load), e.g. from a law preparation.

    Raises:
        ConfigError: unknown name, key or input (the message lists the valid ones), a value
            out of range, or settings of another law.
    """
    entry = law_entry(name)
    check_robot(name, params)
    cls = entry.settings
    if settings is None or isinstance(settings, Mapping):
        table = {k: v for k, v in (settings or {}).items() if (k, v) != ("law", name)}
        settings = cls.from_mapping(table)
    elif not isinstance(settings, cls):
        raise ConfigError(f"law {name!r}: settings = {settings!r}: expected a {cls.__name__} "
                          "or a mapping of its keys")  # fmt: skip
    skip = ("self", "params", "settings")
    valid = [n for n in inspect.signature(entry.controller.__init__).parameters if n not in skip]
    unknown = [k for k in inputs if k not in valid]
    if unknown:
        raise ConfigError(
            f"controller {name!r}: unknown input(s) {', '.join(map(repr, unknown))}; valid "
            f"inputs: {', '.join(valid) or '(none)'} (the law's keys go in settings: "
            f"{', '.join(cls.keys())})"
        )
    return entry.controller(params, settings, **inputs)
