"""Global redundancy resolution: the best self-motion along a whole path, by dynamic programming.

The paper resolves the redundancy locally (Eq. 14: gradient projection, tick by tick) and names
"global optimization" as its first perspective (Section 4). This module does it offline.

Every configuration reaching a pose x is q = inverse(x, a) for one cable-cross spring length
a in [l0c, l0c + delta_ec] (``kinematics.inverse``: the closed-form self-motion manifold), so a
joint trajectory that follows the path exactly is a scalar function a(t). Sampling the path at
t_k (every ``dt`` seconds, e.g. 0.1 s) and a on a grid a_j (``n_a`` points), the plan solves

    min_{j_0 .. j_N}  sum_k w_k h(q_k(j_k))          (trapezoid rule for the integral of h dt)
    s.t.  q_k(j_k) = inverse(x*(t_k), a_{j_k}) admissible, with joint margin >= ``margin``,
          max_i |q_i(x*(t_k), a_{j_k}) - q_i(x*(t_k), a_{j_(k-1)})| <= qdot_max (t_k - t_(k-1)),

by dynamic programming: the Bellman recursion V_k(j) = w_k h_kj + min_i V_(k-1)(i) over the
allowed transitions i -> j, then backtracking. The rate bound says that the self-motion alone
moves no joint faster than qdot_max. It is a bound on how fast a may change, local because
|dq/da| varies tenfold along the manifold: |da/dt| <~ qdot_max / |dq/da|_inf. A uniform bound
|a_k - a_(k-1)| <= adot_max dt can be given instead. The motion along the path adds the task
part, about J^+ xdot*. Banded over the grid the DP is O(N n_a W) with W the widest allowed
step; two passes of iterative DP in a shrinking corridor then refine a to 1/100 of the grid
step (``plan_path``; the passes are ``tensegrity_sim.preparation.plan_dp``). About one second
for the paper's 120 s path.

The result is a joint-space reference q*(t) with forward(q*(t_k)) = x*(t_k) exactly, plus its
derivative. It is handed to ``controllers.laws.planned.PlannedController`` (numpy only), which
tracks it in the null space of J while Eq. 13 keeps the task.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from controllers.errors import ConfigError
from controllers.laws import costs
from controllers.model import checks, kinematics
from controllers.model.params import Params
from controllers.model.quadrature import trapezoid_weights
from tensegrity_sim.config.path import RcmPath
from tensegrity_sim.config.reachability import joint_margin
from tensegrity_sim.preparation.plan_dp import (
    RateBound,
    banded_dp,
    check_alive,
    evaluate,
    iterative_dp,
)
from tensegrity_sim.preparation.registry import register_preparation

if TYPE_CHECKING:
    from tensegrity_sim.config.scenario import Scenario

__all__ = [
    "Plan",
    "cost_integral",
    "plan_path",
    "plan_scenario",
    "planned_controller_settings",
]


class Plan(NamedTuple):
    """A joint-space reference along the path, optimal for an integral cost.

    Attributes:
        t: Sample times [s], shape (n,).
        a: Cable-cross spring length chosen at each sample [m], shape (n,).
        q: q*(t_k) = inverse(x*(t_k), a_k) [m], shape (n, 4).
        qdot: dq*/dt by central differences [m/s], shape (n, 4).
        x: The path's reference poses x*(t_k) ([m], [m], [rad]), shape (n, 3).
        h: h(q*(t_k)) [cost unit], shape (n,).
        margin: Distance of q*(t_k) to the nearest actuator limit [m], shape (n,).
        cost_name: Registry name of the cost (``controllers.laws.costs.COSTS``).
        cost_integral: Trapezoid integral of h over the samples [cost unit x s].
        pointwise_integral: The same for the pointwise optimum, min over every candidate
            evaluated at each sample (grid and refinement corridors), ignoring the rate bound:
            a lower bound for every admissible path on those candidates [cost unit x s].
        min_margin: min_k margin [m].
        adot_bound: The uniform a-rate bound, if one was given [m/s] (else NaN).
        qdot_max: The joint-speed limit bounding the self-motion [m/s] (NaN if adot_bound).
        max_adot: max_k |a_k - a_(k-1)| / dt of the plan [m/s].
        max_self_motion_speed: max_k,i |q_i(x_k, a_k) - q_i(x_k, a_(k-1))| / dt, the joint
            speed due to self-motion alone [m/s] (<= qdot_max).
        max_joint_speed: max_k,i |qdot_i| of the plan, task motion included [m/s].
        n_a: Grid points over a.
        margin_required: Joint margin imposed on every sample [m].
    """

    t: np.ndarray
    a: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    x: np.ndarray
    h: np.ndarray
    margin: np.ndarray
    cost_name: str
    cost_integral: float
    pointwise_integral: float
    min_margin: float
    adot_bound: float
    qdot_max: float
    max_adot: float
    max_self_motion_speed: float
    max_joint_speed: float
    n_a: int
    margin_required: float

    def summary(self) -> dict[str, Any]:
        """The plan's figures in people's units (mm, mm/s, s)."""
        return {
            "cost": self.cost_name,
            "cost_integral": self.cost_integral,
            "pointwise_integral": self.pointwise_integral,
            "mean_cost": self.cost_integral / float(self.t[-1] - self.t[0]),
            "min_joint_margin_mm": self.min_margin * 1e3,
            "max_adot_mm_s": self.max_adot * 1e3,
            "max_self_motion_speed_mm_s": self.max_self_motion_speed * 1e3,
            "max_joint_speed_mm_s": self.max_joint_speed * 1e3,
            "samples": len(self.t),
            "dt_s": float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0,
            "n_a": self.n_a,
        }

    def controller_settings(self) -> dict[str, Any]:
        """The plan arrays for ``controllers.laws.planned.PlannedController`` (a
        ``Preparation``)."""
        return {"plan_t": self.t, "plan_q": self.q, "plan_qdot": self.qdot}

    def initial_q(self) -> np.ndarray:
        """A planned run starts on its plan: q*(t_0) [m], shape (4,)."""
        return np.asarray(self.q[0], dtype=float)


def cost_integral(t: np.ndarray, q: np.ndarray, cost: costs.Cost) -> float:
    """Trapezoid integral of h(q(t)) dt over a sampled trajectory [cost unit x s].

    Args:
        t: Times [s], shape (n,).
        q: Configurations [m], shape (n, 4).
        cost: The cost h.
    """
    return float(np.sum(trapezoid_weights(np.asarray(t, dtype=float)) * cost.value(q)))


def _make_cost(cost: str | costs.Cost, params: Params, settings: Mapping[str, Any] | None):
    if isinstance(cost, str):
        return costs.make_cost(cost, params, **dict(settings or {}))
    if settings:
        raise ConfigError("cost_settings needs the cost given by name")
    if not callable(getattr(cost, "value", None)):
        raise ConfigError(
            f"cost = {cost!r}: expected a cost name or object (controllers.laws.costs)"
        )
    return cost


def plan_path(
    path: RcmPath,
    params: Params,
    cost: str | costs.Cost = "joint_limits",
    *,
    cost_settings: Mapping[str, Any] | None = None,
    dt: float = 0.1,
    t_end: float | None = None,
    n_a: int = 401,
    qdot_max: float = 0.02,
    adot_max: float | None = None,
    margin: float = 0.0,
    a_start: float | None = None,
    refine: int = 2,
) -> Plan:
    """Globally optimal self-motion along the path, by dynamic programming (module docstring).

    Minimises the trapezoid integral of h(q(t)) over samples t_k of [0, t_end] (spacing <= dt)
    subject to forward(q(t_k)) = x*(t_k), admissibility (``kinematics.is_admissible``) with a
    joint margin, and the rate bound: by default the self-motion between two samples moves no
    joint faster than qdot_max, max_i |q_i(x_k, a_k) - q_i(x_k, a_(k-1))| <= qdot_max dt (a
    local a-rate bound qdot_max / |dq/da|_inf), or, if adot_max is given, |a_k - a_(k-1)| <=
    adot_max dt.

    Algorithm: a banded DP over the a grid (``n_a`` points, O(n n_a W)), then ``refine``
    passes of iterative dynamic programming (Luus): the same DP over 41 candidates per sample
    in a corridor of +-2 previous steps around the last solution, which divides the a
    resolution by 10 per pass (0.25 mm -> 2.5 um for Table 1 with the defaults) while keeping
    every constraint exact. The corridor contains the previous solution, so refining never
    increases the cost. Without refinement a(t) is a staircase of grid steps whose finite
    differences make qdot* jerky.

    Args:
        path: The RCM path; x*(t) = path.reference(t).x.
        params: Robot parameters.
        cost: A cost name ("joint_limits" = h_a of Eq. 15, "spring_energy" = U1 + U2,
            "distance_to_limits" = barrier) or a cost object.
        cost_settings: Settings of a named cost (e.g. {"p1": 1, "p2": 1}).
        dt: Largest sample period [s] (the control period or coarser).
        t_end: Last sample time [s]; default the path's end time.
        n_a: Grid points over a in [l0c, l0c + delta_ec].
        qdot_max: Joint-speed limit on the self-motion [m/s].
        adot_max: A uniform a-rate bound instead [m/s].
        margin: Required distance of every sample to the actuator limits [m].
        a_start: Start at the candidate of a nearest to this [m] (e.g. the a of a given q0);
            default: free start.
        refine: Refinement passes (0: the grid solution).

    Returns:
        The plan.

    Raises:
        ConfigError: bad settings, or a rate bound that allows no grid step at all.
        InadmissibleError: no admissible path (the message gives the first time, pose and
            reason where the set of reachable candidates becomes empty).
    """
    h = _make_cost(cost, params, cost_settings)
    dt = checks.positive(dt, "dt", unit="s")
    n_a = checks.integer(n_a, "n_a", lo=3)
    margin = checks.nonnegative(margin, "margin", unit="m")
    refine = checks.integer(refine, "refine", lo=0)
    t, X = _samples(path, dt, t_end)
    n, w, step = len(t), trapezoid_weights(t), float(t[1] - t[0])
    rate, bound, qdot_max = _rate_bound(qdot_max, adot_max, step)
    a = np.linspace(params.l0c, params.l0c + params.delta_ec, n_a)
    da = float(a[1] - a[0])
    Q, ok, H = evaluate(X, a, params, h, margin)
    best_pointwise = H.min(axis=1)
    masks = rate.grid_masks(Q, da, step)
    start = None if a_start is None else int(np.argmin(np.abs(a - a_start)))
    j = banded_dp(w, H, masks, start, lambda V, k: check_alive(V, k, t, X, ok, path))
    a_k, q, hk = a[j], Q[np.arange(n), j], H[np.arange(n), j]

    if refine:
        a_k, q, hk, best_pointwise = iterative_dp(
            refine, a_k, (a[0], a[-1]), 2.0 * da, X, w, rate, a_start,
            lambda A: evaluate(X, A, params, h, margin), params, best_pointwise,
        )  # fmt: skip
    return _plan(t, a_k, q, X, hk, w, best_pointwise, h, params, bound, qdot_max, n_a, margin)


def _samples(path: RcmPath, dt: float, t_end: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Sample times t_k of [0, t_end] (evenly, spacing <= dt) [s], and the poses x*(t_k)."""
    T = path.end_time if t_end is None else float(t_end)
    t = np.linspace(0.0, T, max(2, math.ceil(T / dt - 1e-9) + 1))
    return t, np.array([path.reference(float(tk)).x for tk in t])


