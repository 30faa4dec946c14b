"""Scenarios: TOML files loaded into frozen dataclasses, validated before any simulation.

A scenario file has the sections below (all SI, angles in rad; only the controller's gains
may be given in the paper's units, converted once by ``controllers.laws.units``)::

    name, description, seed, plugins = ["module", "module:function"]
    [robot]            Params fields (Table 1 unless overridden)
    [rcm]              point = [x, y] [m]; convention = "paper" | "normal"
    [path]             speed [m/s]; [[path.waypoint]] name, R0 [m], phi [rad]
    [reference]        kind = "path" (default) | "step" | "chirp" about the first waypoint:
                       R0_amplitude [m], phi_amplitude [rad], start [s], duration [s],
                       f0, f1 [Hz] (chirp); written back only when not "path"
    [sim]              timestep [s], control_rate [Hz], settle_time [s], hold_time [s],
                       duration = "path" | seconds, gravity
    [initial]          rule = "optimal" | "given"; cost; q = [4 lengths] for "given"
    [controller]       law = a registered law; the rest are that law's keys (its settings
                       class, ``controllers.laws.registry``), e.g. units, P, k, cost, p1, p2
    [feedback]         kind = "joint" | "pose", noise_position [m], noise_angle [rad],
                       latency [s] (a multiple of the control period)
    [load]             payload [kg] at O_m, gravity_direction [rad] (with sim.gravity),
                       force [N, N] and torque [N m] at O_m, tissue_stiffness [N/m],
                       tissue_damping [N s/m] (a spring at the RCM point; controllers.model.loads)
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

The ``[controller]`` section is read by the law's settings class (looked up by ``law`` in the
registry). Keys of *other* registered laws and costs are accepted, validated by their owner and
kept (``Scenario.controller_extra``), so that a variant may switch ``law`` on a base file written
for another law, and resolved files of every version load; any other key is an error listing the
law's keys. ``plugins`` names modules to import (``"module"``) or functions to call
(``"module:function"``) before the sections are read: that is how a plug-in law or cost is
registered for a scenario, in this process and in every worker (docs/plugins.md).
"""

from __future__ import annotations

import hashlib
import importlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from controllers.errors import ConfigError
from controllers.laws import registry
from controllers.laws.settings import CostSettings, LawSettings, Setting

