"""The integration study's plant-only cases: slow modes, stability, cost, statics.

Each case takes physics settings (``physics_grid.PhysicsPoint``) and returns one row (plain
data) per setting; ``tensegrity_sim.analyses.physics_study`` runs them and writes the tables.

* ``modes``: at ``validate --dynamics``' configurations (and q = (300, 260, 100, 70) mm), the
  plant settled under the setting, its step map linearised by finite differences
  (``step_map``: works for RK4 too) against the small-motion model
  ``controllers.model.dynamics``, the continuous dynamics (RK4 at 0.0625 ms matches it to
  0.001 %);
* ``stability``: at configurations of the paper's path, the setting's spectral radius (< 1)
  after settling under it (a warning or a branch flip while settling is unstable too);
* ``cost``: CPU time of bare ``mj_step`` per simulated second, medians of alternating rounds;
* ``statics``: ``validate`` and ``validate --gravity`` under the setting;
* ``statics_sources``: where validate's micrometres come from, one thing changed at a time.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import Any

import mujoco
import numpy as np

from controllers.errors import SimulationError
from controllers.model.params import Params
from tensegrity_sim.analyses.physics_grid import PhysicsPoint
from tensegrity_sim.analyses.plant_dynamics import settle
from tensegrity_sim.analyses.step_map import slow_mode_error, step_spectrum
from tensegrity_sim.analyses.validate import validate
from tensegrity_sim.analyses.validate_dynamics import configurations
from tensegrity_sim.analyses.validate_gravity import validate_gravity
from tensegrity_sim.plant.mjcf import ModelOptions
from tensegrity_sim.plant.plant import Plant

__all__ = [
    "Q_ISSUE",
    "cost_case",
    "modes_case",
    "stability_case",
    "statics_case",
    "statics_sources_case",
]

Q_ISSUE = (0.300, 0.260, 0.100, 0.070)
"""The configuration of issue 20's figures [m]."""


def _settled(plant: Plant, q: np.ndarray) -> str:
    """Reset at q and settle under the plant's own setting; "" or why it failed."""
    plant.reset(np.asarray(q, dtype=float))
    try:
        settle(plant, tol=1e-6, max_time=4.0)
    except SimulationError as e:
        return str(e)
    return ""


def modes_case(points: Sequence[PhysicsPoint], samples: int = 6, seed: int = 7,
               params: Params | None = None) -> list[dict[str, Any]]:  # fmt: skip
    """The slow modes (|s| < 100 1/s) of each setting against the small-motion model, at q =
    ``Q_ISSUE`` and at ``samples`` configurations of ``validate --dynamics --seed``.

    Returns:
        Per setting: ``error_at_q``, ``error_max`` (over every configuration) [fraction],
        ``spurious`` (fast modes mapped into the slow band, most at one configuration),
        ``radius_max`` (spectral radius), ``failure`` ("" or why it did not settle).
    """
    p = params or Params()
    qs = [(np.array(Q_ISSUE), None)]
    qs += list(configurations(p, samples, seed, ModelOptions()))
    refs = [lin.eigenvalues() if lin is not None else None for _, lin in qs]
    if refs[0] is None:
        from controllers.model import dynamics

        refs[0] = dynamics.linearize(qs[0][0], p).eigenvalues()
    rows = []
    for pt in points:
        plant = Plant(p, pt.options())
        errs, spur, rad, failure = [], 0, 0.0, ""
        for (q, _), s_ref in zip(qs, refs, strict=True):
            failure = _settled(plant, q)
            if failure:
                break
            sp = step_spectrum(plant)
            me = slow_mode_error(s_ref, sp.s)
            errs.append(me.error)
            spur, rad = max(spur, me.spurious), max(rad, sp.radius)
        rows.append({**pt.as_dict(), "configurations": len(qs),
                     "error_at_q": errs[0] if errs else None,
                     "error_max": max(errs) if len(errs) == len(qs) else None,
                     "spurious": spur, "radius_max": rad, "failure": failure})  # fmt: skip
    return rows


