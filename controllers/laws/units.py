"""The paper's units, converted to SI once (Section 3, Table 1; docs/paper-notes.md (h)).

Everything in code is SI: lengths [m], angles [rad], forces [N], energies [J]. The paper works
in millimetres and degrees (Table 1: mm, N/mm), and its control settings only make sense in
those units. This module is the one place where they are converted.

**Gains P = -diag(2, 2, 0.1).** Eq. 13 reads qdot = J^+ P (x - x*), with J in the paper's
units: the position rows in [mm/mm] and the angle row in [rad/mm] (Eqs. 7-10 give phi in
radians). The published angle errors (0.22 deg / 0.19 deg) are reproduced only when the task
error is fed in [mm] for positions and in [deg] for phi (docs/paper-notes.md (h)). Then

* position rows: xdot [mm/s] = -g [1/s] * e [mm], i.e. xdot [m/s] = -g * e [m]: g_SI = g;
* angle row: the commanded phidot, in the [rad/s] of J's angle row, is -g * e_deg =
  -g * (180/pi) * e_rad, so the effective SI gain is g_SI = g * 180/pi [1/s]
  (0.1 -> 5.7296 1/s; taken literally, 0.1 1/s in radians makes phi lag by 8-12 deg).

``gains_from_paper`` takes the magnitudes inside -diag(...), e.g. (2, 2, 0.1), and returns the
positive SI gains used by ``controllers.laws.redundancy`` (which sets P = -diag(gains)).

**Null-space gain k (Eq. 14).** The term qdot = -k (I - J^+ J) grad h has units
[length/s] = [k] * [h] / [length], so [k] = [length^2 / (s [h])]. In the paper q is in [mm]:

* h_a (Eq. 15) and the barrier h_d are dimensionless in both systems, so k is in [mm^2/s]
  and k_SI = k_paper * (1e-3)^2 = k_paper * 1e-6 [m^2/s]: the paper's k = 1e6 is 1 m^2/s;
* the spring energy with K in [N/mm] and lengths in [mm] is in [N mm] = 1e-3 [J], its
  gradient in [N mm / mm] = [N] in both systems, so k is in [mm/(N s)] and
  k_SI = k_paper * 1e-6 / 1e-3 = k_paper * 1e-3 [m/(N s)].

In general k_SI = k_paper * MM^2 / H_PAPER_TO_SI[cost], with H_PAPER_TO_SI the factor taking h
from the paper's units to SI (1 for dimensionless costs, 1e-3 for an energy in N mm): each
registered cost class declares it (``h_paper_to_si``), so a plug-in cost converts too.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence

import numpy as np

from controllers.errors import ConfigError
from controllers.laws import registry
from controllers.model import checks

__all__ = [
    "DEG",
    "H_PAPER_TO_SI",
    "MM",
    "PAPER_GAINS",
    "PAPER_GAINS_SI",
    "PAPER_K",
    "gains_from_paper",
    "gains_to_paper",
    "k_from_paper",
    "k_to_paper",
    "pose_from_paper",
    "pose_to_paper",
]

MM = 1e-3  # [m] per [mm]
DEG = math.pi / 180.0  # [rad] per [deg]


class _HFactors(Mapping[str, float]):
    """Live view cost name -> the cost class's ``h_paper_to_si``."""

    def __getitem__(self, name: str) -> float:
        return float(registry.COSTS[name].h_paper_to_si)

    def __iter__(self) -> Iterator[str]:
        return iter(registry.COSTS)

    def __len__(self) -> int:
        return len(registry.COSTS)


H_PAPER_TO_SI: Mapping[str, float] = _HFactors()
"""Factor taking each registered cost from the paper's units to SI (h_a, the barrier: 1;
the spring energy: 1e-3, [N mm] -> [J])."""

PAPER_GAINS: tuple[float, float, float] = (2.0, 2.0, 0.1)
"""The paper's P = -diag(2, 2, 0.1): magnitudes, task error in (mm, mm, deg) [1/s]."""

PAPER_K: float = 1e6
"""The paper's k for h_a with p1 = p2 = 1 [mm^2/s]."""


def _gains3(g: Sequence[float], name: str) -> tuple[float, float, float]:
    try:
        return checks.vector(g, name, 3, lo=0.0, lo_open=True)  # type: ignore[return-value]
    except ConfigError as e:
        raise ConfigError(
            f"{e}: the magnitudes of P = -diag(...) (e.g. the paper's P = -diag(2, 2, 0.1) "
            "is (2, 2, 0.1))"
        ) from None


def gains_from_paper(P_diag_paper: Sequence[float]) -> tuple[float, float, float]:
    """SI gains from the paper's P = -diag(g_x, g_y, g_phi) (task error in mm, mm, deg).

    g_x, g_y unchanged [1/s]; g_phi_SI = g_phi * 180/pi [1/s] (module docstring).

    Args:
        P_diag_paper: The magnitudes (g_x, g_y, g_phi), all > 0, e.g. (2, 2, 0.1).

    Returns:
        Positive SI gains [1/s] for ``redundancy`` controllers (P = -diag(gains)).

    Raises:
        ConfigError: not 3 finite positive numbers.
    """
    gx, gy, gphi = _gains3(P_diag_paper, "P_diag_paper")
    return (gx, gy, gphi * 180.0 / math.pi)


def gains_to_paper(gains_si: Sequence[float]) -> tuple[float, float, float]:
    """Inverse of ``gains_from_paper``: SI gains [1/s] -> the paper's magnitudes of -diag(P)."""
    gx, gy, gphi = _gains3(gains_si, "gains_si")
    return (gx, gy, gphi * math.pi / 180.0)


PAPER_GAINS_SI: tuple[float, float, float] = gains_from_paper(PAPER_GAINS)
"""(2, 2, 0.1 * 180/pi ~ 5.7296) [1/s]: the paper's gains in SI."""


def _k_factor(cost_name: str) -> float:
    registry.cost_entry(cost_name)  # ConfigError listing the valid names
    return MM * MM / H_PAPER_TO_SI[cost_name]


def k_from_paper(k_paper: float, cost_name: str) -> float:
    """Null-space gain in SI from the paper's (q in mm): k_SI = k_paper * MM^2 / H_PAPER_TO_SI.

    Args:
        k_paper: k in [mm^2 / (s [h]_paper)], e.g. 1e6 for h_a.
        cost_name: "joint_limits" or "distance_to_limits" (factor 1e-6, k_SI in [m^2/s]) or
            "spring_energy" (factor 1e-3, k_SI in [m/(N s)]).

    Raises:
        ConfigError: unknown cost name (the message lists the valid names) or bad k.
    """
    return checks.nonnegative(k_paper, "k_paper") * _k_factor(cost_name)


def k_to_paper(k_si: float, cost_name: str) -> float:
    """Inverse of ``k_from_paper``: k_SI -> the paper's k (q in mm)."""
    return checks.nonnegative(k_si, "k_si") / _k_factor(cost_name)


def pose_from_paper(x_paper: Sequence[float]) -> np.ndarray:
    """[x mm, y mm, phi deg] -> [x, y, phi] ([m], [m], [rad]), shape (3,) or (n, 3)."""
    x = np.asarray(x_paper, dtype=float)
    return x * np.array([MM, MM, DEG])


def pose_to_paper(x: Sequence[float]) -> np.ndarray:
    """[x, y, phi] ([m], [m], [rad]) -> [x mm, y mm, phi deg], shape (3,) or (n, 3)."""
    x = np.asarray(x, dtype=float)
    return x / np.array([MM, MM, DEG])
