"""A scenario's ``[robot]``: the paper's ``Params`` fields, a stack's tables, or a robot file.

Three forms, one reader (``read_robot``):

* the paper's flat keys (``[robot] K = 300.0``; Table 1 for the rest), as always;
* a stack inline: ``[[robot.stage]]``, ``[[robot.intermediate]]``, ``[robot.platform]`` (the
  tables of a robot file, ``controllers.model.robotfile``), as a resolved scenario writes it;
* ``[robot] file = "robots/tapered3.toml"`` (relative to the scenario file that names it),
  optionally with ``set = { "stage.2.K" = 300.0 }``: dotted keys into the file's tables
  (stages numbered 1..N bottom-up), applied after it is read.

``file`` replaces the whole robot table (of this file and of those it extends); ``set`` is a
table, so it merges key by key under ``extends``: a scenario varies one stage of its base's
robot with ``[robot] set = { "stage.2.K" = 300.0 }`` (an array of tables such as
``[[robot.stage]]`` would be replaced whole). On the command line and in
``[[compare.variant]]`` the same keys are ``robot.stage.2.K``; ``robot.file`` there is relative
to the scenario file. The resolved scenario holds the robot inline (no ``file``, no ``set``).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

from controllers.errors import ConfigError
from controllers.model.robotfile import robot_from_mapping
from controllers.model.stack import Robot
from tensegrity_sim.config.files import apply_overrides, inline_robot_file

__all__ = ["read_robot", "resolve_robot"]


def resolve_robot(data: Mapping[str, Any], where: str) -> dict[str, Any]:
    """The scenario's data with ``robot.file`` read in (relative to the scenario file
    ``where``, e.g. one a variant or ``--set`` gave) and ``robot.set`` applied and removed."""
    data = dict(data)
    if "robot" in data:
        base = Path(where).parent if where and not where.startswith("<") else Path.cwd()
        data["robot"] = inline_robot_file(data["robot"], base, where, strict=False)
    robot = data.get("robot")
    if not isinstance(robot, Mapping) or "set" not in robot:
        return dict(data)
    sets = robot["set"]
    if not isinstance(sets, Mapping):
        raise ConfigError(
            f"{where}: robot.set = {sets!r}: allowed a table of "
            '"dotted.key" = value into the robot (e.g. "stage.2.K" = 300.0)'
        )
    table = {k: v for k, v in robot.items() if k != "set"}
    table = apply_overrides(table, dict(sets), f"{where}: robot.set")
    return {**data, "robot": table}


def read_robot(robot: Any, where: str) -> Robot:
    """The scenario's robot: ``Params`` (flat keys, or a stack of the paper's form) or a
    ``Stack``; errors name ``robot.<key>`` (``robot.stage.2.K``).

    Raises:
        ConfigError: naming the file, the key, the value and the allowed range.
    """
    if not isinstance(robot, Mapping):
        raise ConfigError(f"{where}: [robot] must be a table of Params fields or of a stack's "
                          "[[robot.stage]] tables")  # fmt: skip
    try:
        return robot_from_mapping(robot, where, prefix="robot.")
    except ConfigError as e:
        raise ConfigError(str(e).replace("params.", "robot.")) from None
