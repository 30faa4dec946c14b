"""Scenarios: TOML files loaded into frozen dataclasses, validated before any simulation.

A scenario file has these parts (all SI, angles in rad; only the controller's gains may be
given in the paper's units, converted once by ``controllers.laws.units``)::

    name, description, seed, plugins = ["module", "module:function"]
    [robot]             Params fields (Table 1 unless overridden), or a stack of crosses:
                        file = "robots/x.toml" (+ set = {"stage.2.K" = ...}) or its
                        [[robot.stage]] tables (``tensegrity_sim.config.robot_table``)
    [rcm] [path] [[path.waypoint]] [reference] [sim] [physics] [initial] [feedback] [load]
    [tension] [drive]   the declared sections (``tensegrity_sim.config.sections``: each key's
                        type, default, range, unit and meaning, and the checks between keys)
    [controller]        law = a registered law; the rest are that law's keys (its settings
                        class; ``tensegrity_sim.config.controller_table``)
    [[compare.variant]] name, set = { "dotted.key" = value, ... }
    [published.<variant>] figures to compare with (e.g. mean_radius_error_mm)

A file may start from another: ``extends = "base.toml"`` (path relative to the extending
file; the base may extend a third, and so on). The extending file's values are merged into
the base's: where both hold a table (``[rcm]``, ``[published.k0]``, an inline table), the
tables merge key by key, recursively; any other value (a number, a string, an array, an array
of tables such as ``[[path.waypoint]]`` or ``[[compare.variant]]``) replaces the base's as a
whole. A missing base or a cycle is a ConfigError naming the chain of files. The resolved
scenario (``Scenario.to_dict``, the run folder's ``scenario.toml``) holds no ``extends``, and
its hash is that of the equivalent flat file.

Every problem is a ConfigError naming the file, the dotted key, the value and what is allowed
(``controllers.model.checks``).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from controllers.errors import ConfigError
from controllers.laws import registry
from controllers.laws.settings import CostSettings, LawSettings

# importing the package registers the built-in laws and costs (controllers/__init__)
from controllers.model import checks, tomlio
from controllers.model.inertia import MassModel
from controllers.model.loads import Load, gravity_vector
from controllers.model.stack import Robot, Stack
from tensegrity_sim.config.controller_table import load_plugins, only, read_controller
from tensegrity_sim.config.files import apply_overrides, parse_override, resolve_extends
from tensegrity_sim.config.path import RcmPath, Waypoint
from tensegrity_sim.config.robot_table import read_robot, resolve_robot
from tensegrity_sim.config.section import Section
from tensegrity_sim.config.sections import (
    FeedbackSettings,
    InitialSettings,
    LoadSettings,
    SimSettings,
    Variant,
    build_path,
    plain,
    read_sections,
    section_names,
)

__all__ = [
    "FeedbackSettings",
    "InitialSettings",
    "LoadSettings",
    "Scenario",
    "SimSettings",
    "Variant",
    "apply_overrides",
    "check_scenario",
    "load_scenario",
    "parse_override",
    "scenario_from_dict",
]


def _section(name: str, doc: str) -> property:
    """A read-only property giving ``Scenario.sections[name]``."""
    return property(lambda self: self.sections[name], doc=doc)


@dataclass(frozen=True)
class Scenario:
    """A complete, validated scenario (every setting as used).

    Attributes:
        params: The robot: the paper's ``Params``, or any ``Stack`` of crosses.
        sections: The declared sections (``tensegrity_sim.config.sections.SECTIONS``) by
            name; ``sim``, ``initial``, ``feedback`` and ``load_settings`` name four of them.
        controller: The law's settings (``controller.law`` is its registry name).
        controller_extra: Keys of the ``[controller]`` section that belong to other laws or
            costs (validated by their owner, unused by this law, written back).
        plugins: Modules (or "module:function") imported before reading the sections.
        path: The reference path, built from the rcm, path, reference and sim sections.
    """

    name: str
    description: str
    seed: int
    params: Robot
    sections: Mapping[str, Section]
    controller: LawSettings
    variants: tuple[Variant, ...]
    published: Mapping[str, Mapping[str, float]]
    source: str = "<dict>"
    controller_extra: Mapping[str, Any] = field(default_factory=dict)
    plugins: tuple[str, ...] = ()
    path: RcmPath = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "path", build_path(self.sections, self.source))

    sim = _section("sim", "How the physics and the control loop run: a SimSettings.")
    initial = _section("initial", "The initial configuration rule: an InitialSettings.")
    feedback = _section("feedback", "Pose feedback: a FeedbackSettings.")
    load_settings = _section("load", "Payload and tool loads: a LoadSettings.")
    tension = _section("tension", "The least and largest cable pulls: a TensionSettings.")
    drive = _section("drive", "How the actuators follow their set-points: a DriveSettings.")
    physics = _section("physics", "How MuJoCo integrates a step: a PhysicsSettings.")

    def mass_model(self) -> MassModel:
        """The mass table's figures: the defaults and the payload."""
        return MassModel(payload=self.load_settings.payload)

    def load(self) -> Load:
        """Gravity (when ``sim.gravity``) and the tool loads; the tissue anchored at the RCM."""
        ls = self.load_settings
        g = gravity_vector(ls.gravity_direction) if self.sim.gravity else (0.0, 0.0)
        return Load(g, ls.force, ls.torque, ls.tissue_stiffness, ls.tissue_damping,
                    tuple(self.path.rcm))  # fmt: skip

    def has_load(self) -> bool:
        """Gravity, a payload or a tool load acts (the paper's model leaves them out)."""
        return not self.load().is_none() or self.load_settings.payload > 0

    @property
    def duration(self) -> float:
        """Simulated time of the run [s]."""
        if self.sim.duration == "path":
            return self.path.end_time + self.sim.hold_time
        return float(self.sim.duration)

    def controller_section(self) -> dict[str, Any]:
        """The ``[controller]`` table as resolved: law, its keys, then the kept other keys."""
        return {"law": self.controller.law, **self.controller.to_dict(),
                **plain(self.controller_extra)}  # fmt: skip

    def settings_as(self, law: str) -> LawSettings:
        """The ``[controller]`` section read by another law's settings class (the keys that
        law declares; defaults for the others), e.g. the plan settings of a scenario whose law
        is not ``global_plan``. The scenario's own law gives ``controller``."""
        if law == self.controller.law:
            return self.controller
        cls = registry.law_entry(law).settings
        return cls.from_mapping(only(self.controller_section(), cls.keys), self.source)

    def cost_settings(self, cost: str) -> CostSettings:
        """Settings of a cost from the ``[controller]`` section: the law's own when it uses
        that cost, else the cost's keys found in the section (e.g. ``p1``, ``p2`` of h_a)."""
        own = self.controller.objective()
        if own is not None and own.cost == cost:
            return own
        cls = registry.cost_entry(cost).settings
        return cls.from_mapping(only(self.controller_section(), cls.keys), self.source)

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario as plain data (what scenario.toml holds)."""
        tables = {n: d for n, s in self.sections.items() if (d := s.written()) is not None}
        tables |= {
            "controller": self.controller_section(),
            "compare": {"variant": [{"name": v.name, "set": dict(v.set)} for v in self.variants]},
            "published": {k: dict(v) for k, v in self.published.items()},
        }
        head = {"plugins": list(self.plugins)} if self.plugins else {}
        return head | {
            "name": self.name,
            "description": self.description,
            "seed": self.seed,
            "robot": self.params.to_dict(),  # a stack: its [[robot.stage]] tables
            **{k: tables.pop(k) for k in _WRITE_ORDER if k in tables},
            **tables,  # the sections added since: last
        }

    def to_toml(self) -> str:
        """The resolved scenario as TOML; loading it gives back an equal scenario."""
        head = f"# resolved scenario {self.name!r} (hash {self.hash()[:12]})\n"
        return head + tomlio.dumps(self.to_dict())

    def hash(self) -> str:
        """SHA-256 of the resolved settings that determine the numbers (not name/description)."""
        d = self.to_dict()
        for k in ("name", "description", "compare", "published"):
            d.pop(k)
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()

    def with_overrides(self, overrides: Mapping[str, Any]) -> Scenario:
        """A new scenario with dotted-key overrides applied and validated again."""
        return scenario_from_dict(apply_overrides(self.to_dict(), overrides, self.source),
                                  self.source)  # fmt: skip


# --- parsing ---------------------------------------------------------------------------
_TOP = {"name", "description", "seed", "plugins", "robot", "controller", "compare", "published"}
# the order of the tables in a resolved file, as older versions wrote it (same bytes)
_WRITE_ORDER = ("rcm", "path", "reference", "sim", "initial", "controller", "feedback", "compare",
                "published")  # fmt: skip


def scenario_from_dict(data: Mapping[str, Any], where: str = "<dict>") -> Scenario:
    """Build and validate a Scenario from parsed TOML data.

    Raises:
        ConfigError: naming file, key, value and the allowed range, before any simulation.
    """
    top = _TOP | set(section_names())
    extra = sorted(set(data) - top)
    if extra:
        raise ConfigError(
            f"{where}: unknown key {extra[0]}; valid top-level keys: {', '.join(sorted(top))}"
        )
    name, description, seed = _top(data, where)
    plugins = load_plugins(data.get("plugins", []), where)
    data = resolve_robot(data, where)  # robot.file read in, robot.set applied
    params = read_robot(data.get("robot", {}), where)
    sections = read_sections(data, where)
    period = 1.0 / sections["sim"].control_rate
    controller, extra = read_controller(data.get("controller", {}), params, period, where)
    variants = _variants(data.get("compare", {}), controller, where)
    published = _published(data.get("published", {}), variants, where)
    scenario = Scenario(name, description, seed, params, sections, controller, variants,
                        published, where, extra, plugins)  # fmt: skip
    check_scenario(scenario)
    return scenario


def _top(data: Mapping[str, Any], where: str) -> tuple[str, str, int]:
    """name (a folder name; default: the file's stem), description and seed."""
    top = checks.TableReader(
        {k: data[k] for k in ("name", "description", "seed") if k in data}, "", where
    )
    name = top.string("name", Path(where).stem if where != "<dict>" else "scenario")
    if not _is_folder_name(name):
        raise top.fail("name", name, "a folder name: 1 to 100 characters, no / \\ or control "
                       "characters, not . or .. (results/<name>/ is written)")  # fmt: skip
    seed = checks.integer(top.get("seed", 0), "seed", where, lo=0)
    return name, top.string("description", ""), seed


def _published(table: Any, variants: tuple[Variant, ...], where: str) -> dict:
    """``[published.<variant>]``: finite numbers, for variants that exist."""
    if not isinstance(table, Mapping) or not all(
        isinstance(v, Mapping) and all(_is_finite_number(x) for x in v.values())
        for v in table.values()
    ):
        raise ConfigError(f"{where}: [published.<variant>] tables must hold finite numbers")
    names = {v.name for v in variants}
    for k in table:
        if k not in names:
            raise ConfigError(
                f"{where}: published.{k}: no such variant; variants: {', '.join(sorted(names))}"
            )
    return {k: dict(v) for k, v in table.items()}


def _is_finite_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _is_folder_name(name: str) -> bool:
    """A name usable as one folder (no path separators, no escape from results/)."""
    return (
        0 < len(name) <= 100
        and name not in (".", "..")
        and not any(c in "/\\" or not c.isprintable() for c in name)
    )


def _variants(data: Any, controller: LawSettings, where: str) -> tuple[Variant, ...]:
    r = checks.TableReader(data, "compare", where)
    items = r.get("variant", None)
    r.done()
    if items is None:  # k = 0 (Eq. 13) against the scenario as written; else as written only
        if "k" in type(controller).specs():
            return (Variant("k0", {"controller.k": 0.0}), Variant(f"k{controller.k:g}", {}))
        return (Variant(controller.law, {}),)
    if not isinstance(items, list) or not items:
        raise r.fail("variant", items, "an array of [[compare.variant]] tables")
    out = []
    for i, it in enumerate(items):
        vr = checks.TableReader(it, f"compare.variant[{i}]", where)
        name = vr.string("name", "")
        if not _is_folder_name(name) or not all(c.isalnum() or c in "_-." for c in name):
            raise vr.fail("name", name, "a non-empty name of letters, digits, _ - . (not . or ..)")
        sets = vr.get("set", {})
        if not isinstance(sets, Mapping):
            raise vr.fail("set", sets, 'a table of "dotted.key" = value')
        vr.done()
        out.append(Variant(name, dict(sets)))
    if len({v.name for v in out}) != len(out):
        raise ConfigError(f"{where}: compare.variant names must be unique")
    return tuple(out)


def load_scenario(path: str | Path, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Read (resolving ``extends``), override and validate a scenario file.

    Args:
        path: The TOML file.
        overrides: Dotted keys -> values (``--set``), applied before validation.
    """
    path = Path(path)
    data, files = resolve_extends(path)
    data = resolve_robot(data, str(path))  # before the overrides: they may change its keys
    if overrides:
        if "robot.file" in overrides:  # a new robot first: the other robot keys then apply to it
            first = {"robot.file": overrides["robot.file"]}
            data = resolve_robot(apply_overrides(data, first, str(path)), str(path))
            overrides = {k: v for k, v in overrides.items() if k != "robot.file"}
        data = apply_overrides(data, overrides, str(path))
    try:
        return scenario_from_dict(data, str(path))
    except ConfigError as e:
        if len(files) == 1:
            raise
        chain = " -> ".join(str(f) for f in files)
        raise ConfigError(f"{e} (the key may come from a base file: {chain})") from None


def _check_stack(scenario: Scenario) -> None:
    """A stack must span the task (rank J = 3); gravity and loads act on any stack
    (``controllers.model.equilibrium``), and so do both drive models."""
    from controllers.model.stack_kinematics import task_problem

    where, st = scenario.source, scenario.params
    problem = task_problem(st)
    if problem:
        raise ConfigError(f"{where}: robot: this stack cannot span the task (x, y, phi): "
                          f"{problem} (it can still be validated and viewed: tensegrity-sim "
                          "validate --params ROBOT.toml, tensegrity-sim model)")  # fmt: skip
    if getattr(scenario.controller, "model", "free") != "free":
        raise ConfigError(f"{where}: controller.model = {scenario.controller.model!r}: on a "
                          f"stack law {scenario.controller.law!r} takes model = 'free' (its "
                          "loaded and shape-lag models are the paper robot's); Eq. 14 on a "
                          "stack's loaded model is law 'gravity_aware'")  # fmt: skip
    cost = getattr(scenario.controller, "cost", None)
    if cost is not None:  # a cost defined for the paper's robot only refuses the stack
        from controllers.laws.registry import make_cost

        try:
            make_cost(cost, st)
        except ConfigError as e:
            raise ConfigError(f"{where}: {e}") from None


def check_scenario(scenario: Scenario) -> None:
    """Checks that need the kinematics: the path is reachable and a given q0 is admissible
    (a stack: also that it spans the task)."""
    from controllers.model import kinematics, stack_statics
    from tensegrity_sim.config.reachability import check_path_reachable
    from tensegrity_sim.config.tension import check_tension_feasible

    if isinstance(scenario.params, Stack):
        _check_stack(scenario)
    check_path_reachable(scenario.path, scenario.params, scenario.source)
    check_tension_feasible(scenario)
    ex = scenario.path.excitation
    if ex is not None:
        w = scenario.path.waypoints[0]
        for dr, dp in ex.extremes():
            check_path_reachable(
                RcmPath((w, Waypoint(w.R0 + dr, w.phi, "R0 extreme"),
                         Waypoint(w.R0 + dr, w.phi + dp, "reference extreme")) if dr and dp
                        else (w, Waypoint(w.R0 + dr, w.phi + dp, "reference extreme")),
                        1.0, scenario.path.rcm, scenario.path.convention),
                scenario.params, f"{scenario.source}: [reference]",
            )  # fmt: skip
    if scenario.initial.rule == "given":
        p = scenario.params
        n, what = (p.n_actuators, p.label()) if isinstance(p, Stack) else (4, "paper's robot")
        if len(scenario.initial.q) != n:
            raise ConfigError(f"{scenario.source}: initial.q = {list(scenario.initial.q)}: "
                              f"allowed an array of {n} lengths [m] for this {what}")  # fmt: skip
        admissibility = stack_statics.admissibility if isinstance(p, Stack) else (
            kinematics.admissibility)  # fmt: skip
        problems = admissibility(scenario.initial.q, scenario.params)
        if problems:
            raise ConfigError(
                f"{scenario.source}: initial.q = {list(scenario.initial.q)} is not admissible: "
                + "; ".join(problems)
            )
