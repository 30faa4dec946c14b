"""The scenario's ``[tension]`` and ``[drive]`` sections, and the check that T_min can be held.

* ``[tension]``: the least pull T_min every cable should keep, ``min_pull`` [N], and an optional
  largest pull ``max_pull`` [N]. Read by the reports (time below T_min, margins), the maps
  (``workspace``) and law ``tension_qp`` alike. Written to a resolved scenario only when set.
* ``[drive]``: how the plant's actuators follow their set-points (``tensegrity_sim.plant``):
  ``model = "hold"`` (the set-point held for the control period, the default and the paper's
  numbers) or ``"ramp"`` (the set-point moves on at the commanded rate across the period,
  cmd_k + qdot_k (t - t_k), at the physics rate), an optional set-point rate limit
  ``velocity_limit`` [m/s] and the actuators' force ranges ``bar_force_limit``,
  ``cable_force_limit`` [N] (200 N, the generated model's). Written only when set.
* ``check_tension_feasible``: with ``tension.min_pull`` set, T_min must not exceed what some
  self-motion can hold at every point of the path (``controllers.model.feasible``, with the
  scenario's loads; on a stack of crosses, whose self-motion has 2N - 3 dimensions, sampled:
  ``controllers.laws.stack_feasible``): else a ConfigError naming the first such point, before
  any simulation.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from controllers.laws import stack_feasible
from controllers.laws.settings import Setting, setting
from controllers.model import checks, stack_statics
from controllers.model.feasible import SelfMotionModel, best_min_pulls
from controllers.model.stack import Stack
from tensegrity_sim.config.path import pose_from_rcm
from tensegrity_sim.config.section import Section

# A Scenario (tensegrity_sim.config.scenario, which reads these sections: not imported here)
Scenario = Any

__all__ = [
    "DRIVE_MODELS",
    "DriveSettings",
    "TensionSettings",
    "check_tension_feasible",
    "path_best_pulls",
]

DRIVE_MODELS = ("hold", "ramp")
_STEP_FREE = 2e-3  # [m] of path between the points checked (the reachability check's)
_STEP_LOADED = 2e-2  # [m] loaded: each point costs loaded equilibria (milliseconds each)
_STEP_STACK = 1e-2  # [m] a stack: a witness carried along, sampled where it fails


@dataclass(frozen=True)
class TensionSettings(Section):
    """The least (and largest) cable pull the run should keep.

    Attributes:
        min_pull: T_min [N]: the reports count the time each cable spends below it, the
            ``workspace`` map draws where some self-motion keeps every pull above it and law
            ``tension_qp`` keeps the pulls above it by a discrete barrier (0: taut only).
        max_pull: T_max [N], None: no upper bound.
    """

    section: ClassVar[str] = "tension"
    omit_default: ClassVar[bool] = True

    min_pull: float = setting(0.0, Setting.number(lo=0.0, unit="N", doc="least cable pull T_min"))
    max_pull: float | None = setting(
        None, Setting.number(lo=0.0, lo_open=True, unit="N", doc="largest cable pull T_max")
    )

    def check(self, sections: Mapping[str, Section], where: str) -> None:
        """T_max, when set, is above T_min."""
        if self.max_pull is not None and not self.max_pull > self.min_pull:
            allowed = f"a pull > tension.min_pull = {self.min_pull:g} N"
            raise checks.fail("tension.max_pull", self.max_pull, allowed, where)


@dataclass(frozen=True)
class DriveSettings(Section):
    """How the plant's actuators follow their set-points (the plant, not the law).

    Attributes:
        model: ``"hold"``: the set-point cmd_k is held from t_k to t_k+1; ``"ramp"``: it
            moves on at the commanded rate, cmd_k + qdot_k (t - t_k), every physics step (the
            set-point at each tick is the same clipped cmd_k as under ``hold``).
        velocity_limit: Largest set-point rate [m/s] (the commanded rate is clamped to it
            before it is integrated), None: none.
        bar_force_limit: Largest force of a bar actuator, either way [N].
        cable_force_limit: Largest pull of a cable actuator [N].
    """

    section: ClassVar[str] = "drive"
    omit_default: ClassVar[bool] = True

    model: str = setting("hold", Setting.choice(DRIVE_MODELS, doc="how set-points are followed"))
    velocity_limit: float | None = setting(
        None, Setting.number(lo=0.0, lo_open=True, unit="m/s", doc="largest set-point rate")
    )
    bar_force_limit: float = setting(
        200.0, Setting.number(lo=0.0, lo_open=True, unit="N", doc="bar actuators' force range")
    )
    cable_force_limit: float = setting(
        200.0, Setting.number(lo=0.0, lo_open=True, unit="N", doc="cable actuators' largest pull")
    )


def _points(scenario: Scenario, step: float) -> list[tuple[str, float, float]]:
    """(label, R0, phi) of the waypoints and every ``step`` of path between them, in order."""
    ws = scenario.path.waypoints
    names = [w.name or f"W{i}" for i, w in enumerate(ws)]
    out = []
    for i, (a, b) in enumerate(itertools.pairwise(ws)):
        out.append((f"path waypoint {names[i]!r}", a.R0, a.phi))
        length = abs(b.R0 - a.R0) + a.R0 * abs(b.phi - a.phi)
        for f in np.linspace(0, 1, max(2, math.ceil(length / step) + 1))[1:-1]:
            label = f"path segment {names[i]!r} -> {names[i + 1]!r}"
            out.append((label, a.R0 + f * (b.R0 - a.R0), a.phi + f * (b.phi - a.phi)))
    out.append((f"path waypoint {names[-1]!r}", ws[-1].R0, ws[-1].phi))
    return out


def path_best_pulls(scenario: Scenario) -> tuple[list[tuple[str, float, float]], np.ndarray]:
    """The path's points (label, R0 [m], phi [rad]) and the best min pull at each [N].

    Free model: every 2 mm. Loaded: every 20 mm, the self-motion within the strokes (the
    springs' ranges set aside: a load may push them out at every self-motion), with the free
    model's best configuration as a witness first (its loaded pulls are a lower bound of the
    best) and the loaded search (``best_min_pulls``, 11 values of a and golden-section
    refinement) only where the witness falls below ``tension.min_pull``; the values are then
    lower bounds where the witness held. A stack of crosses: every 10 mm, sampled
    (``_stack_best``: lower bounds, NaN after the first point short of T_min), on the free
    model even when the scenario loads the stack (a sampled loaded search is not built; the
    error message says "the free model").
    """
    loaded, stack = scenario.has_load(), isinstance(scenario.params, Stack)
    pts = _points(scenario, _STEP_LOADED if loaded else _STEP_STACK if stack else _STEP_FREE)
    key = (scenario.params, tuple(p[1:] for p in pts), tuple(scenario.path.rcm),
           scenario.path.convention)  # fmt: skip
    if stack:
        return pts, _stack_best(*key, scenario.sections["tension"].min_pull, scenario.seed)
    if not loaded:
        return pts, _free_best(*key)
    return pts, _loaded_best(*key, scenario.load(), scenario.mass_model(),
                             scenario.sections["tension"].min_pull)  # fmt: skip


def _poses(points, rcm, convention) -> np.ndarray:
    R0, phi = np.array([p[0] for p in points]), np.array([p[1] for p in points])
    return np.atleast_2d(pose_from_rcm(R0, phi, rcm, convention))


@functools.lru_cache(maxsize=8)
def _free_best(params, points, rcm, convention) -> np.ndarray:
    return best_min_pulls(_poses(points, rcm, convention), params, n_a=401).pull


@functools.lru_cache(maxsize=8)
def _loaded_best(params, points, rcm, convention, load, mass, need) -> np.ndarray:
    X = _poses(points, rcm, convention)
    free = best_min_pulls(X, params, n_a=401)
    # the strokes only: under a load no self-motion may keep every spring in its range at
    # some poses (then a T_min is not what makes the scenario infeasible)
    model = SelfMotionModel(params, load, mass, springs=False)
    out = np.full(len(X), -np.inf)
    # the search probes lengths the cross cannot reach (NaN there: not admissible), quietly:
    # the check's one line is its ConfigError
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        for i, (x, a) in enumerate(zip(X, free.a, strict=True)):
            if np.isfinite(a):  # the witness: the free optimum's self-motion under the load
                _, T, ok = model.evaluate(x[None], np.array([[a]]))
                out[i] = T[0, 0].min() if ok[0, 0] else -np.inf
            if not out[i] >= need:
                best = best_min_pulls(x[None], params, model, 11, ends=False).pull[0]
                out[i] = max(out[i], best)
    return out


@functools.lru_cache(maxsize=8)
def _stack_best(stack, points, rcm, convention, need, seed) -> np.ndarray:
    """A stack's sampled best least pull at each point, or a witness's: the previous point's
    configuration projected onto this pose, where it is admissible and holds ``need`` (then
    a lower bound); elsewhere ``stack_feasible.sample_self_motion`` (seeded). NaN after the
    first point whose best falls short of ``need`` (the check needs no more)."""
    X = _poses(points, rcm, convention)
    out, q = np.full(len(X), np.nan), None
    for i, x in enumerate(X):
        if q is not None:  # the witness carried along the path
            w = stack_feasible.project_many(q[None], x, stack)
            if np.isfinite(w).all() and stack_statics.is_admissible(w[0], stack):
                t = float(stack_feasible.least_pulls(w, stack)[0][0])
                if t >= need:
                    out[i], q = t, w[0]
                    continue
        res = stack_feasible.sample_self_motion(x, stack, need, seed=seed, q_hint=q)
        out[i] = res.best_min_pull
        if not res.best_min_pull >= need:
            break
        q = res.q_best
    return out


def check_tension_feasible(scenario: Scenario) -> None:
    """Raise ConfigError if ``tension.min_pull`` exceeds, at some point of the path, the best
    min pull any self-motion can hold (with the scenario's loads); nothing to check when
    ``min_pull`` is 0. On a stack of crosses the self-motion is sampled (``_stack_best``): the
    message says so, since a larger sample might find a configuration that holds T_min."""
    t_min = scenario.sections["tension"].min_pull
    if not t_min:
        return
    pts, best = path_best_pulls(scenario)
    bad = np.flatnonzero(~(best >= t_min))
    if not len(bad):
        return
    label, R0, phi = pts[bad[0]]
    model = "the loaded model" if scenario.has_load() else "the free model"
    if isinstance(scenario.params, Stack):
        model = (f"the free model, sampled: {stack_feasible.SAMPLES} seeded draws of the "
                 f"{scenario.params.n_actuators - 3}-dimensional self-motion and a local "
                 f"search, seed {scenario.seed}; a larger sample may hold more")  # fmt: skip
    found = " found" if isinstance(scenario.params, Stack) else ""
    held = f"{best[bad[0]]:.3g} N" if np.isfinite(best[bad[0]]) else "no admissible self-motion"
    allowed = (f"at most what some self-motion can hold at every point of the path ({model}); "
               f"the first point short of it: {label} at R0 = {R0 * 1e3:.2f} mm, phi = "
               f"{math.degrees(phi):.2f} deg, best{found} {held}")  # fmt: skip
    raise checks.fail("tension.min_pull", t_min, allowed, scenario.source)
