"""Metrics of a run: RCM errors, saturation, tensions, spring ranges (vectorised, from logs).

Every metric of ``summary_metrics`` declares in ``COMBINE`` how the metrics of consecutive
chunks of a run combine into the whole run's (``combine_metrics``: a run is written in chunks,
``runs.runwriter``); a new metric needs its rule there.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from controllers.laws.costs import JointLimitCost
from controllers.model import robots
from controllers.model.quadrature import trapezoid_weights
from controllers.model.stack import Robot, Stack
from tensegrity_sim.config.path import rcm_from_pose, tool_axis
from tensegrity_sim.plant.layout import layout_of
from tensegrity_sim.runs.health import SLACK_N

if TYPE_CHECKING:
    from tensegrity_sim.config.scenario import Scenario
    from tensegrity_sim.plant.runlog import RunLog

__all__ = [
    "COMBINE",
    "INTEGRAL",
    "MAX",
    "MEAN",
    "MIN",
    "SPAN",
    "Combine",
    "RcmErrors",
    "at_min",
    "combine_metrics",
    "log_metrics",
    "rcm_errors",
    "summary_metrics",
]

ACT = ("b1", "b2", "c1", "c2")
CABLES = ("c1", "c2")


class RcmErrors(NamedTuple):
    """Errors on the RCM constraint, each shape (n,).

    Attributes:
        radius: | |O_m - O_RCM| - R0*(t) | [m].
        angle: | phi - phi*(t) | [rad].
        axis: Angle between the tool axis and the line O_m -> O_RCM [rad].
    """

    radius: np.ndarray
    angle: np.ndarray
    axis: np.ndarray


def rcm_errors(x, R0_ref, phi_ref, rcm, convention: str) -> RcmErrors:
    """Errors on the RCM constraint (the paper's Fig. 3 bottom, plus the tool-axis error).

    Args:
        x: Measured poses [x, y, phi] ([m], [m], [rad]), shape (n, 3).
        R0_ref: Reference tool distance [m], shape (n,).
        phi_ref: Reference orientation [rad], shape (n,).
        rcm: O_RCM [m], shape (2,).
        convention: ``"paper"`` or ``"normal"`` (defines the tool axis).
    """
    x = np.asarray(x, dtype=float)
    r, towards = rcm_from_pose(x, rcm)
    axis = tool_axis(x[:, 2], convention)
    cosang = np.clip(np.sum(axis * towards, axis=-1), -1.0, 1.0)
    return RcmErrors(
        np.abs(r - np.asarray(R0_ref)), np.abs(x[:, 2] - np.asarray(phi_ref)), np.arccos(cosang)
    )


def summary_metrics(
    x: np.ndarray,
    R0_ref: np.ndarray,
    phi_ref: np.ndarray,
    saturated: np.ndarray,
    cable_tension: np.ndarray,
    spring_lengths: np.ndarray,
    params: Robot,
    rcm,
    convention: str,
    q: np.ndarray | None = None,
    t: np.ndarray | None = None,
    t_start: float | None = None,
    min_pull: float = 0.0,
) -> dict[str, Any]:
    """The summary numbers of a run (units in the key names; people read these).

    Each key has its rule in ``COMBINE`` (how chunks of a run combine into the whole run's).

    Args:
        x: True poses, shape (n, 3).
        R0_ref: Reference R0 [m], shape (n,).
        phi_ref: Reference phi [rad], shape (n,).
        saturated: Whether each actuator's command was clipped at that tick, shape (n, 4).
        cable_tension: Cable pulls [N], shape (n, 2).
        spring_lengths: Equivalent spring lengths [m], shape (n, 6).
        params: Robot parameters (for the spring ranges).
        rcm: O_RCM [m].
        convention: RCM convention.
        q: Measured actuator lengths [m], shape (n, 4): adds the distance to the joint limits,
            the mean h_a (Eq. 15, p1 = p2 = 1), the mean spring energy U1 + U2 and the dynamic
            deviation x - forward(q) (mean and max of its position part [mm], mean |phi| part
            [deg]).
        t: Times of the samples [s], shape (n,): adds the smallest cable pull after the first
            second, when the actuators saturated, when the
            distance to the joint limits was smallest (with ``q``) and the time integrals of
            h_a and of U1 + U2 (trapezoidal rule, with ``q``).
        t_start: When the run began [s] (the samples may be a later part of it, as when a run
            is written in chunks); None: ``t[0]``.
        min_pull: T_min [N] (``tension.min_pull``): with ``t``, adds per cable the least pull
            (and after the first second), the time below T_min (below ``SLACK_N`` when T_min
            is 0: slack) and the tension margin, least pull after 1 s - T_min.
    """
    e = rcm_errors(x, R0_ref, phi_ref, rcm, convention)
    ranges = robots.spring_ranges(params)
    below = spring_lengths < ranges[:, 0]
    above = spring_lengths > ranges[:, 1]
    names = robots.spring_names(params)
    out = {
        "mean_radius_error_mm": float(np.mean(e.radius) * 1e3),
        "max_radius_error_mm": float(np.max(e.radius) * 1e3),
        "mean_angle_error_deg": float(np.degrees(np.mean(e.angle))),
        "max_angle_error_deg": float(np.degrees(np.max(e.angle))),
        "mean_axis_error_deg": float(np.degrees(np.mean(e.axis))),
        "max_axis_error_deg": float(np.degrees(np.max(e.axis))),
        "saturation_fraction": [float(v) for v in np.mean(saturated, axis=0)],
        "saturation_any_fraction": float(np.mean(np.any(saturated, axis=1))),
        "min_cable_tension_N": float(np.min(cable_tension)),
        "spring_range_violations": {
            "fraction_below_l0": {n: float(v) for n, v in zip(names, below.mean(0), strict=True)},
            "fraction_above_l0_plus_delta": {
                n: float(v) for n, v in zip(names, above.mean(0), strict=True)
            },
            "any_fraction": float(np.mean(np.any(below | above, axis=1))),
        },
    }
    if t is not None:
        t = np.asarray(t, dtype=float)
        out |= _timed(t, t[0] if t_start is None else t_start, saturated, cable_tension)
        out |= _pulls(
            t, t[0] if t_start is None else t_start, cable_tension, min_pull, _cable_names(params)
        )
    if q is not None:
        out |= _of_configuration(np.asarray(x, dtype=float), q, params, t)
    return out


def _timed(t: np.ndarray, start: float, saturated: np.ndarray,
           cable_tension: np.ndarray) -> dict[str, Any]:  # fmt: skip
    """The metrics of the sample times ``t`` [s] of a run that began at ``start`` [s]."""
    any_sat = np.any(saturated, axis=1)
    late = t >= start + 1.0  # after the first second (the start from rest)
    return {
        "min_cable_tension_after_1s_N": (
            float(np.min(cable_tension[late])) if late.any() else None
        ),
        "saturation_t_range_s": (
            [float(t[any_sat].min()), float(t[any_sat].max())] if any_sat.any() else None
        ),
    }  # fmt: skip


def _cable_names(params: Robot) -> tuple[str, ...]:
    """The cables' names in the order of the ``cable_tension`` columns (the paper's c1, c2)."""
    if isinstance(params, Stack):
        return tuple(params.actuator_names[i] for i in params.cable_actuators)
    return CABLES


def _pulls(t: np.ndarray, start: float, cable_tension: np.ndarray, min_pull: float,
           cables: tuple[str, ...] = CABLES) -> dict[str, Any]:  # fmt: skip
    """Per cable (c1, c2, or a stack's): least pull, least after 1 s, time below T_min, margin
    [N, s]."""
    T = np.asarray(cable_tension, dtype=float)
    late = t >= start + 1.0
    floor = max(min_pull, SLACK_N)
    below = ~(floor <= T)  # NaN (a diverged run) counts as below
    w = trapezoid_weights(t)
    least = T.min(axis=0)
    after = T[late].min(axis=0) if late.any() else [None] * len(cables)
    return {
        "min_pull_setting_N": float(min_pull),
        "cable_min_pull_N": {c: float(v) for c, v in zip(cables, least, strict=True)},
        "cable_min_pull_after_1s_N": {
            c: None if v is None else float(v) for c, v in zip(cables, after, strict=True)
        },
        "cable_time_below_min_pull_s": {
            c: float(np.sum(w * below[:, i])) for i, c in enumerate(cables)
        },
        "tension_margin_N": {
            c: None if v is None else float(v) - min_pull
            for c, v in zip(cables, after, strict=True)
        },
    }


def _of_configuration(x: np.ndarray, q: np.ndarray, params: Robot,
                      t: np.ndarray | None) -> dict[str, Any]:  # fmt: skip
    """The metrics of the measured actuator lengths q [m] (and of the times t [s], if any)."""
    margin = np.min(np.minimum(q - np.asarray(params.q_min), np.asarray(params.q_max) - q), 1)
    ha = JointLimitCost(params).value(q)
    U = robots.potential_energy(q, params)
    # the dynamic deviation: true pose - forward(measured q) (0 for a quasi-static plant)
    dev = x - robots.forward(q, params)
    dxy = np.hypot(dev[:, 0], dev[:, 1])
    out = {
        "mean_dynamic_deviation_mm": float(np.mean(dxy) * 1e3),
        "max_dynamic_deviation_mm": float(np.max(dxy) * 1e3),
        "mean_dynamic_deviation_deg": float(np.degrees(np.mean(np.abs(dev[:, 2])))),
        "min_joint_margin_mm": float(np.min(margin) * 1e3),
        "mean_h_a": float(np.mean(ha)),
        "mean_spring_energy_J": float(np.mean(U)),
    }
    if t is not None:
        w = trapezoid_weights(t)
        out["t_min_joint_margin_s"] = float(t[int(np.argmin(margin))])
        out["h_a_integral_s"] = float(np.sum(w * ha))
        out["spring_energy_integral_Js"] = float(np.sum(w * U))
    return out


class Combine(NamedTuple):
    """How one metric of consecutive chunks of a run combines into the whole run's.

    Attributes:
        how: ``"mean"`` (``MEAN``: weighted by the chunks' rows, element by element in lists
            and tables), ``"min"`` or ``"max"`` (``MIN``, ``MAX``: element by element, over the
            chunks that have a value; None where a chunk had no such sample), ``"span"``
            (``SPAN``: [first, last] time ranges joined, None if no chunk has one),
            ``"integral"`` (``INTEGRAL``: the chunks' time integrals summed, plus the trapezoid
            across each seam), ``"at_min"`` (``at_min(of)``: the value of the chunk where
            metric ``of`` is smallest).
        of: The metric an ``"at_min"`` rule follows.
    """

    how: str
    of: str | None = None


MEAN, MIN, MAX, SPAN, INTEGRAL = (Combine(h) for h in ("mean", "min", "max", "span", "integral"))


def at_min(of: str) -> Combine:
    """The rule of a metric taken from the chunk where metric ``of`` is smallest."""
    return Combine("at_min", of)


COMBINE: Mapping[str, Combine] = MappingProxyType({
    "mean_radius_error_mm": MEAN,
    "max_radius_error_mm": MAX,
    "mean_angle_error_deg": MEAN,
    "max_angle_error_deg": MAX,
    "mean_axis_error_deg": MEAN,
    "max_axis_error_deg": MAX,
    "saturation_fraction": MEAN,
    "saturation_any_fraction": MEAN,
    "min_cable_tension_N": MIN,
    "spring_range_violations": MEAN,
    "min_cable_tension_after_1s_N": MIN,
    "saturation_t_range_s": SPAN,
    "min_pull_setting_N": MIN,
    "cable_min_pull_N": MIN,
    "cable_min_pull_after_1s_N": MIN,
    "cable_time_below_min_pull_s": INTEGRAL,
    "tension_margin_N": MIN,
    "mean_dynamic_deviation_mm": MEAN,
    "max_dynamic_deviation_mm": MAX,
    "mean_dynamic_deviation_deg": MEAN,
    "min_joint_margin_mm": MIN,
    "mean_h_a": MEAN,
    "mean_spring_energy_J": MEAN,
    "t_min_joint_margin_s": at_min("min_joint_margin_mm"),
    "h_a_integral_s": INTEGRAL,
    "spring_energy_integral_Js": INTEGRAL,
})  # fmt: skip
"""The rule of every key of ``summary_metrics`` (with q and t), in its order."""


def combine_metrics(parts: Sequence[tuple[int, Mapping[str, Any]]],
                    seams: Sequence[Mapping[str, Any]] = ()) -> dict[str, Any]:  # fmt: skip
    """The summary metrics of a whole run from those of its consecutive chunks (``COMBINE``).

    Args:
        parts: (rows, ``summary_metrics`` of the chunk) per chunk, in time order.
        seams: The metrics of each pair of rows across a seam (len(parts) - 1 of them): the
            trapezoids between chunks of the time integrals.

    Raises:
        ValueError: for a metric without a rule in ``COMBINE`` (a new metric needs one).
    """
    if len(parts) == 1:
        return dict(parts[0][1])
    weights = np.array([n for n, _ in parts], dtype=float)
    out: dict[str, Any] = {}
    for key in parts[0][1]:
        rule = COMBINE.get(key)
        if rule is None:
            raise ValueError(f"metric {key!r}: no rule to combine it over chunks (metrics.COMBINE)")
        values = [m[key] for _, m in parts]
        match rule.how:
            case "at_min":
                out[key] = values[int(np.argmin([m[rule.of] for _, m in parts]))]
            case "span":
                spans = [v for v in values if v is not None]
                out[key] = [min(s[0] for s in spans), max(s[1] for s in spans)] if spans else None
            case "integral":
                out[key] = _summed([*values, *(s[key] for s in seams)])
            case _:
                out[key] = _elementwise(rule.how, values, weights)
    return out


def _summed(values: list[Any]) -> Any:
    """The sum of the values, key by key in tables (the integrals of the chunks and seams)."""
    if isinstance(values[0], Mapping):
        return {k: _summed([v[k] for v in values]) for k in values[0]}
    return float(sum(values))


def _elementwise(how: str, values: list[Any], weights: np.ndarray) -> Any:
    """The mean (weighted by rows), min or max of the chunks' values, element by element."""
    first = values[0]
    if isinstance(first, Mapping):
        return {k: _elementwise(how, [v[k] for v in values], weights) for k in first}
    if isinstance(first, list):
        return [_elementwise(how, list(col), weights) for col in zip(*values, strict=True)]
    if how == "mean":
        return float(np.dot(weights, values) / weights.sum())
    known = [v for v in values if v is not None]  # None: the chunk had no such sample
    return float((max if how == "max" else min)(known)) if known else None


def log_metrics(scenario: Scenario, log: RunLog, t_start: float | None = None) -> dict[str, Any]:
    """``summary_metrics`` of a closed-loop log (what a run folder's summary.json holds).

    Args:
        scenario: The scenario that was run.
        log: ``runlog.RunLog`` with at least one row.
        t_start: When the run began [s], if the log holds a later part of it.
    """
    lay = layout_of(scenario.params)  # the robot's columns (a stack's have its names)
    D, column, group = log.data, lay.column, lay.group
    return summary_metrics(
        group(D, "pose"), column(D, "R0_ref"), column(D, "phi_ref"), group(D, "sat"),
        group(D, "cable_tension"), group(D, "spring"), scenario.params,
        scenario.path.rcm, scenario.path.convention, q=group(D, "q"), t=column(D, "t"),
        t_start=t_start, min_pull=scenario.tension.min_pull,
    )  # fmt: skip
