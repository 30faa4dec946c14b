"""The closed loop: measure, compute qdot, integrate and clip the commands, step, log.

This is the only place where the controllers' world and the plant's world meet. It knows no
controller's internals: a controller is a ``controllers.base.Controller`` (``velocity_list``,
``set_time``, ``report``), built by name from the registry with the law's settings.
The loop logs raw arrays only; every derived column is computed afterwards, vectorised.
"""

from __future__ import annotations

import math
import time
from typing import Any, NamedTuple

import mujoco
import numpy as np

from controllers import costs, ik, kinematics, registry
from controllers.base import Controller
from controllers.errors import SimulationError
from tensegrity_sim import plan as _plan  # noqa: F401  (registers global_plan's preparation)
from tensegrity_sim.laws import Preparation, prepare
from tensegrity_sim.loaded import loaded_initial_q  # (and registers gravity_aware's)
from tensegrity_sim.mjcf import ModelOptions
from tensegrity_sim.path import pose_from_rcm
from tensegrity_sim.plant import Plant
from tensegrity_sim.progress import Progress
from tensegrity_sim.scenario import Scenario

__all__ = [
    "COLUMNS",
    "RunLog",
    "build_controller",
    "build_cost",
    "initial_configuration",
    "simulate",
]

ACT = ("b1", "b2", "c1", "c2")
SPRINGS = kinematics.SPRING_NAMES
# Columns of timeseries.csv, SI units (see docs in README).
COLUMNS = (
    *("t", "x", "y", "phi", "x_ref", "y_ref", "phi_ref", "R0_ref", "x_fb", "y_fb", "phi_fb"),
    *(f"rho_{a}" for a in ACT),
    *(f"cmd_{a}" for a in ACT),
    *(f"qdot_{a}" for a in ACT),
    *(f"sat_{a}" for a in ACT),
    *("tension_c1", "tension_c2", "tension_b1", "tension_b2"),
    *(f"spring_{s}" for s in SPRINGS),
    *("h", "radius_error", "angle_error", "axis_error"),
)
_N_RAW = 11 + 16  # t .. phi_fb, rho, cmd, qdot, sat


