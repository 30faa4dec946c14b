"""A run's health: what can go wrong while the physics carries on (no divergence, no flip).

Three checks, each a warning in the summary when it fires (``status`` then reads
``"warnings"`` instead of ``"ok"``; the run is complete and is not run again by a batch):

* slack cables: ticks where a cable pulls less than ``SLACK_N`` (``is_slack``; a cable cannot
  push; the mechanism is then no longer the tensegrity the model describes);
* spring-range violations: ticks where an equivalent spring is outside [l0, l0 + delta];
* tracking: a mean radius error beyond the band the scenario implies, ``tracking_band``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

from controllers.model import robots

if TYPE_CHECKING:
    from tensegrity_sim.config.scenario import Scenario

__all__ = [
    "FINISHED",
    "SLACK_N",
    "Health",
    "count_chunk",
    "finished",
    "health_of_counts",
    "is_slack",
    "run_health",
    "status_with_health",
    "tracking_band",
]

FINISHED = ("ok", "warnings")
"""Statuses of a run that went to its end (a batch keeps it, a rerun does not redo it)."""
SLACK_N = 1e-6
"""A cable pulling less than this is slack [N] (a taut cable of the paper pulls > 1 N): the one
threshold of the health checks, the environments' reward and the videos' grey cables."""


def is_slack(pull: Any) -> Any:
    """Whether a cable pulling ``pull`` [N] is slack: less than ``SLACK_N``, or not a number
    (a diverged run).

    Args:
        pull: A number (then a bool is returned, at a number's cost: the environments call
            this every step) or an array (then a bool array of its shape).
    """
    if isinstance(pull, np.ndarray):
        return ~(pull >= SLACK_N)
    return not pull >= SLACK_N


class Health(NamedTuple):
    """What a run's health checks measured, and the warnings they give.

    Attributes:
        slack_ticks: Ticks where a cable pulled less than SLACK_N.
        slack_fraction: The same as a fraction of the ticks.
        spring_violation_ticks: Ticks where a spring was outside [l0, l0 + delta].
        spring_violation_fraction: The same as a fraction of the ticks.
        tracking_band_mm: The mean radius error allowed (``tracking_band``) [mm].
        mean_radius_error_mm: The run's mean radius error [mm].
        warnings: One line per check that fired (empty when healthy).
    """

    slack_ticks: int
    slack_fraction: float
    spring_violation_ticks: int
    spring_violation_fraction: float
    tracking_band_mm: float
    mean_radius_error_mm: float
    warnings: tuple[str, ...]

    def to_dict(self) -> dict[str, object]:
        """Plain data for summary.json."""
        d = self._asdict()
        d["warnings"] = list(self.warnings)
        return d


def finished(status: object) -> bool:
    """Whether a summary's status says the run went to its end (``ok`` or ``warnings``)."""
    return status in FINISHED


def tracking_band(scenario: Scenario) -> float:
    """The mean radius error a tracking run stays within [m].

    The proportional law lags a reference moving at speed v by v / P (P the smallest x, y
    gain [1/s]; the paper: 5 mm/s / 2 s^-1 = 2.5 mm, the largest radius error of its Fig. 3
    runs, at the path's corners); the mean error of a run that tracks is below that lag. Pose
    feedback noise adds three of its standard deviations.
    """
    gains = _xy_gains(scenario)
    lag = scenario.path.speed / min(gains) if gains and min(gains) > 0 else 0.0
    return lag + 3.0 * scenario.feedback.noise_position


def _xy_gains(scenario: Scenario) -> tuple[float, ...]:
    """The law's x and y gains [1/s], when it has a task term (a plug-in may not: no band)."""
    c = scenario.controller
    return tuple(float(g) for g in c.gains_si()[:2]) if hasattr(c, "gains_si") else ()


def count_chunk(
    scenario: Scenario,
    cable_tension: np.ndarray,
    spring_lengths: np.ndarray,
    radius_error: np.ndarray,
) -> tuple[int, int, int, float]:
    """What the health checks count in some consecutive ticks of a run.

    Args:
        scenario: The scenario run.
        cable_tension: Cable pulls [N], shape (n, 2).
        spring_lengths: Equivalent spring lengths [m], shape (n, 6), ``kinematics.SPRING_NAMES``.
        radius_error: | |O_m - O_RCM| - R0*(t) | [m], shape (n,).

    Returns:
        (ticks, slack ticks, spring-violation ticks, sum of the radius errors [m]); counts of
        consecutive chunks add up to the run's.
    """
    n = len(radius_error)
    if not n:
        return 0, 0, 0, 0.0
    slack = np.any(is_slack(np.asarray(cable_tension)), axis=1)
    ranges = robots.spring_ranges(scenario.params)
    ell = np.asarray(spring_lengths)
    out = np.any((ell < ranges[:, 0]) | (ell > ranges[:, 1]), axis=1)
    return n, int(slack.sum()), int(out.sum()), float(np.sum(radius_error))


def health_of_counts(scenario: Scenario, ticks: int, slack: int, out: int,
                     radius_sum: float) -> Health:  # fmt: skip
    """The health of a run from its counts (``count_chunk``, summed over its chunks)."""
    band = tracking_band(scenario)
    mean = radius_sum / ticks if ticks else 0.0
    warnings = []
    if slack:
        warnings.append(
            f"slack cables: {slack} of {ticks} ticks ({100 * slack / ticks:.1f} %) with a "
            f"cable pulling < {SLACK_N:g} N (the model assumes taut cables)"
        )
    if out:
        warnings.append(
            f"spring-range violations: {out} of {ticks} ticks ({100 * out / ticks:.1f} %)"
            " with a spring outside [l0, l0 + delta]"
        )
    if ticks and band > 0 and not mean <= band:
        warnings.append(
            f"tracking: mean radius error {1e3 * mean:.3f} mm beyond the band "
            f"{1e3 * band:.3f} mm (path speed / smallest x, y gain + 3 sigma of the noise)"
        )
    frac = (lambda k: k / ticks) if ticks else (lambda k: 0.0)
    return Health(slack, frac(slack), out, frac(out), 1e3 * band, 1e3 * mean, tuple(warnings))


def run_health(
    scenario: Scenario,
    cable_tension: np.ndarray,
    spring_lengths: np.ndarray,
    radius_error: np.ndarray,
) -> Health:
    """The health checks of a run's whole log (arrays as ``count_chunk``)."""
    return health_of_counts(
        scenario, *count_chunk(scenario, cable_tension, spring_lengths, radius_error)
    )


def status_with_health(status: str, health: Health) -> str:
    """``"warnings"`` for an ``ok`` run whose health checks fired; any other status as is."""
    return "warnings" if status == "ok" and health.warnings else status