def stability_case(points: Sequence[PhysicsPoint], qs: np.ndarray,
                   params: Params | None = None) -> list[dict[str, Any]]:  # fmt: skip
    """Whether each setting is stable at every configuration qs [m], shape (n, 4).

    Stable at q: settling from the analytic equilibrium raised nothing (warning, non-finite
    state, branch flip) and the step's spectral radius there is below 1.

    Returns:
        Per setting: ``stable``, ``unstable`` (how many configurations are not),
        ``radius_max``, ``failure`` (the first message, or "").
    """
    p = params or Params()
    rows = []
    for pt in points:
        plant = Plant(p, pt.options())
        bad, rad, first = 0, 0.0, ""
        for q in qs:
            failure = _settled(plant, q)
            if not failure:
                r = step_spectrum(plant).radius
                rad = max(rad, r)
                if not r < 1.0:
                    failure = f"spectral radius {r:.6f} >= 1 at q = {np.round(q * 1e3, 1)} mm"
            bad += bool(failure)
            first = first or failure
        rows.append({**pt.as_dict(), "configurations": len(qs), "stable": bad == 0,
                     "unstable": bad, "radius_max": rad, "failure": first})  # fmt: skip
    return rows


def cost_case(points: Sequence[PhysicsPoint], rounds: int = 7, burst: float = 0.02,
              params: Params | None = None) -> list[dict[str, Any]]:  # fmt: skip
    """CPU time of bare ``mj_step`` per step and per simulated second, commands held at rest
    at q = ``Q_ISSUE``: the settings in turn, ``rounds`` times, each for about ``burst`` s of
    CPU; medians.

    Returns:
        Per setting: ``us_per_step`` [us], ``ms_per_simulated_s`` [ms], ``rounds``.
    """
    p = params or Params()
    plants, states, steps = [], [], []
    for pt in points:
        plant = Plant(p, pt.options())
        _settled(plant, np.array(Q_ISSUE))
        plants.append(plant)
        states.append(plant.get_state())
        steps.append(None)
    times: list[list[float]] = [[] for _ in points]
    for _ in range(rounds):
        for i, plant in enumerate(plants):
            m, d = plant.model, plant.data
            plant.set_state(states[i])
            n = steps[i] or 200
            t0 = time.process_time()
            mujoco.mj_step(m, d, n)
            dt = time.process_time() - t0
            if steps[i] is None:  # the first round sizes the burst
                steps[i] = max(200, math.ceil(n * burst / max(dt, 1e-6)))
                continue
            times[i].append(dt / n)
    return [{**pt.as_dict(), "us_per_step": 1e6 * float(np.median(t)),
             "ms_per_simulated_s": 1e3 * float(np.median(t)) / pt.timestep,
             "rounds": len(t)} for pt, t in zip(points, times, strict=True)]  # fmt: skip


def _worst(errors: np.ndarray, scale: float) -> float | None:
    """The largest finite error, scaled; None when no sample settled."""
    e = np.asarray(errors, dtype=float)
    e = e[np.isfinite(e)]
    return scale * float(e.max()) if len(e) else None


def statics_case(
    points: Sequence[PhysicsPoint],
    samples: int = 10,
    gravity_samples: int = 10,
    payload: float = 0.25,
    params: Params | None = None,
) -> list[dict[str, Any]]:
    """``validate`` and ``validate --gravity --payload`` (seed 0) under each setting.

    Returns:
        Per setting: ``position_um``, ``angle_mdeg`` (largest errors of ``validate``),
        ``gravity_position_um``, ``gravity_angle_mdeg`` (of ``validate --gravity``), and
        whether each passed.
    """
    p = params or Params()
    rows = []
    for pt in points:
        r = validate(p, samples=samples, options=pt.options(), progress=False)
        g = validate_gravity(p, samples=gravity_samples, payload=payload,
                             options=pt.options(), progress=False)  # fmt: skip
        rows.append({**pt.as_dict(),
                     "position_um": _worst(r.position_error, 1e6),
                     "angle_mdeg": _worst(np.degrees(r.angle_error), 1e3),
                     "passed": bool(r.passed()), "failures": len(r.failures),
                     "gravity_position_um": _worst(g.position_error, 1e6),
                     "gravity_angle_mdeg": _worst(np.degrees(g.angle_error), 1e3),
                     "gravity_passed": bool(g.passed()),
                     "gravity_failures": len(g.failures)})  # fmt: skip
    return rows


