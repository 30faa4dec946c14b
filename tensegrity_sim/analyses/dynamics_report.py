"""The dynamic validation's report: per-configuration comparisons, the summary, its JSON.

``tensegrity_sim.analyses.validate_dynamics`` fills it; the pass bounds are ``BOUNDS``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from controllers.model.stack import Robot
from tensegrity_sim.analyses.plant_dynamics import S_MAX

__all__ = ["BOUNDS", "CHANNELS", "DynamicsReport", "DynamicsSample"]

# Pass bounds (issue "Dynamics", item 2): modes slower than s_max [1/s] within eigenvalue_rel,
# step transients within step_rel of their peak.
BOUNDS = {"s_max": S_MAX, "eigenvalue_rel": 0.02, "step_rel": 0.02}
CHANNELS = ("x", "y", "phi")  # the pose channels of a step transient


class DynamicsSample(NamedTuple):
    """One configuration's comparison.

    Attributes:
        q: Configuration [m], shape (4,).
        eigenvalues_model: Compared modes of the model [1/s], shape (k,).
        eigenvalues_mujoco: The matching MuJoCo modes at the refined step [1/s], shape (k,).
        eigen_errors: |s_model - s_mujoco| / |s_mujoco|, shape (k,).
        eigenvalues_mujoco_model_step: The matching MuJoCo modes at the model's own step.
        eigen_errors_model_step: Their relative errors, shape (k,).
        step_amplitudes: Set-point step of each actuator [m], shape (4,).
        step_errors: max_t |y_mujoco - y_model| / max_t |y_mujoco| per actuator (rows) and pose
            channel x, y, phi (columns), at the refined step, shape (4, 3).
        step_errors_model_step: The same at the model's own step, shape (4, 3).
        step_peaks: max_t |y_mujoco| ([m], [m], [rad]), shape (4, 3).
        step_errors_half: For an actuator whose step missed the bound, the errors of the same
            comparison at half the step (NaN for the others), shape (4, 3): an error that
            halves with the step is the plant's nonlinearity, which no linear model has.
        force_margin: Smallest distance of a servo force to its range during MuJoCo's
            transients [N] (sampled every ``sample_dt``).
        rest_velocity: max |qvel| when linearised (the rest check) [m/s or rad/s].
        failure: What went wrong (simulation error, slack or saturated servo), or "".
    """

    q: np.ndarray
    eigenvalues_model: np.ndarray
    eigenvalues_mujoco: np.ndarray
    eigen_errors: np.ndarray
    eigenvalues_mujoco_model_step: np.ndarray
    eigen_errors_model_step: np.ndarray
    step_amplitudes: np.ndarray
    step_errors: np.ndarray
    step_errors_model_step: np.ndarray
    step_peaks: np.ndarray
    step_errors_half: np.ndarray
    force_margin: float
    rest_velocity: float
    failure: str

    def passed(self) -> bool:
        """Every compared mode and every step channel within its bound, no failure."""
        return (
            not self.failure
            and len(self.eigen_errors) > 0
            and float(self.eigen_errors.max()) <= BOUNDS["eigenvalue_rel"]
            and float(self.step_errors.max()) <= BOUNDS["step_rel"]
        )


class DynamicsReport(NamedTuple):
    """Outcome of ``validate_dynamics``.

    Attributes:
        params: Robot parameters.
        samples: One entry per compared configuration.
        skipped: Configurations drawn but not linearisable (static servo loads out of range),
            as (q [m], reason).
        timestep: The model's integration step [s].
        refined_timestep: The step of the compared runs [s].
        duration: Length of each step transient [s].
        sample_dt: Sample interval of the transients [s].
        seed: Seed of the configurations.
        wall_time: Time taken [s].
    """

    params: Robot
    samples: list[DynamicsSample]
    skipped: list[tuple[np.ndarray, str]]
    timestep: float
    refined_timestep: float
    duration: float
    sample_dt: float
    seed: int
    wall_time: float

    def passed(self) -> bool:
        """At least one sample, and every sample passed."""
        return len(self.samples) > 0 and all(s.passed() for s in self.samples)

    def summary(self) -> dict:
        """Max and mean errors over the samples (fractions, not %)."""
        ok = [s for s in self.samples if not s.failure]

        def stats(key, finite=False):
            v = np.concatenate([np.ravel(getattr(s, key)) for s in ok]) if ok else np.zeros(0)
            v = v[np.isfinite(v)] if finite else v
            return {"max": float(v.max()) if v.size else None,
                    "mean": float(v.mean()) if v.size else None}  # fmt: skip

        return {
            "samples": len(self.samples),
            "passed": sum(s.passed() for s in self.samples),
            "failures": sum(bool(s.failure) for s in self.samples),
            "skipped": len(self.skipped),
            "modes_compared": int(sum(len(s.eigen_errors) for s in ok)),
            "eigen_error": stats("eigen_errors"),
            "eigen_error_model_step": stats("eigen_errors_model_step"),
            "step_error": stats("step_errors"),
            "step_error_model_step": stats("step_errors_model_step"),
            "step_bound_missed": int(sum(np.sum(~np.isnan(s.step_errors_half[:, 0])) for s in ok)),
            "step_error_at_half_step": stats("step_errors_half", finite=True),
        }

    def to_json(self) -> dict:
        """The report as JSON-ready data, SI units ([m], [1/s], fractions)."""

        def pairs(s):
            return [[float(v.real), float(v.imag)] for v in s]

        return {
            "kind": "dynamic validation",
            "params": self.params.to_dict(),  # a stack: its stage tables
            "bounds": dict(BOUNDS),
            "timestep_s": self.timestep,
            "refined_timestep_s": self.refined_timestep,
            "step_duration_s": self.duration,
            "sample_dt_s": self.sample_dt,
            "seed": self.seed,
            "wall_time_s": self.wall_time,
            "passed": self.passed(),
            "summary": self.summary(),
            "skipped": [{"q": q.tolist(), "reason": r} for q, r in self.skipped],
            "configurations": [
                {
                    "q": s.q.tolist(),
                    "passed": s.passed(),
                    "failure": s.failure,
                    "eigenvalues_model": pairs(s.eigenvalues_model),
                    "eigenvalues_mujoco": pairs(s.eigenvalues_mujoco),
                    "eigen_errors": s.eigen_errors.tolist(),
                    "eigenvalues_mujoco_model_step": pairs(s.eigenvalues_mujoco_model_step),
                    "eigen_errors_model_step": s.eigen_errors_model_step.tolist(),
                    "step_amplitudes": s.step_amplitudes.tolist(),
                    "step_channels": list(CHANNELS),
                    "step_errors": s.step_errors.tolist(),
                    "step_errors_model_step": s.step_errors_model_step.tolist(),
                    "step_peaks": s.step_peaks.tolist(),
                    "step_errors_half": [
                        [None if math.isnan(v) else v for v in row]
                        for row in s.step_errors_half.tolist()
                    ],
                    "force_margin_N": s.force_margin if math.isfinite(s.force_margin) else None,
                    "rest_velocity": s.rest_velocity,
                }
                for s in self.samples
            ],
        }
