"""Metrics of a run: RCM errors, saturation, tensions, spring ranges (vectorised, from logs)."""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from controllers import kinematics, statics
from controllers.costs import JointLimitCost
from controllers.params import Params
from tensegrity_sim.path import rcm_from_pose, tool_axis

__all__ = ["RcmErrors", "rcm_errors", "summary_metrics"]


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
    params: Params,
    rcm,
    convention: str,
    q: np.ndarray | None = None,
) -> dict[str, Any]:
    """The summary numbers of a run (units in the key names; people read these).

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
            the mean h_a (Eq. 15, p1 = p2 = 1) and the mean spring energy U1 + U2.
    """
    e = rcm_errors(x, R0_ref, phi_ref, rcm, convention)
    ranges = kinematics.spring_ranges(params)
    below = spring_lengths < ranges[:, 0]
    above = spring_lengths > ranges[:, 1]
    names = kinematics.SPRING_NAMES
    out = {
        "mean_radius_error_mm": float(np.mean(e.radius) * 1e3),
        "max_radius_error_mm": float(np.max(e.radius) * 1e3),
        "mean_angle_error_deg": float(np.degrees(np.mean(e.angle))),
        "max_angle_error_deg": float(np.degrees(np.max(e.angle))),
        "mean_axis_error_deg": float(np.degrees(np.mean(e.axis))),
        "max_axis_error_deg": float(np.degrees(np.max(e.axis))),
        "saturation_fraction": [float(v) for v in np.mean(saturated, axis=0)],
        "min_cable_tension_N": float(np.min(cable_tension)),
        "spring_range_violations": {
            "fraction_below_l0": {n: float(v) for n, v in zip(names, below.mean(0), strict=True)},
            "fraction_above_l0_plus_delta": {
                n: float(v) for n, v in zip(names, above.mean(0), strict=True)
            },
            "any_fraction": float(np.mean(np.any(below | above, axis=1))),
        },
    }
    if q is not None:
        margin = np.minimum(q - np.asarray(params.q_min), np.asarray(params.q_max) - q)
        out["min_joint_margin_mm"] = float(np.min(margin) * 1e3)
        out["mean_h_a"] = float(np.mean(JointLimitCost(params).value(q)))
        out["mean_spring_energy_J"] = float(np.mean(statics.potential_energy(q, params)))
    return out
