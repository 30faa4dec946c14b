"""Scenario files as data: ``extends`` chains merged, dotted-key overrides applied.

Plain dictionaries in and out (no Scenario): ``tensegrity_sim.config.scenario`` validates the
result. Tables merge key by key; every other value, arrays of tables included, replaces the base's.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from controllers.errors import ConfigError
from controllers.model import tomlio

__all__ = [
    "apply_overrides",
    "inline_robot_file",
    "merge_tables",
    "parse_override",
    "resolve_extends",
]


def parse_override(text: str) -> tuple[str, Any]:
    """``"section.key=value"`` -> (dotted key, TOML value; bare words are strings)."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r}: expected section.key=value, e.g. controller.k=0")
    key, raw = (s.strip() for s in text.split("=", 1))
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def apply_overrides(data: Mapping[str, Any], overrides: Mapping[str, Any], where: str) -> dict:
    """Deep copy of data with dotted keys set (unknown sections/keys are caught by validation).

    A number after an array of tables picks one, counted from 1: ``robot.stage.2.K`` is K
    of the second ``[[robot.stage]]`` table.
    """
    out = copy.deepcopy(dict(data))
    for key, value in overrides.items():
        parts = key.split(".")
        node: Any = out
        for i, p in enumerate(parts):
            last = i == len(parts) - 1
            if isinstance(node, list):
                if not (p.isdigit() and 1 <= int(p) <= len(node)):
                    raise ConfigError(f"{where}: override {key}: {p!r} is not one of the "
                                      f"{len(node)} tables of {'.'.join(parts[:i])} (allowed "
                                      f"1 to {len(node)})")  # fmt: skip
                p = int(p) - 1
            elif not isinstance(node, dict):
                raise ConfigError(f"{where}: override {key}: {'.'.join(parts[:i])} is not a "
                                  "table")  # fmt: skip
            if last:
                node[p] = value
            elif isinstance(node, dict):
                node = node.setdefault(p, {})
            else:
                node = node[p]
    return out


def inline_robot_file(robot: Any, base_dir: Path, where: str, strict: bool = True) -> Any:
    """``[robot]`` with its ``file`` read in: the file's tables replace the table (``set``, if
    any, is kept for ``apply_robot_set``); a table without ``file`` is returned as is.

    Args:
        robot: The ``[robot]`` value.
        base_dir: The folder a relative ``file`` is relative to (the naming file's).
        where: The file, for messages.
        strict: Refuse keys beside ``file`` and ``set`` (a scenario file's table); False: drop
            them (an override's ``robot.file`` replaces a resolved robot).
    """
    if not isinstance(robot, Mapping) or "file" not in robot:
        return robot
    name = robot["file"]
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{where}: robot.file = {name!r}: allowed the path of a robot file "
                          "(TOML, relative to this scenario file)")  # fmt: skip
    extra = sorted(set(robot) - {"file", "set"})
    if extra and strict:
        raise ConfigError(f"{where}: robot.{extra[0]}: a robot given by robot.file takes only "
                          "`set` beside it (dotted keys into the file, e.g. "
                          '{ "stage.2.K" = 300.0 })')  # fmt: skip
    path = Path(name) if Path(name).is_absolute() else base_dir / name
    data = tomlio.read_toml(path, "robot")
    table = {k: v for k, v in data.items() if k not in ("name", "description")}
    if "params" in table:  # a parameter file of the paper's robot
        table = table["params"]
    if "set" in robot:
        table["set"] = robot["set"]
    return table


def merge_tables(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    """``top`` merged into ``base``: tables merge key by key, anything else replaces."""
    out = copy.deepcopy(dict(base))
    for k, v in top.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = merge_tables(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def resolve_extends(
    path: Path, chain: tuple[Path, ...] = ()
) -> tuple[dict[str, Any], tuple[Path, ...]]:
    """The file's data with its ``extends`` chain resolved (no ``extends`` key left).

    Args:
        path: The scenario file.
        chain: The files that extend this one, outermost first (for cycles and messages).

    Returns:
        The merged data, and every file of the chain (this one first, the last base last).
    """
    chain = (*chain, path)
    data = tomlio.read_toml(path, "scenario")
    # a robot file replaces the robot of the files this one extends
    replaces_robot = isinstance(data.get("robot"), Mapping) and "file" in data["robot"]
    if replaces_robot:
        data["robot"] = inline_robot_file(data["robot"], path.parent, str(path))
    base = data.pop("extends", None)
    if base is None:
        return data, chain
    if not isinstance(base, str) or not base:
        raise ConfigError(f"{path}: extends = {base!r}: allowed the name of a scenario file "
                          "(a path relative to this file)")  # fmt: skip
    base_path = path.parent / base
    names = " -> ".join(str(p) for p in (*chain, base_path))
    if base_path.resolve() in [p.resolve() for p in chain]:
        raise ConfigError(f"{path}: extends = {base!r}: the files extend each other in a "
                          f"cycle: {names}")  # fmt: skip
    if not base_path.is_file():
        raise ConfigError(f"{path}: extends = {base!r}: no such scenario file {base_path} "
                          f"(chain: {names})")  # fmt: skip
    base_data, files = resolve_extends(base_path, chain)
    if replaces_robot:
        base_data.pop("robot", None)
    return merge_tables(base_data, data), files
