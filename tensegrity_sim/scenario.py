"""Scenarios: TOML files loaded into frozen dataclasses, validated before any simulation.

A scenario file has the sections below (all SI, angles in rad; only the controller's gains
may be given in the paper's units, converted once by ``controllers.units``)::

    name, description, seed
    [robot]            Params fields (Table 1 unless overridden)
    [rcm]              point = [x, y] [m]; convention = "paper" | "normal"
    [path]             speed [m/s]; [[path.waypoint]] name, R0 [m], phi [rad]
    [sim]              timestep [s], control_rate [Hz], settle_time [s], hold_time [s],
                       duration = "path" | seconds, gravity
    [initial]          rule = "optimal" | "given"; cost; q = [4 lengths] for "given"
    [controller]       law, units = "paper" | "si", P = [3 gains], k, cost, p1, p2,
                       feedforward, damping, speed_limit
    [feedback]         kind = "joint" | "pose", noise_position [m], noise_angle [rad]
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

Every problem is a ConfigError naming the file, the dotted key, the value and what is allowed.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from controllers import tomlio
from controllers.errors import ConfigError
from controllers.params import Params, params_from_mapping
from tensegrity_sim.path import CONVENTIONS, RcmPath, Waypoint

__all__ = [
    "ControllerSettings",
    "FeedbackSettings",
    "InitialSettings",
    "Scenario",
    "SimSettings",
    "Variant",
    "apply_overrides",
    "check_scenario",
    "load_scenario",
    "parse_override",
    "scenario_from_dict",
]

LAWS = ("pinv", "gradient_projection", "sns", "global_plan")
COST_NAMES = ("joint_limits", "spring_energy", "distance_to_limits")
FEEDBACK = ("joint", "pose")
INITIAL_RULES = ("optimal", "given")
UNITS = ("paper", "si")


@dataclass(frozen=True)
class SimSettings:
    """How the physics and the control loop run.

    Attributes:
        timestep: Physics time step [s].
        control_rate: Controller frequency [Hz]; must divide 1/timestep.
        settle_time: Time the reference is held at the first waypoint before moving [s].
        hold_time: Time the reference is held at the last waypoint after the path [s].
        duration: ``"path"`` (settle + path + hold) or a fixed duration [s].
        gravity: Gravity on (the paper neglects it).
    """

    timestep: float = 5e-4
    control_rate: float = 500.0
    settle_time: float = 0.0
    hold_time: float = 0.0
    duration: float | str = "path"
    gravity: bool = False

    @property
    def substeps(self) -> int:
        """Physics steps per control tick."""
        return round(1.0 / (self.control_rate * self.timestep))


@dataclass(frozen=True)
class InitialSettings:
    """Initial configuration rule.

    Attributes:
        rule: ``"optimal"``: the q at the first waypoint minimising ``cost`` subject to
            forward(q) = x*; ``"given"``: ``q`` as written.
        cost: Secondary cost minimised by the ``optimal`` rule.
        q: Initial actuator lengths [m] for the ``given`` rule.
    """

    rule: str = "optimal"
    cost: str = "joint_limits"
    q: tuple[float, float, float, float] | None = None


@dataclass(frozen=True)
class ControllerSettings:
    """The redundancy-resolution law and its settings.

    Attributes:
        law: ``"pinv"`` (Eq. 13), ``"gradient_projection"`` (Eq. 14), ``"sns"`` (Eq. 14 with
            the joint limits as hard constraints: saturation in the null space, task scaled
            and reported when infeasible) or ``"global_plan"`` (Eq. 13 plus null-space tracking
            of a self-motion planned offline over the whole path, ``tensegrity_sim.plan``).
        units: ``"paper"`` (P acts on errors in mm and deg, k in the paper's units) or ``"si"``.
        P: Magnitudes of the diagonal of -P (x, y, phi).
        k: Null-space gain (0 gives Eq. 13).
        cost: Secondary cost h for Eq. 14.
        p1: Weight of the bar actuators in h_a (Eq. 15).
        p2: Weight of the cable actuators in h_a (Eq. 15).
        feedforward: Add J^+ xdot* (off in the paper).
        damping: Damped-least-squares factor lambda (0: plain pseudo-inverse).
        speed_limit: Largest actuator speed [m/s]: one value for all, or 4 (b1, b2, c1, c2);
            0 means none (``sns`` then uses its own 20 mm/s bound).
        margin: Distance kept from the joint limits by ``sns`` and by the plan [m].
        spring_margin: Distance kept from the spring ranges by ``sns`` [m].
        horizon: Time within which ``sns`` lets an actuator reach its limit [s].
        k_q: Null-space gain of ``global_plan`` towards the planned q*(t) [1/s].
        plan_dt: Time step of the plan's grid along the path [s].
        plan_n_a: Grid points over the self-motion parameter a at each plan step.
        plan_qdot_max: Largest actuator speed the plan may ask for [m/s].
    """

    law: str = "gradient_projection"
    units: str = "paper"
    P: tuple[float, float, float] = (2.0, 2.0, 0.1)
    k: float = 1e6
    cost: str = "joint_limits"
    p1: float = 1.0
    p2: float = 1.0
    feedforward: bool = False
    damping: float = 0.0
    speed_limit: float | tuple[float, float, float, float] = 0.0
    margin: float = 1e-3
    spring_margin: float = 1e-3
    horizon: float = 0.02
    k_q: float = 2.0
    plan_dt: float = 0.1
    plan_n_a: int = 401
    plan_qdot_max: float = 0.02

    def speed_limit_si(self) -> float | tuple[float, ...] | None:
        """The speed limit for the controller [m/s], None when off."""
        v = self.speed_limit
        if isinstance(v, tuple):
            return v if any(v) else None
        return v or None

    def gains_si(self) -> tuple[float, float, float]:
        """Diagonal of -P in SI [1/s] (conversion in controllers.units)."""
        from controllers import units

        return tuple(units.gains_from_paper(self.P)) if self.units == "paper" else self.P

    def k_si(self) -> float:
        """k in SI (m^2/s for h_a; m/(N s) for the spring energy)."""
        from controllers import units

        return units.k_from_paper(self.k, self.cost) if self.units == "paper" else self.k


@dataclass(frozen=True)
class FeedbackSettings:
    """Pose feedback.

    Attributes:
        kind: ``"joint"``: forward(measured lengths); ``"pose"``: the simulation's pose.
        noise_position: Std of Gaussian noise added to x, y of ``pose`` feedback [m].
        noise_angle: Std of Gaussian noise added to phi of ``pose`` feedback [rad].
    """

    kind: str = "joint"
    noise_position: float = 0.0
    noise_angle: float = 0.0


@dataclass(frozen=True)
class Variant:
    """A named set of overrides for ``compare`` (dotted keys -> values)."""

    name: str
    set: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Scenario:
    """A complete, validated scenario (every setting as used)."""

    name: str
    description: str
    seed: int
    params: Params
    path: RcmPath
    sim: SimSettings
    initial: InitialSettings
    controller: ControllerSettings
    feedback: FeedbackSettings
    variants: tuple[Variant, ...]
    published: Mapping[str, Mapping[str, float]]
    source: str = "<dict>"

    @property
    def duration(self) -> float:
        """Simulated time of the run [s]."""
        if self.sim.duration == "path":
            return self.path.end_time + self.sim.hold_time
        return float(self.sim.duration)

    def to_dict(self) -> dict[str, Any]:
        """The resolved scenario as plain data (what scenario.toml holds)."""
        return {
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
            "sim": _asdict(self.sim),
            "initial": {k: v for k, v in _asdict(self.initial).items() if v is not None},
            "controller": _asdict(self.controller),
            "feedback": _asdict(self.feedback),
            "compare": {"variant": [{"name": v.name, "set": dict(v.set)} for v in self.variants]},
            "published": {k: dict(v) for k, v in self.published.items()},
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


def _asdict(obj: Any) -> dict[str, Any]:
    return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(obj).items()}


# --- parsing ---------------------------------------------------------------------------
_TOP = {"name", "description", "seed", "robot", "rcm", "path", "sim", "initial", "controller",
        "feedback", "compare", "published"}  # fmt: skip


class _Reader:
    """Reads one table with typed getters that name file, key and allowed values."""

    def __init__(self, data: Mapping[str, Any], section: str, where: str) -> None:
        if not isinstance(data, Mapping):
            raise ConfigError(f"{where}: [{section}] must be a table, got {data!r}")
        self.data, self.section, self.where = dict(data), section, where
        self.used: set[str] = set()

    def _key(self, k: str) -> str:
        return f"{self.section}.{k}" if self.section else k

    def fail(self, k: str, v: Any, allowed: str) -> ConfigError:
        return ConfigError(f"{self.where}: {self._key(k)} = {v!r}: allowed {allowed}")

    def get(self, k: str, default: Any) -> Any:
        self.used.add(k)
        return self.data.get(k, default)

    def number(self, k: str, default: float | None, lo: float = -math.inf,
               hi: float = math.inf, lo_open: bool = False, unit: str = "") -> float:  # fmt: skip
        """A number in [lo, hi] (or (lo, hi]); default None makes the key required."""
        v = self.get(k, default)
        rng = f"{'(' if lo_open else '['}{lo:g}, {hi:g}]{' ' + unit if unit else ''}"
        if v is None:
            raise ConfigError(f"{self.where}: {self._key(k)} is missing: give a number in {rng}")
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.fail(k, v, f"a number in {rng}")
        v = float(v)
        if not math.isfinite(v) or v < lo or v > hi or (lo_open and v == lo):
            raise self.fail(k, v, f"a number in {rng}")
        return v

    def boolean(self, k: str, default: bool) -> bool:
        v = self.get(k, default)
        if not isinstance(v, bool):
            raise self.fail(k, v, "true or false")
        return v

    def choice(self, k: str, default: str, choices: tuple[str, ...]) -> str:
        v = self.get(k, default)
        if v not in choices:
            raise self.fail(k, v, "one of " + ", ".join(repr(c) for c in choices))
        return v

    def string(self, k: str, default: str) -> str:
        v = self.get(k, default)
        if not isinstance(v, str):
            raise self.fail(k, v, "a string")
        return v

    def vector(self, k: str, default: Any, n: int, unit: str = "") -> tuple[float, ...] | None:
        v = self.get(k, default)
        if v is None:
            return None
        ok = isinstance(v, list | tuple) and len(v) == n
        ok = ok and all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
        if not ok or not all(math.isfinite(x) for x in v):
            raise self.fail(
                k, v, f"an array of {n} finite numbers{' [' + unit + ']' if unit else ''}"
            )
        return tuple(float(x) for x in v)

    def done(self) -> None:
        extra = sorted(set(self.data) - self.used)
        if extra:
            raise ConfigError(
                f"{self.where}: unknown key {self._key(extra[0])!s}; valid keys in "
                f"[{self.section}]: {', '.join(sorted(self.used))}"
            )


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
    top = _Reader({k: data[k] for k in ("name", "description", "seed") if k in data}, "", where)
    name = top.string("name", Path(where).stem if where != "<dict>" else "scenario")
    if not _is_folder_name(name):
        raise top.fail("name", name, "a folder name: 1 to 100 characters, no / \\ or control "
                       "characters, not . or .. (results/<name>/ is written)")  # fmt: skip
    description = top.string("description", "")
    seed = top.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise top.fail("seed", seed, "an integer >= 0")

    robot = data.get("robot", {})
    if not isinstance(robot, Mapping):
        raise ConfigError(f"{where}: [robot] must be a table of Params fields")
    params = _params(robot, where)

    r = _Reader(data.get("rcm", {}), "rcm", where)
    rcm = r.vector("point", [0.0, 0.5], 2, "m")
    convention = r.choice("convention", "paper", CONVENTIONS)
    r.done()

    s = _Reader(data.get("sim", {}), "sim", where)
    timestep = s.number("timestep", 5e-4, 1e-5, 5e-3, unit="s")
    rate = s.number("control_rate", 500.0, 1.0, 1.0 / timestep, unit="Hz")
    ratio = 1.0 / (rate * timestep)
    if abs(ratio - round(ratio)) > 1e-9:
        raise s.fail("control_rate", rate, f"a divisor of 1/timestep = {1 / timestep:g} Hz")
    settle = s.number("settle_time", 0.0, 0.0, 600.0, unit="s")
    hold = s.number("hold_time", 0.0, 0.0, 600.0, unit="s")
    duration = s.get("duration", "path")
    if duration != "path" and (
        isinstance(duration, bool) or not isinstance(duration, int | float) or not duration > 0
    ):
        raise s.fail("duration", duration, '"path" or a duration > 0 [s]')
    sim = SimSettings(timestep, rate, settle, hold, duration if duration == "path" else
                      float(duration), s.boolean("gravity", False))  # fmt: skip
    s.done()

    pr = _Reader(data.get("path", {}), "path", where)
    speed = pr.number("speed", 0.005, 0.0, 1.0, lo_open=True, unit="m/s")
    wps = pr.get("waypoint", None)
    if not isinstance(wps, list) or len(wps) < 2:
        raise pr.fail("waypoint", wps, "an array of at least two [[path.waypoint]] tables")
    waypoints = []
    for i, w in enumerate(wps):
        wr = _Reader(w, f"path.waypoint[{i}]", where)
        wname = wr.string("name", f"W{i}")
        R0 = wr.number("R0", None, 0.0, 10.0, lo_open=True, unit="m")
        phi = wr.number("phi", None, -math.pi, math.pi, unit="rad")
        wr.done()
        waypoints.append(Waypoint(R0, phi, wname))
    pr.done()
    try:
        path = RcmPath(tuple(waypoints), speed, rcm, convention, start_time=settle)
    except ConfigError as e:  # the path's own checks name no file
        raise ConfigError(f"{where}: {e}") from None

    ir = _Reader(data.get("initial", {}), "initial", where)
    rule = ir.choice("rule", "optimal", INITIAL_RULES)
    icost = ir.choice("cost", "joint_limits", COST_NAMES)
    q0 = ir.vector("q", None, 4, "m")
    if rule == "given" and q0 is None:
        raise ir.fail("q", None, 'an array of 4 lengths [m] when rule = "given"')
    ir.done()
    initial = InitialSettings(rule, icost, q0)

    cr = _Reader(data.get("controller", {}), "controller", where)
    controller = ControllerSettings(
        law=cr.choice("law", "gradient_projection", LAWS),
        units=cr.choice("units", "paper", UNITS),
        P=cr.vector("P", [2.0, 2.0, 0.1], 3),
        k=cr.number("k", 1e6, 0.0),
        cost=cr.choice("cost", "joint_limits", COST_NAMES),
        p1=cr.number("p1", 1.0, 0.0),
        p2=cr.number("p2", 1.0, 0.0),
        feedforward=cr.boolean("feedforward", False),
        damping=cr.number("damping", 0.0, 0.0, 1.0),
        speed_limit=_speed_limit(cr),
        margin=cr.number("margin", 1e-3, 0.0, 0.05, unit="m"),
        spring_margin=cr.number("spring_margin", 1e-3, 0.0, 0.05, unit="m"),
        horizon=cr.number("horizon", 0.02, 0.0, 10.0, lo_open=True, unit="s"),
        k_q=cr.number("k_q", 2.0, 0.0, 1e3, unit="1/s"),
        plan_dt=cr.number("plan_dt", 0.1, 0.0, 10.0, lo_open=True, unit="s"),
        plan_n_a=_integer(cr, "plan_n_a", 401, 3, 100_000),
        plan_qdot_max=cr.number("plan_qdot_max", 0.02, 0.0, 1.0, lo_open=True, unit="m/s"),
    )
    if controller.law == "sns" and controller.horizon < 1.0 / sim.control_rate:
        period = f">= one control period 1/control_rate = {1 / sim.control_rate:g} s"
        raise cr.fail("horizon", controller.horizon, period)
    if any(g <= 0 for g in controller.P):
        raise cr.fail("P", list(controller.P), "three gains > 0 (P = -diag(P) is negative)")
    cr.done()

    fr = _Reader(data.get("feedback", {}), "feedback", where)
    feedback = FeedbackSettings(
        fr.choice("kind", "joint", FEEDBACK),
        fr.number("noise_position", 0.0, 0.0, 0.01, unit="m"),
        fr.number("noise_angle", 0.0, 0.0, 0.1, unit="rad"),
    )
    if feedback.kind == "joint" and (feedback.noise_position or feedback.noise_angle):
        raise fr.fail("kind", "joint", '"pose" when noise is set (joint feedback is exact)')
    fr.done()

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
        published, where,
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


def _integer(r: _Reader, k: str, default: int, lo: int, hi: int) -> int:
    v = r.get(k, default)
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise r.fail(k, v, f"an integer in [{lo}, {hi}]")
    return v


def _speed_limit(r: _Reader) -> float | tuple[float, float, float, float]:
    v = r.data.get("speed_limit", 0.0)
    if isinstance(v, list):
        lims = r.vector("speed_limit", None, 4, "m/s")
        if any(x < 0 for x in lims) or (any(lims) and not all(lims)):
            raise r.fail("speed_limit", v, "4 speeds > 0 [m/s] (or 0 for no limit)")
        return lims
    return r.number("speed_limit", 0.0, 0.0, unit="m/s")


def _params(robot: Mapping[str, Any], where: str) -> Params:
    try:
        return params_from_mapping(robot, where=f"{where}: ")
    except ConfigError as e:
        raise ConfigError(str(e).replace("params.", "robot.")) from None


def _variants(data: Any, controller: ControllerSettings, where: str) -> tuple[Variant, ...]:
    r = _Reader(data, "compare", where)
    items = r.get("variant", None)
    r.done()
    if items is None:
        return (Variant("k0", {"controller.k": 0.0}), Variant(f"k{controller.k:g}", {}))
    if not isinstance(items, list) or not items:
        raise r.fail("variant", items, "an array of [[compare.variant]] tables")
    out = []
    for i, it in enumerate(items):
        vr = _Reader(it, f"compare.variant[{i}]", where)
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
    """Deep copy of data with dotted keys set (unknown sections/keys are caught by validation)."""
    out = copy.deepcopy(dict(data))
    for key, value in overrides.items():
        parts = key.split(".")
        node = out
        for p in parts[:-1]:
            nxt = node.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise ConfigError(f"{where}: override {key}: {p} is not a table")
            node = nxt
        node[parts[-1]] = value
    return out


def _merge(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    """``top`` merged into ``base``: tables merge key by key, anything else replaces."""
    out = copy.deepcopy(dict(base))
    for k, v in top.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _resolve_extends(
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
    base_data, files = _resolve_extends(base_path, chain)
    return _merge(base_data, data), files


def load_scenario(path: str | Path, overrides: Mapping[str, Any] | None = None) -> Scenario:
    """Read (resolving ``extends``), override and validate a scenario file.

    Args:
        path: The TOML file.
        overrides: Dotted keys -> values (``--set``), applied before validation.
    """
    path = Path(path)
    data, files = _resolve_extends(path)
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
    from controllers import kinematics
    from tensegrity_sim.reachability import check_path_reachable

    check_path_reachable(scenario.path, scenario.params, scenario.source)
    if scenario.initial.rule == "given":
        problems = kinematics.admissibility(scenario.initial.q, scenario.params)
        if problems:
            raise ConfigError(
                f"{scenario.source}: initial.q = {list(scenario.initial.q)} is not admissible: "
                + "; ".join(problems)
            )