# importing the package registers the built-in laws and costs (controllers/__init__)
from controllers.model import checks, tomlio
from controllers.model.inertia import MassModel
from controllers.model.loads import Load, gravity_vector
from controllers.model.params import Params, params_from_mapping
from tensegrity_sim.config.files import apply_overrides, parse_override, resolve_extends
from tensegrity_sim.config.path import CONVENTIONS, EXCITATIONS, Excitation, RcmPath, Waypoint
from tensegrity_sim.config.sections import (
    DEFAULT_LAW,
    FEEDBACK,
    INITIAL_RULES,
    FeedbackSettings,
    InitialSettings,
    LoadSettings,
    SimSettings,
    Variant,
    asdict_plain,
    plain,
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


@dataclass(frozen=True)
class Scenario:
    """A complete, validated scenario (every setting as used).

    Attributes:
        controller: The law's settings (``controller.law`` is its registry name).
        controller_extra: Keys of the ``[controller]`` section that belong to other laws or
            costs (validated by their owner, unused by this law, written back).
        plugins: Modules (or "module:function") imported before reading the sections.
    """

    name: str
    description: str
    seed: int
    params: Params
    path: RcmPath
    sim: SimSettings
    initial: InitialSettings
    controller: LawSettings
    feedback: FeedbackSettings
    variants: tuple[Variant, ...]
    published: Mapping[str, Mapping[str, float]]
    source: str = "<dict>"
    controller_extra: Mapping[str, Any] = field(default_factory=dict)
    plugins: tuple[str, ...] = ()
    load_settings: LoadSettings = field(default_factory=LoadSettings)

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
        return cls.from_mapping(_only(self.controller_section(), cls.keys), self.source)

    def cost_settings(self, cost: str) -> CostSettings:
        """Settings of a cost from the ``[controller]`` section: the law's own when it uses
        that cost, else the cost's keys found in the section (e.g. ``p1``, ``p2`` of h_a)."""
        own = self.controller.objective()
        if own is not None and own.cost == cost:
            return own
        cls = registry.cost_entry(cost).settings
        return cls.from_mapping(_only(self.controller_section(), cls.keys), self.source)

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario as plain data (what scenario.toml holds)."""
        head = {"plugins": list(self.plugins)} if self.plugins else {}
        return head | {
            "name": self.name,
            "description": self.description,
            "seed": self.seed,
            "robot": self.params.to_dict(),
            "rcm": {"point": list(self.path.rcm), "convention": self.path.convention},
            "path": {
                "speed": self.path.speed,
                "waypoint": [
                    {"name": w.name, "R0": w.R0, "phi": w.phi} for w in self.path.waypoints
                ],
            },
            **self._reference_dict(),
            "sim": asdict_plain(self.sim),
            "initial": {k: v for k, v in asdict_plain(self.initial).items() if v is not None},
            "controller": self.controller_section(),
            "feedback": self.feedback.to_dict(),
            "compare": {"variant": [{"name": v.name, "set": dict(v.set)} for v in self.variants]},
            "published": {k: dict(v) for k, v in self.published.items()},
        } | ({"load": asdict_plain(self.load_settings)} if self.load_settings != LoadSettings()
             else {})  # fmt: skip

    def _reference_dict(self) -> dict[str, Any]:
        """``{"reference": ...}`` for a step or chirp; nothing for the path (older hashes)."""
        ex = self.path.excitation
        return {} if ex is None else {"reference": asdict_plain(ex)}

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


def _only(section: dict[str, Any], keys: Any) -> dict[str, Any]:
    """The entries of a ``[controller]`` table whose keys ``keys(table)`` lists."""
    section = {k: v for k, v in section.items() if k != "law"}
    wanted = set(keys(section))
    return {k: v for k, v in section.items() if k in wanted}


# --- parsing ---------------------------------------------------------------------------
_TOP = {"name", "description", "seed", "plugins", "robot", "rcm", "path", "reference", "sim",
        "initial",
        "controller", "feedback", "compare", "published", "load"}  # fmt: skip


def scenario_from_dict(data: Mapping[str, Any], where: str = "<dict>") -> Scenario:
    """Build and validate a Scenario from parsed TOML data.

    Raises:
        ConfigError: naming file, key, value and the allowed range, before any simulation.
    """
    extra = sorted(set(data) - _TOP)
    if extra:
        raise ConfigError(
            f"{where}: unknown key {extra[0]}; valid top-level keys: {', '.join(sorted(_TOP))}"
        )
    top = checks.TableReader(
        {k: data[k] for k in ("name", "description", "seed") if k in data}, "", where
    )
    name = top.string("name", Path(where).stem if where != "<dict>" else "scenario")
    if not _is_folder_name(name):
        raise top.fail("name", name, "a folder name: 1 to 100 characters, no / \\ or control "
                       "characters, not . or .. (results/<name>/ is written)")  # fmt: skip
    description = top.string("description", "")
    seed = checks.integer(top.get("seed", 0), "seed", where, lo=0)
    plugins = _load_plugins(data.get("plugins", []), where)

    robot = data.get("robot", {})
    if not isinstance(robot, Mapping):
        raise ConfigError(f"{where}: [robot] must be a table of Params fields")
    params = _params(robot, where)

    r = checks.TableReader(data.get("rcm", {}), "rcm", where)
    rcm = r.vector("point", [0.0, 0.5], 2, "m")
    convention = r.choice("convention", "paper", CONVENTIONS)
    r.done()

    s = checks.TableReader(data.get("sim", {}), "sim", where)
    timestep = s.number("timestep", 5e-4, 1e-5, 5e-3, unit="s")
    rate = s.number("control_rate", 500.0, 1.0, 1.0 / timestep, unit="Hz")
    ratio = 1.0 / (rate * timestep)
    if abs(ratio - round(ratio)) > 1e-9:
        raise s.fail("control_rate", rate, f"a divisor of 1/timestep = {1 / timestep:g} Hz")
    settle = s.number("settle_time", 0.0, 0.0, 600.0, unit="s")
    hold = s.number("hold_time", 0.0, 0.0, 600.0, unit="s")
    duration = s.get("duration", "path")
    if duration != "path":
        try:
            duration = checks.positive(duration, "sim.duration", where, unit="s")
        except ConfigError:
            raise s.fail("duration", duration, '"path" or a finite duration > 0 s') from None
    sim = SimSettings(timestep, rate, settle, hold, duration if duration == "path" else
                      float(duration), s.boolean("gravity", False))  # fmt: skip
    s.done()

    pr = checks.TableReader(data.get("path", {}), "path", where)
    speed = pr.number("speed", 0.005, 0.0, 1.0, lo_open=True, unit="m/s")
    wps = pr.get("waypoint", None)
    if not isinstance(wps, list) or len(wps) < 2:
        raise pr.fail("waypoint", wps, "an array of at least two [[path.waypoint]] tables")
    waypoints = []
    for i, w in enumerate(wps):
        wr = checks.TableReader(w, f"path.waypoint[{i}]", where)
        wname = wr.string("name", f"W{i}")
        R0 = wr.number("R0", None, 0.0, 10.0, lo_open=True, unit="m")
        phi = wr.number("phi", None, -math.pi, math.pi, unit="rad")
        wr.done()
        waypoints.append(Waypoint(R0, phi, wname))
    pr.done()
    excitation = _excitation(data.get("reference", {}), where)
    try:
        path = RcmPath(tuple(waypoints), speed, rcm, convention, start_time=settle,
                       excitation=excitation)  # fmt: skip
    except ConfigError as e:  # the path's own checks name no file
        raise ConfigError(f"{where}: {e}") from None

    ir = checks.TableReader(data.get("initial", {}), "initial", where)
    rule = ir.choice("rule", "optimal", INITIAL_RULES)
    icost = ir.choice("cost", "joint_limits", registry.cost_names())
    q0 = ir.vector("q", None, 4, "m")
    if rule == "given" and q0 is None:
        raise checks.missing("initial.q", 'an array of 4 lengths [m] when rule = "given"', where)
    ir.done()
    initial = InitialSettings(rule, icost, q0)

    controller, controller_extra = _controller(data.get("controller", {}), params, sim, where)

    fr = checks.TableReader(data.get("feedback", {}), "feedback", where)
    feedback = FeedbackSettings(
        fr.choice("kind", "joint", FEEDBACK),
        fr.number("noise_position", 0.0, 0.0, 0.01, unit="m"),
        fr.number("noise_angle", 0.0, 0.0, 0.1, unit="rad"),
        fr.number("latency", 0.0, 0.0, 1.0, unit="s"),
    )
    if feedback.kind == "joint" and (feedback.noise_position or feedback.noise_angle):
        raise fr.fail("kind", "joint", '"pose" when noise is set (joint feedback is exact)')
    if feedback.kind == "joint" and feedback.latency:
        raise fr.fail("kind", "joint", '"pose" when latency is set (joint feedback is exact)')
    ticks = feedback.latency * rate
    if abs(ticks - round(ticks)) > 1e-6:
        period = f"a multiple of the control period 1/control_rate = {1 / rate:g} s"
        raise fr.fail("latency", feedback.latency, period)
    fr.done()

    lr = checks.TableReader(data.get("load", {}), "load", where)
    load_settings = LoadSettings(
        lr.number("payload", 0.0, 0.0, 10.0, unit="kg"),
        lr.number("gravity_direction", -math.pi / 2, -math.pi, math.pi, unit="rad"),
        lr.vector("force", [0.0, 0.0], 2, "N"),
        lr.number("torque", 0.0, -100.0, 100.0, unit="N m"),
        lr.number("tissue_stiffness", 0.0, 0.0, 1e5, unit="N/m"),
        lr.number("tissue_damping", 0.0, 0.0, 1e4, unit="N s/m"),
    )
    if any(abs(f) > 1000.0 for f in load_settings.force):
        raise lr.fail("force", list(load_settings.force), "two numbers within +-1000 N")
    lr.done()

    variants = _variants(data.get("compare", {}), controller, where)
    published = data.get("published", {})
    if not isinstance(published, Mapping) or not all(
        isinstance(v, Mapping) and all(_is_finite_number(x) for x in v.values())
        for v in published.values()
    ):
        raise ConfigError(f"{where}: [published.<variant>] tables must hold finite numbers")
    names = {v.name for v in variants}
    for k in published:
        if k not in names:
            raise ConfigError(
                f"{where}: published.{k}: no such variant; variants: {', '.join(sorted(names))}"
            )
    published = {k: dict(v) for k, v in published.items()}
    scenario = Scenario(
        name, description, seed, params, path, sim, initial, controller, feedback, variants,
        published, where, controller_extra, plugins, load_settings,
    )  # fmt: skip
    check_scenario(scenario)
    return scenario


def _is_finite_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _is_folder_name(name: str) -> bool:
    """A name usable as one folder (no path separators, no escape from results/)."""
    return (
        0 < len(name) <= 100
        and name not in (".", "..")
        and not any(c in "/\\" or not c.isprintable() for c in name)
    )


def _excitation(table: Any, where: str) -> Excitation | None:
    """The ``[reference]`` section: None for ``kind = "path"`` (no other key allowed then)."""
    r = checks.TableReader(table, "reference", where)
    kind = r.choice("kind", "path", ("path", *EXCITATIONS))
    if kind == "path":
        r.done()
        return None
    ex = Excitation(
        kind,
        r.number("R0_amplitude", 0.0, -0.05, 0.05, unit="m"),
        r.number("phi_amplitude", 0.0, -0.5, 0.5, unit="rad"),
        r.number("start", 0.5, 0.0, 600.0, unit="s"),
        r.number("duration", 3.0, 0.0, 600.0, lo_open=True, unit="s"),
        r.number("f0", 0.1, 0.0, 50.0, lo_open=True, unit="Hz"),
        r.number("f1", 5.0, 0.0, 50.0, lo_open=True, unit="Hz"),
    )
    if not (ex.R0_amplitude or ex.phi_amplitude):
        raise r.fail("R0_amplitude", 0.0, "an amplitude != 0 on R0 or phi (phi_amplitude)")
    r.done()
    return ex


def _load_plugins(names: Any, where: str) -> tuple[str, ...]:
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


def _setting_of(key: str) -> Setting | None:
    """The spec of a ``[controller]`` key declared by any registered law or cost."""
    for name in registry.law_names():
        spec = registry.law_entry(name).settings.specs().get(key)
        if spec is not None:
            return spec
    for name in registry.cost_names():
        spec = registry.cost_entry(name).settings.specs().get(key)
        if spec is not None:
            return spec
    return None


def _controller(
    table: Any, params: Params, sim: SimSettings, where: str
) -> tuple[LawSettings, dict[str, Any]]:
    """The law's settings from ``[controller]``, and the kept keys of other laws and costs."""
    if not isinstance(table, Mapping):
        raise ConfigError(f"{where}: [controller] must be a table, got {table!r}")
    law = checks.choice(table.get("law", DEFAULT_LAW), "controller.law", registry.law_names(),
                        where)  # fmt: skip
    cls = registry.law_entry(law).settings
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
    settings.check_context(params, 1.0 / sim.control_rate, where)
    return settings, extra


def _params(robot: Mapping[str, Any], where: str) -> Params:
    try:
        return params_from_mapping(robot, where=f"{where}: ")
    except ConfigError as e:
        raise ConfigError(str(e).replace("params.", "robot.")) from None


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
    if overrides:
        data = apply_overrides(data, overrides, str(path))
    try:
        return scenario_from_dict(data, str(path))
    except ConfigError as e:
        if len(files) == 1:
            raise
        chain = " -> ".join(str(f) for f in files)
        raise ConfigError(f"{e} (the key may come from a base file: {chain})") from None


def check_scenario(scenario: Scenario) -> None:
    """Checks that need the kinematics: the path is reachable and a given q0 is admissible."""
    from controllers.model import kinematics
    from tensegrity_sim.config.reachability import check_path_reachable

    check_path_reachable(scenario.path, scenario.params, scenario.source)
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
        problems = kinematics.admissibility(scenario.initial.q, scenario.params)
        if problems:
            raise ConfigError(
                f"{scenario.source}: initial.q = {list(scenario.initial.q)} is not admissible: "
                + "; ".join(problems)
            )