def _rate_bound(qdot_max: float, adot_max: float | None, step: float):
    """The checked rate bound per sample of ``step`` seconds: (RateBound, the uniform a-rate
    bound [m/s] or NaN, the joint-speed limit [m/s] or NaN)."""
    if adot_max is None:
        qdot_max, bound = checks.positive(qdot_max, "qdot_max", unit="m/s"), math.nan
        return RateBound(qdot_max * step, None), bound, qdot_max
    bound = checks.positive(adot_max, "adot_max", unit="m/s")
    return RateBound(math.nan, bound * step * (1 + 1e-9)), bound, math.nan


def _plan(t, a_k, q, X, hk, w, best_pointwise, h, params, bound, qdot_max, n_a, margin) -> Plan:
    """The Plan of the chosen a_k: its derivatives, margins and figures."""
    n = len(t)
    qdot = np.gradient(q, t, axis=0)
    q_prev_a = np.stack([kinematics.inverse(X[k], a_k[k - 1], params) for k in range(1, n)])
    self_speed = np.max(np.abs(q[1:] - q_prev_a), axis=-1) / np.diff(t)
    m = joint_margin(q, params)
    return Plan(
        t=t,
        a=a_k,
        q=q,
        qdot=qdot,
        x=X,
        h=hk,
        margin=m,
        cost_name=getattr(h, "name", type(h).__name__),
        cost_integral=float(np.sum(w * hk)),
        pointwise_integral=float(np.sum(w * best_pointwise)),
        min_margin=float(m.min()),
        adot_bound=bound,
        qdot_max=float(qdot_max),
        max_adot=float(np.max(np.abs(np.diff(a_k)) / np.diff(t))),
        max_self_motion_speed=float(np.max(self_speed)),
        max_joint_speed=float(np.max(np.abs(qdot))),
        n_a=int(n_a),
        margin_required=float(margin),
    )


