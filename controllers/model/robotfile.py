"""Robot files: TOML descriptions of a stack of crosses, and the one reader of robots.

A robot file lists the stages bottom-up, the components between them and the platform::

    name = "tapered3"                  # optional, for people
    description = "..."                # optional
    [[stage]]                          # stage 1, on the base
    actuation = "bars"                 # "bars" or "cables"
    K = 250.0                          # N/m
    l0 = 0.14                          # m
    delta = 0.14                       # m
    damping = 20.0                     # N s/m
    rho_min = 0.2                      # m
    rho_max = 0.5                      # m
    bar_mass = 0.25                    # kg
    # rail_half_width = 0.2068         # m, optional (default: the paper's rails)
    [[stage]]                          # stage 2
    actuation = "cables"
    L = 0.2                            # m, the fixed bars (cable stages only)
    ...
    [[intermediate]]                   # between stages 1 and 2 (N - 1 of them, bottom-up),
    mass = 0.25                        # or one [intermediate] table for all
    lp = 0.02
    [platform]
    mass = 0.25
    # half_thickness = 0.006           # optional

Every key of a stage is required (but ``rail_half_width``); unknown keys are refused. A file
with a ``[params]`` table (or bare ``Params`` keys) is the paper's robot, as before. ``load_robot``
reads either kind and returns the paper's ``Params`` for a stack of the paper's form
(``controllers.model.stack.as_robot``). Numpy only.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from controllers.errors import ConfigError
from controllers.model import checks
from controllers.model.params import load_params, params_from_mapping
from controllers.model.stack import (
    STAGE_KEYS,
    Component,
    Platform,
    Robot,
    Stack,
    Stage,
    as_robot,
    default_rail_half_width,
)
from controllers.model.tomlio import read_toml

__all__ = ["is_stack_table", "load_robot", "robot_from_mapping", "stack_from_mapping"]

_TOP = ("name", "description", "stage", "intermediate", "platform")


def is_stack_table(data: Mapping[str, Any]) -> bool:
    """Whether a robot table describes a stack (it has stages), not the paper's ``Params``."""
    return "stage" in data


def _stage(table: Any, k: int, where: str) -> Stage:
    key = f"stage.{k}"
    if not isinstance(table, Mapping):
        raise checks.type_error(key, table, "a [[stage]] table", where)
    kind = checks.choice(table.get("actuation"), f"{key}.actuation", STAGE_KEYS, where)
    keys = STAGE_KEYS[kind]
    for name in table:
        if name not in keys:
            raise checks.unknown_key(f"{key}.{name}", keys, where)
    for name in keys:
        if name not in table and name != "rail_half_width":
            raise checks.missing(f"{key}.{name}", f"every key of a {kind} stage: "
                                 f"{', '.join(keys[1:])}", where)  # fmt: skip
    values = {n: table[n] for n in keys[1:] if n in table}
    if "rail_half_width" not in values:
        rho_max = checks.positive(values["rho_max"], f"{key}.rho_max", where, unit="m")
        L = checks.positive(values["L"], f"{key}.L", where, unit="m") if "L" in values else None
        values["rail_half_width"] = default_rail_half_width(kind, rho_max, L)
    return Stage(actuation=kind, **values)


def _table(value: Any, key: str, keys: tuple[str, ...], where: str) -> dict[str, Any]:
    if not isinstance(value, Mapping):
        raise checks.type_error(key, value, "a table", where)
    for name in value:
        if name not in keys:
            raise checks.unknown_key(f"{key}.{name}", keys, where)
    return dict(value)


def _intermediates(value: Any, n: int, where: str) -> tuple[Component, ...]:
    """``[[intermediate]]`` (N - 1 tables, bottom-up) or one ``[intermediate]`` for all."""
    if value is None:
        if n == 1:
            return ()
        raise checks.missing("intermediate", f"{n - 1} [[intermediate]] tables (mass, lp) or "
                             "one [intermediate] table for all", where)  # fmt: skip
    items = [value] * (n - 1) if isinstance(value, Mapping) else value
    if not isinstance(items, list):
        raise checks.type_error("intermediate", value, "an array of [[intermediate]] tables",
                                where)  # fmt: skip
    if len(items) != n - 1:
        allowed = f"{n - 1} (one between two of the {n} stages), or one [intermediate] for all"
        raise checks.fail("intermediate", f"{len(items)} tables", allowed, where)
    out = []
    for k, it in enumerate(items, start=1):
        t = _table(it, f"intermediate.{k}", ("mass", "lp"), where)
        for name in ("mass", "lp"):
            if name not in t:
                raise checks.missing(f"intermediate.{k}.{name}", "mass [kg] and lp [m]", where)
        out.append(Component(t["mass"], t["lp"]))
    return tuple(out)


def stack_from_mapping(data: Mapping[str, Any], where: str = "", prefix: str = "") -> Stack:
    """A validated ``Stack`` from a robot file's data (or a scenario's ``[robot]``).

    Args:
        data: The tables: ``stage``, ``intermediate``, ``platform`` (``name`` and
            ``description`` allowed, unused).
        where: The file, for messages.
        prefix: Prefix of every key in messages (a scenario's ``"robot."``).

    Raises:
        ConfigError: naming the file, the stage and key, the value and the allowed range.
    """
    try:
        for k in data:
            if k not in _TOP:
                raise checks.unknown_key(k, _TOP, where)
        stages = data.get("stage")
        if not isinstance(stages, list) or not stages:
            got = len(stages) if isinstance(stages, list) else stages
            raise checks.fail("stage", got, "1 to 6 [[stage]] tables, bottom-up", where)
        st = tuple(_stage(t, k, where) for k, t in enumerate(stages, start=1))
        mids = _intermediates(data.get("intermediate"), len(st), where)
        pt = _table(data.get("platform", {}), "platform", ("mass", "half_thickness"), where)
        if "mass" not in pt:
            raise checks.missing("platform.mass", "the platform's mass [kg]", where)
        plat = Platform(**pt)
        try:
            return Stack(st, mids, plat)
        except ConfigError as e:  # the stack's own checks name no file
            raise ConfigError(f"{where}: {e}" if where else str(e)) from None
    except ConfigError as e:
        if not prefix:
            raise
        msg = str(e)
        head = f"{where}: " if where and msg.startswith(f"{where}: ") else ""
        raise ConfigError(f"{head}{prefix}{msg[len(head) :]}") from None


def robot_from_mapping(data: Mapping[str, Any], where: str = "", prefix: str = "") -> Robot:
    """A robot from a table: a stack when it has stages (``as_robot``: the paper's ``Params``
    for a stack of the paper's form), else the paper's ``Params`` fields."""
    if is_stack_table(data):
        return as_robot(stack_from_mapping(data, where, prefix))
    return params_from_mapping(data, where=f"{where}: " if where else "")


def load_robot(path: str | Path) -> Robot:
    """Read a robot file: a stack (``[[stage]]`` tables) or the paper's ``[params]``.

    Raises:
        ConfigError: naming the file, the key, the value and the allowed range.
    """
    path = Path(path)
    data = read_toml(path, "parameter")  # a robot file is a parameter file (with stages)
    if is_stack_table(data):
        return as_robot(stack_from_mapping(data, str(path)))
    return load_params(path)