class RunLog(NamedTuple):
    """What a run produced.

    Attributes:
        data: Time series at the control rate, shape (n, len(COLUMNS)), SI units.
        states: Replay states [t, qpos...] at the control rate, shape (n, 1 + nq).
        status: ``"ok"``, ``"failed"`` (diverged: warning, NaN, flip) or ``"interrupted"``.
        error: The failure message, or None.
        wall_time: Wall time of the loop [s].
        q0: Initial configuration [m], shape (4,).
        controller_report: What the controller reports about itself (e.g. ``sns``: ticks
            where the task was infeasible and scaled, and when), or None.
        plan: The summary of the law's preparation (``global_plan``: its plan's cost integral,
            minimum margin), or None.
    """

    data: np.ndarray
    states: np.ndarray
    status: str
    error: str | None
    wall_time: float
    q0: np.ndarray
    controller_report: dict[str, Any] | None = None
    plan: dict[str, Any] | None = None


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
        plan: The law's preparation (``tensegrity_sim.laws``; for ``global_plan`` its plan),
            computed from the scenario when None.
    """
    c = scenario.controller
    prep = plan if plan is not None else prepare(scenario)
    extra = prep.controller_settings() if prep is not None else {}
    return registry.make_controller(c.law, scenario.params, **c.controller_settings(), **extra)


def initial_configuration(scenario: Scenario, plan: Preparation | None = None) -> np.ndarray:
    """q0 by the scenario's rule: given, or optimal at the first waypoint [m], shape (4,).

    A run whose law has a preparation with a starting configuration (``global_plan``: on its
    plan, q*(0)) starts there, unless q0 is given.
    """
    if scenario.initial.rule == "given":
        return np.asarray(scenario.initial.q, dtype=float)
    q0 = plan.initial_q() if plan is not None else None
    if q0 is not None:
        return np.asarray(q0, dtype=float)
    w = scenario.path.waypoints[0]
    x0 = pose_from_rcm(w.R0, w.phi, scenario.path.rcm, scenario.path.convention)
    cost = build_cost(scenario, scenario.initial.cost)
    q0 = ik.self_motion_optimum(x0, scenario.params, cost)
    # under a load the plant must rest at x0: the optimum on the loaded self-motion manifold
    return loaded_initial_q(scenario, q0, cost) if scenario.has_load() else q0


def simulate(scenario: Scenario, *, progress: bool | None = None) -> RunLog:
    """Run the scenario's closed loop.

    Per control tick: measure q and the pose, feed back x (joint: forward(q_m); pose: the
    simulation's pose + seeded noise), qdot = controller(q_m, x, x*, xdot*), cmd += qdot dt
    clipped to the joint limits (a clipped tick is saturation), command, step the physics.

    Returns:
        The log; on divergence (MuJoCo warning, NaN, branch flip) or Ctrl-C the rows logged so
        far, marked ``failed`` or ``interrupted``.
    """
    p = scenario.params
    sim = scenario.sim
    plant = Plant(p, ModelOptions(timestep=sim.timestep, gravity=sim.gravity),
                  check_every_step=False, mass=scenario.mass_model(),
                  load=scenario.load() if scenario.has_load() else None)  # fmt: skip
    plan = prepare(scenario)  # the law's offline work (global_plan: its plan), or None
    q0 = initial_configuration(scenario, plan)
    plant.reset(q0)
    controller = build_controller(scenario, plan)
    path = scenario.path
    rng = np.random.default_rng(scenario.seed)
    fb_pose = scenario.feedback.kind == "pose"
    sig_p, sig_a = scenario.feedback.noise_position, scenario.feedback.noise_angle

    nsub = sim.substeps
    dtc = nsub * plant.timestep
    n = math.floor(scenario.duration / dtc + 1e-9) + 1
    raw = np.zeros((n, _N_RAW))
    ten = np.zeros((n, plant.model.ntendon))
    frc = np.zeros((n, plant.model.nu))
    states = np.zeros((n, 1 + plant.model.nq))

    m, d = plant.model, plant.data
    ids = plant.ids
    qa1, qa2 = ids.bar_qpos
    tc1, tc2 = ids.cable_tendon
    om, plat = ids.om, ids.platform
    lo, hi = list(p.q_min), list(p.q_max)
    L, lp = p.L, p.lp
    fwd = kinematics._forward_terms
    cmd = d.ctrl.tolist()  # reset() preloads the servos
    velocity = controller.velocity_list
    set_time = controller.set_time  # a no-op but for time-indexed controllers (plans)
    status, error, i = "ok", None, 0
    t_wall = time.perf_counter()
    with Progress(scenario.duration, f"run {scenario.name}", enabled=progress) as bar:
        try:
            for i in range(n):
                # mj_step1 computes positions and velocities of the current state, so every
                # reading below belongs to time t (after mj_step they lag qpos by one step)
                mujoco.mj_step1(m, d)
                t = d.time
                qpos = d.qpos
                q = [qpos.item(qa1), qpos.item(qa2), d.ten_length.item(tc1),
                     d.ten_length.item(tc2)]  # fmt: skip
                sx = d.site_xpos
                R = d.xmat
                pose = (
                    sx.item(om, 0),
                    sx.item(om, 2),
                    math.atan2(R.item(plat, 6), R.item(plat, 0)),
                )
                if fb_pose:
                    e = rng.normal(size=3) if (sig_p or sig_a) else (0.0, 0.0, 0.0)
                    fb = (pose[0] + sig_p * e[0], pose[1] + sig_p * e[1], pose[2] + sig_a * e[2])
                else:
                    fb = fwd(q[0], q[1], q[2], q[3], L, lp, math)
                ref = path.reference(t)
                set_time(t)
                qd = velocity(q, fb, ref.x, ref.xdot)
                sat = [0.0, 0.0, 0.0, 0.0]
                for j in range(4):
                    c = cmd[j] + qd[j] * dtc
                    if c < lo[j]:
                        c, sat[j] = lo[j], 1.0
                    elif c > hi[j]:
                        c, sat[j] = hi[j], 1.0
                    cmd[j] = c
                raw[i] = (t, *pose, *ref.x, ref.R0, *fb, *q, *cmd, *qd, *sat)
                ten[i] = d.ten_length
                states[i, 0] = t
                states[i, 1:] = qpos
                if not all(map(math.isfinite, cmd)):
                    raise SimulationError(f"non-finite command at t = {t:.4f} s: {cmd}")
                d.ctrl[:] = cmd
                mujoco.mj_step2(m, d)  # actuator forces of the state at t under the new command
                frc[i] = d.actuator_force
                if nsub > 1:
                    mujoco.mj_step(m, d, nsub - 1)
                plant.check()
                if bar.enabled:
                    wall = time.perf_counter() - t_wall
                    bar.update(t, f"t = {t:7.2f} s  real-time x{t / max(wall, 1e-9):6.1f}")
            i = n
        except SimulationError as e:
            status, error, i = "failed", str(e), i + 1
        except KeyboardInterrupt:
            status, error = "interrupted", "interrupted by the user (Ctrl-C)"
        wall = time.perf_counter() - t_wall
        bar.update(d.time, f"t = {d.time:7.2f} s  real-time x{d.time / max(wall, 1e-9):6.1f}",
                   force=True)  # fmt: skip
    wall = time.perf_counter() - t_wall
    data = _derive(scenario, plant, raw[:i], ten[:i], frc[:i])
    report = controller.report()
    plan_summary = plan.summary() if plan is not None else None
    return RunLog(data, states[:i], status, error, wall, q0, report, plan_summary)


def _derive(scenario: Scenario, plant: Plant, raw, ten, frc) -> np.ndarray:
    """Compute tensions, spring lengths, h and the RCM errors from the raw log."""
    from tensegrity_sim.metrics import rcm_errors

    springs = plant.ids.spring_lengths(ten)
    tensions = plant.ids.axial_forces(frc)
    q = raw[:, 11:15]
    h = build_cost(scenario).value(q) if len(q) else np.zeros(0)
    e = rcm_errors(raw[:, 1:4], raw[:, 7], raw[:, 6], scenario.path.rcm, scenario.path.convention)
    return np.column_stack([raw, tensions, springs, h, e.radius, e.angle, e.axis])
