"""The scenario's ``[controller]`` table and the ``plugins`` that register laws before it.

``law`` picks the settings class (``controllers.laws.registry``), which reads its keys (with the
chosen cost's). Keys of *other* registered laws and costs are accepted, validated by their owner
and kept (``Scenario.controller_extra``), so that a variant may switch ``law`` on a base file
written for another law, and resolved files of every version load; any other key is an error
listing the law's keys. ``plugins`` names modules to import (``"module"``) or functions to call
(``"module:function"``) before the sections are read: that is how a plug-in law or cost is
registered for a scenario, in this process and in every worker (docs/plugins.md).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from controllers.errors import ConfigError
from controllers.laws import registry
from controllers.laws.settings import LawSettings, Setting
from controllers.model import checks
from controllers.model.params import Params
from tensegrity_sim.config.sections import DEFAULT_LAW

__all__ = ["load_plugins", "only", "read_controller"]


def load_plugins(names: Any, where: str) -> tuple[str, ...]:
    """Import each ``"module"``, or import and call each ``"module:function"`` (registering
    laws and costs; registration is idempotent, so every load may call it again)."""
    ok = isinstance(names, list) and all(isinstance(n, str) and n for n in names)
    if not ok:
        raise checks.fail("plugins", names, 'an array of "module" or "module:function"', where)
    for spec in names:
        module, _, func = spec.partition(":")
        try:
            mod = importlib.import_module(module)
            if func:
                getattr(mod, func)()
        except ConfigError as e:
            raise ConfigError(f"{where}: plugins: {spec!r}: {e}") from None
        except (ImportError, AttributeError, TypeError) as e:
            allowed = f"an importable module[:function] ({e})"
            raise checks.fail("plugins", spec, allowed, where) from None
    return tuple(names)


def only(section: Mapping[str, Any], keys: Callable[[Mapping], Iterable[str]]) -> dict[str, Any]:
    """The entries of a ``[controller]`` table (without ``law``) whose keys ``keys(table)``
    lists, e.g. a settings class's ``keys``."""
    section = {k: v for k, v in section.items() if k != "law"}
    wanted = set(keys(section))
    return {k: v for k, v in section.items() if k in wanted}


def _setting_of(key: str) -> Setting | None:
    """The spec of a ``[controller]`` key declared by any registered law or cost."""
    owners = [registry.law_entry(n).settings for n in registry.law_names()]
    owners += [registry.cost_entry(n).settings for n in registry.cost_names()]
    return next((o.specs()[key] for o in owners if key in o.specs()), None)


def read_controller(
    table: Any, params: Params, control_period: float, where: str
) -> tuple[LawSettings, dict[str, Any]]:
    """The law's settings from ``[controller]``, and the kept keys of other laws and costs.

    Args:
        table: The ``[controller]`` table.
        params: The robot (``LawSettings.check_params``).
        control_period: 1 / sim.control_rate [s] (``LawSettings.check_context``).
        where: The file, for messages.

    Raises:
        ConfigError: naming the file, the key, the value and what is allowed.
    """
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where}: [controller] must be a table, got {table!r}")
    law = checks.choice(table.get("law", DEFAULT_LAW), "controller.law", registry.law_names(),
                        where)  # fmt: skip
    cls = registry.law_entry(law).settings
    registry.check_robot(law, params, where)
    rest = {k: v for k, v in table.items() if k != "law"}
    own = set(cls.keys(rest))
    extra = {}
    for k, v in rest.items():
        if k in own:
            continue
        spec = _setting_of(k)
        if spec is None:
            raise checks.unknown_key(f"controller.{k}", cls.valid_keys(rest), where)
        extra[k] = spec.check(v, f"controller.{k}", where)
    settings = cls.from_mapping({k: v for k, v in rest.items() if k in own}, where)
    settings.check_params(params, where)
    settings.check_context(params, control_period, where)
    return settings, extra