# --- scenario glue (what build_controller needs) --------------------------------------------


def plan_scenario(scenario: Scenario, **overrides: Any) -> Plan:
    """The plan of a scenario: its path, robot, cost (and p1, p2 for h_a) and speed limit.

    Settings come from ``scenario.controller`` (``cost`` and its settings, ``plan_dt`` [s],
    ``plan_n_a``, ``plan_qdot_max`` [m/s], ``margin`` [m]:
    ``controllers.laws.planned.PlanSettings``); keyword overrides win. The plan covers the whole
    run (``scenario.duration``). Registered as the preparation of law "global_plan"
    (``tensegrity_sim.preparation.registry``).

    Args:
        scenario: A loaded scenario.
        **overrides: Keyword arguments of ``plan_path`` (e.g. cost="distance_to_limits").
    """
    c = scenario.settings_as("global_plan")
    cost = overrides.pop("cost", c.cost)
    cs = overrides.pop("cost_settings", None)
    if cs is None:
        cs = scenario.cost_settings(cost).to_dict()
    kw: dict[str, Any] = {
        "dt": c.plan_dt,
        "n_a": c.plan_n_a,
        "qdot_max": c.plan_qdot_max,
        "margin": c.margin,
        "t_end": scenario.duration,
    }
    kw |= overrides
    return plan_path(scenario.path, scenario.params, cost, cost_settings=cs, **kw)


def planned_controller_settings(scenario: Scenario, plan: Plan, k_q: float | None = None) -> dict:
    """Arguments for ``make_controller("global_plan", params, **arguments)`` from a scenario.

    ``settings``: the scenario's ``[controller]`` read as the plan's settings (task gains,
    feed-forward, damping, speed limit; ``k_q`` [1/s] replaced when given), and the plan arrays.
    """
    c = scenario.settings_as("global_plan")
    if k_q is not None:
        c = dataclasses.replace(c, k_q=float(k_q))
    return {"settings": c, **plan.controller_settings()}


register_preparation("global_plan", plan_scenario)
