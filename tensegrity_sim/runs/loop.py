"""The closed loop: measure, compute qdot, integrate and clip the commands, step, log.

This is the only place where the controllers' world and the plant's world meet. It knows no
controller's internals: a controller is a ``controllers.laws.base.Controller`` (``velocity_list``,
``set_time``, ``report``), built by name from the registry with the law's settings.
A tick is ``tick.ClosedLoop``'s (observe, step); the loop logs each tick's record into a
``tick.TickBuffer`` and computes every derived column afterwards, vectorised.
"""

from __future__ import annotations

import functools
import json
import time
from collections.abc import Callable

import numpy as np

from controllers.laws import costs, ik, registry
from controllers.laws.base import Controller
from controllers.model.stack import Robot
from tensegrity_sim.config.path import pose_from_rcm
from tensegrity_sim.config.scenario import Scenario
from tensegrity_sim.io.progress import SIM_TIME, Progress
from tensegrity_sim.plant.layout import layout_of
from tensegrity_sim.plant.plant import Plant
from tensegrity_sim.plant.runlog import COLUMNS, RunLog
from tensegrity_sim.plant.stack_tick import closed_loop
from tensegrity_sim.plant.tick import ClosedLoop, TickBuffer, TickRecord
from tensegrity_sim.preparation import global_plan as _plan  # noqa: F401  (registers global_plan's preparation)
from tensegrity_sim.preparation import tension as _tension  # noqa: F401  (registers tension_qp's)
from tensegrity_sim.preparation.loaded import loaded_initial_q  # (and registers gravity_aware's)
from tensegrity_sim.preparation.registry import Preparation, prepare

__all__ = [
    "CHUNK_ROWS",
    "COLUMNS",  # re-exported from runlog, where the columns are defined
    "RunLog",
    "TickObserver",
    "build_controller",
    "build_cost",
    "derive_log",
    "initial_configuration",
    "simulate",
]

CHUNK_ROWS = 2**17
"""Ticks a streaming run keeps in memory before its sink writes them (~9 min at 250 Hz)."""


def build_cost(scenario: Scenario, name: str | None = None) -> costs.Cost:
    """A secondary cost of the scenario, with its settings from ``[controller]``.

    Args:
        scenario: The scenario.
        name: A cost name (e.g. ``initial.cost``); None: the law's own cost, or for a law
            without one the section's ``cost`` (else ``initial.cost``). The settings are the
            law's when it uses that cost, else the cost's keys of the section (h_a takes the
            controller's p1, p2).
    """
    if name is None:
        own = scenario.controller.objective()
        section = scenario.controller_section()
        name = own.cost if own is not None else section.get("cost", scenario.initial.cost)
    cs = scenario.cost_settings(name)
    return registry.make_cost(name, scenario.params, **cs.to_dict())


def build_controller(scenario: Scenario, plan: Preparation | None = None) -> Controller:
    """The controller object of the scenario, with gains converted to SI once.

    Args:
        scenario: The scenario.
        plan: The law's preparation (``tensegrity_sim.preparation.registry``; for ``global_plan``
            its plan), computed from the scenario when None.
    """
    c = scenario.controller
    prep = plan if plan is not None else prepare(scenario)
    extra = prep.controller_settings() if prep is not None else {}
    return registry.make_controller(c.law, scenario.params, c, **extra)


def initial_configuration(scenario: Scenario, plan: Preparation | None = None) -> np.ndarray:
    """q0 by the scenario's rule: given, or optimal at the first waypoint [m], shape (4,) (a
    stack: (2N,)).

    A run whose law has a preparation with a starting configuration (``global_plan``: on its
    plan, q*(0)) starts there, unless q0 is given.
    """
    if scenario.initial.rule == "given":
        return np.asarray(scenario.initial.q, dtype=float)
    q0 = plan.initial_q() if plan is not None else None
    if q0 is not None:
        return np.asarray(q0, dtype=float)
    w, path, name = scenario.path.waypoints[0], scenario.path, scenario.initial.cost
    settings = json.dumps(scenario.cost_settings(name).to_dict(), sort_keys=True)
    kind = registry.cost_entry(name).cost  # (a plug-in may register another under the name)
    q0 = np.array(_optimal_start(scenario.params, w.R0, w.phi, path.rcm, path.convention, name,
                                 kind, settings))  # fmt: skip
    if not scenario.has_load():
        return q0
    # under a load the plant must rest at x0: the optimum on the loaded self-motion manifold
    return loaded_initial_q(scenario, q0, build_cost(scenario, name))


@functools.lru_cache(maxsize=64)
def _optimal_start(robot: Robot, R0: float, phi: float, rcm: tuple[float, float],
                   convention: str, cost: str, kind: type,
                   settings: str) -> tuple[float, ...]:  # fmt: skip
    """The h-optimal q at the pose (R0 [m], phi [rad]) about the RCM, kept per process: a
    batch's points that change only the law's gains start where the first one did (the
    arguments are all it depends on: ``kind`` the class registered as ``cost``, ``settings``
    the cost's settings as sorted JSON)."""
    x0 = pose_from_rcm(R0, phi, rcm, convention)
    h = registry.make_cost(cost, robot, **json.loads(settings))
    return tuple(ik.self_motion_optimum(x0, robot, h).tolist())