# (label, physics point, closures' solimp or None, (min settle [s], max settle [s], tol) or None)
_SOURCES = [
    ("legacy", PhysicsPoint("implicitfast", 5e-4), None, None),
    ("legacy, settling >= 10 s to 1e-12", PhysicsPoint("implicitfast", 5e-4), None,
     (10.0, 30.0, 1e-12)),
    ("legacy, solver tolerance 1e-12", PhysicsPoint("implicitfast", 5e-4,
                                                    (("tolerance", 1e-12),)), None, None),
    ("legacy, closures' solimp 0.9999..0.99999", PhysicsPoint("implicitfast", 5e-4),
     (0.9999, 0.99999, 0.001), None),
    ("implicitfast 0.25 ms (time constant 0.5 ms)", PhysicsPoint("implicitfast", 2.5e-4),
     None, None),
    ("discrete 1 ms, time constant 2 ms (2 steps)", PhysicsPoint("discrete", 1e-3), None, None),
    ("discrete 1 ms, time constant 1 ms", PhysicsPoint("discrete", 1e-3,
                                                       (("closure_timeconst", 1e-3),)), None, None),
    ("standard: discrete 1 ms, time constant 0.5 ms", PhysicsPoint(
        "discrete", 1e-3, (("closure_timeconst", 5e-4),)), None, None),
    ("standard, settling >= 10 s to 1e-12", PhysicsPoint(
        "discrete", 1e-3, (("closure_timeconst", 5e-4),)), None, (10.0, 30.0, 1e-12)),
]  # fmt: skip


def statics_sources_case(samples: int = 6, params: Params | None = None) -> list[dict[str, Any]]:
    """Where ``validate``'s micrometres come from: the same seeded configurations settled with
    one thing changed at a time (settling, solver tolerance, the closures' impedance and time
    constant, the integrator), the pose error beside the closures' own violation.

    Returns:
        Per row: ``source``, the setting, ``position_um`` (largest |O_m - forward(measured
        q)|), ``closure_um`` (largest constraint violation of the two connects),
        ``tracking_mm`` (largest |measured - commanded q|: the servos' deflection, which
        forward(measured q) does not see).
    """
    from controllers.model import kinematics
    from tensegrity_sim.analyses.validate import ramp_and_settle, sample_admissible
    from tensegrity_sim.plant.mjcf import reference_q

    p = params or Params()
    qs = sample_admissible(p, samples, np.random.default_rng(0), margin=1e-3)
    rows = []
    for label, pt, solimp, settling in _SOURCES:
        plant = Plant(p, pt.options())
        if solimp is not None:
            plant.model.eq_solimp[:, :3] = solimp
        pos, viol, trk = [], [], []
        for q in qs:
            plant.reset(reference_q(p))
            kw = {} if settling is None else dict(zip(("min_settle", "max_settle", "tol"),
                                                      settling, strict=True))  # fmt: skip
            ramp_and_settle(plant, q, **kw)
            e = plant.pose() - kinematics.forward(plant.measured_q(), p)
            pos.append(math.hypot(e[0], e[1]))
            d = plant.data
            viol.append(float(np.abs(d.efc_pos[: d.nefc]).max()))
            trk.append(float(np.abs(plant.measured_q() - q).max()))
        rows.append({**pt.as_dict(), "source": label, "position_um": 1e6 * max(pos),
                     "closure_um": 1e6 * max(viol), "tracking_mm": 1e3 * max(trk)})  # fmt: skip
    return rows
