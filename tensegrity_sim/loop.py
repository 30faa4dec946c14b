"""The closed loop: measure, compute qdot, integrate and clip the commands, step, log.

This is the only place where the controllers' world and the plant's world meet. It knows no
controller's internals: a controller is anything with ``velocity_list(q, x, x_ref, xdot_ref)``.
A tick is ``tick.ClosedLoop``'s (observe, step); the loop logs each tick's record into a
``runlog.TickBuffer`` and computes every derived column afterwards, vectorised.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from controllers import costs, ik, redundancy
from tensegrity_sim.path import pose_from_rcm
from tensegrity_sim.plan import Plan, plan_scenario, planned_controller_settings
from tensegrity_sim.plant import Plant
from tensegrity_sim.progress import Progress
from tensegrity_sim.runlog import COLUMNS, RunLog, TickBuffer, column, group
from tensegrity_sim.scenario import Scenario
from tensegrity_sim.tick import ClosedLoop

__all__ = [
    "COLUMNS",  # re-exported from runlog, where the columns are defined
    "RunLog",
    "build_controller",
    "build_cost",
    "initial_configuration",
    "simulate",
]


def build_cost(scenario: Scenario, name: str | None = None) -> costs.Cost:
    """The scenario's secondary cost (h_a takes the controller's p1, p2)."""
    c = scenario.controller
    name = name or c.cost
    kw = {"p1": c.p1, "p2": c.p2} if name == "joint_limits" else {}
    return costs.make_cost(name, scenario.params, **kw)


def build_controller(scenario: Scenario, plan: Plan | None = None) -> redundancy.Controller:
    """The controller object of the scenario, with gains converted to SI once.

    Args:
        scenario: The scenario.
        plan: For ``global_plan``: the plan (computed from the scenario when None).
    """
    c = scenario.controller
    if c.law == "global_plan":
        plan = plan if plan is not None else plan_scenario(scenario)
        return redundancy.make_controller(
            "global_plan", scenario.params, **planned_controller_settings(scenario, plan)
        )
    settings: dict[str, Any] = {
        "gains": c.gains_si(),
        "feedforward": c.feedforward,
        "damping": c.damping,
        "speed_limit": c.speed_limit_si(),
    }
    if c.law in ("gradient_projection", "sns"):
        settings |= {"k": c.k_si(), "cost": build_cost(scenario)}
    if c.law == "sns":
        settings |= {"margin": c.margin, "horizon": c.horizon, "spring_margin": c.spring_margin}
    return redundancy.make_controller(c.law, scenario.params, **settings)


def initial_configuration(scenario: Scenario, plan: Plan | None = None) -> np.ndarray:
    """q0 by the scenario's rule: given, or optimal at the first waypoint [m], shape (4,).

    A ``global_plan`` run starts on its plan, q*(0), unless q0 is given.
    """
    if scenario.initial.rule == "given":
        return np.asarray(scenario.initial.q, dtype=float)
    if plan is not None:
        return np.asarray(plan.q[0], dtype=float)
    w = scenario.path.waypoints[0]
    x0 = pose_from_rcm(w.R0, w.phi, scenario.path.rcm, scenario.path.convention)
    return ik.self_motion_optimum(x0, scenario.params, build_cost(scenario, scenario.initial.cost))


def simulate(scenario: Scenario, *, progress: bool | None = None) -> RunLog:
    """Run the scenario's closed loop.

    Per control tick (``tick.ClosedLoop``): measure q and the pose, feed back x (joint:
    forward(q_m); pose: the simulation's pose + seeded noise), qdot = controller(q_m, x, x*,
    xdot*), cmd += qdot dt clipped to the joint limits (a clipped tick is saturation),
    command, step the physics.

    Returns:
        The log; on divergence (MuJoCo warning, NaN, branch flip) or Ctrl-C the rows logged so
        far, marked ``failed`` or ``interrupted``.
    """
    loop = ClosedLoop(scenario, log=True)
    plan = plan_scenario(scenario) if scenario.controller.law == "global_plan" else None
    q0 = initial_configuration(scenario, plan)
    loop.reset(q0)
    controller = build_controller(scenario, plan)
    observe, step = loop.observe, loop.step
    velocity = controller.velocity_list
    set_time = getattr(controller, "set_time", None)  # time-indexed controllers (plans)
    status, error = "ok", None
    t_wall = time.perf_counter()
    with Progress(scenario.duration, f"run {scenario.name}", enabled=progress) as bar:
        show = bar.enabled
        try:
            for _ in range(loop.ticks):
                obs = observe()
                r, ref = obs.reading, obs.ref
                t = r.t
                if set_time is not None:
                    set_time(t)
                rec = step(velocity(r.q, obs.feedback, ref.x, ref.xdot))
                if rec.error is not None:
                    status, error = "failed", rec.error
                    break
                if show:
                    wall = time.perf_counter() - t_wall
                    bar.update(t, f"t = {t:7.2f} s  real-time x{t / max(wall, 1e-9):6.1f}")
        except KeyboardInterrupt:
            status, error = "interrupted", "interrupted by the user (Ctrl-C)"
        wall = time.perf_counter() - t_wall
        t = loop.plant.time
        bar.update(t, f"t = {t:7.2f} s  real-time x{t / max(wall, 1e-9):6.1f}", force=True)
    wall = time.perf_counter() - t_wall
    log = loop.log
    data = _derive(scenario, loop.plant, log)
    report = controller.report() if hasattr(controller, "report") else None
    plan_summary = plan.summary() if plan is not None else None
    return RunLog(data, log.states, status, error, wall, q0, report, plan_summary)


def _derive(scenario: Scenario, plant: Plant, log: TickBuffer) -> np.ndarray:
    """Fill the derived columns of the logged rows: tensions, spring lengths, h, RCM errors."""
    from tensegrity_sim.metrics import rcm_errors

    n = log.rows
    D = log.data()
    tension = plant.ids.axial_forces(log.actuator_force)  # [c1, c2, b1, b2]
    group(D, "cable_tension")[:] = tension[:, :2]
    group(D, "bar_tension")[:] = tension[:, 2:]
    group(D, "spring")[:] = plant.ids.spring_lengths(log.tendon_lengths)
    q = group(D, "q")
    column(D, "h")[:] = build_cost(scenario).value(q) if n else np.zeros(0)
    path = scenario.path
    e = rcm_errors(group(D, "pose"), column(D, "R0_ref"), column(D, "phi_ref"), path.rcm,
                   path.convention)  # fmt: skip
    err = group(D, "rcm_error")
    err[:, 0], err[:, 1], err[:, 2] = e.radius, e.angle, e.axis
    return D