TickObserver = Callable[[ClosedLoop, TickRecord], None]
"""``on_tick`` of ``simulate``: called after every tick with the loop and the tick's record; it
may read them (and take its time: the live viewer paces the run), never change them."""


def simulate(
    scenario: Scenario,
    *,
    progress: bool | None = None,
    sink: Callable[[np.ndarray, np.ndarray], None] | None = None,
    on_tick: TickObserver | None = None,
) -> RunLog:
    """Run the scenario's closed loop.

    Per control tick (``tick.ClosedLoop``): measure q and the pose, feed back x (joint:
    forward(q_m); pose: the simulation's pose + seeded noise, feedback.latency old), qdot =
    controller(q_m, x, x*, xdot*), cmd += qdot dt clipped to the joint limits (a clipped tick
    is saturation), command, step the physics.

    Args:
        scenario: The scenario.
        progress: Show a progress bar (default: when stderr is a terminal).
        sink: Streaming (memory bounded whatever the duration): ``sink(rows, states)`` gets
            the log every ``CHUNK_ROWS`` ticks and at the end (also the rows logged before an
            exception, which is then re-raised); the log returned then holds no rows.
        on_tick: Called after each tick that did not diverge (e.g. ``render.live.LiveViewer``);
            the numbers are the same with or without it.

    Returns:
        The log; on divergence (MuJoCo warning, NaN, branch flip) or Ctrl-C the rows logged so
        far, marked ``failed`` or ``interrupted``.
    """
    loop = closed_loop(scenario, log=True, log_rows=None if sink is None else CHUNK_ROWS)
    log = loop.log

    def flush() -> None:  # hand the rows over and empty the log (streaming only)
        sink(derive_log(scenario, loop.plant, log), log.states)
        log.rows = 0

    plan = prepare(scenario)  # the law's offline work (global_plan: its plan), or None
    q0 = initial_configuration(scenario, plan)
    loop.reset(q0)
    controller = build_controller(scenario, plan)
    observe, step = loop.observe, loop.step
    velocity = controller.velocity_list
    set_time = controller.set_time  # a no-op but for time-indexed controllers (plans)
    status, error = "ok", None
    t_wall = time.perf_counter()
    with Progress(scenario.duration, f"run {scenario.name}", unit=SIM_TIME,
                  enabled=progress) as bar:  # fmt: skip
        show, shown, every = bar.enabled, 0.0, 1e-3 * scenario.duration
        try:
            for _ in range(loop.ticks):
                if log.rows == log.capacity:  # (only when streaming)
                    flush()
                obs = observe()
                r, tgt = obs.reading, obs.target
                t = r.t
                set_time(t)
                rec = step(velocity(r.q, obs.feedback, tgt.x, tgt.xdot))
                if rec.error is not None:
                    status, error = "failed", rec.error
                    break
                if on_tick is not None:
                    on_tick(loop, rec)
                if show and t >= shown:  # in steps of 0.1 %: an update costs ~1 us
                    bar.update(t)
                    shown = t + every
        except KeyboardInterrupt:
            status, error = "interrupted", "interrupted by the user (Ctrl-C)"
        except Exception:
            if sink is not None:  # the rows logged before it (its own tick is not one)
                flush()
            raise
        bar.update(loop.plant.time)  # drawn when the block ends
    wall = time.perf_counter() - t_wall
    data, states = derive_log(scenario, loop.plant, log), log.states
    if sink is not None:
        sink(data, states)
        data, states = data[:0], states[:0]
    report = controller.report()
    plan_summary = plan.summary() if plan is not None else None
    return RunLog(data, states, status, error, wall, q0, report, plan_summary)


def derive_log(scenario: Scenario, plant: Plant, log: TickBuffer) -> np.ndarray:
    """The time series of a tick log with its derived columns (tensions, spring lengths, h,
    RCM errors), shape (rows, len(COLUMNS)) (a stack: its ``layout_of`` columns): what
    ``simulate`` logs (and an environment's episode, ``envs.RcmTracking.episode_log``)."""
    from tensegrity_sim.runs.metrics import rcm_errors

    n = log.rows
    D = log.data()
    lay = layout_of(scenario.params)
    column, group = lay.column, lay.group
    tension = plant.ids.axial_forces(log.actuator_force)  # [cables..., bars...]
    nc = len(lay.groups["cable_tension"])
    group(D, "cable_tension")[:] = tension[:, :nc]
    group(D, "bar_tension")[:] = tension[:, nc:]
    group(D, "spring")[:] = plant.ids.spring_lengths(log.tendon_lengths)
    q = group(D, "q")
    column(D, "h")[:] = build_cost(scenario).value(q) if n else np.zeros(0)
    path = scenario.path
    e = rcm_errors(group(D, "pose"), column(D, "R0_ref"), column(D, "phi_ref"), path.rcm,
                   path.convention)  # fmt: skip
    err = group(D, "rcm_error")
    err[:, 0], err[:, 1], err[:, 2] = e.radius, e.angle, e.axis
    return D
