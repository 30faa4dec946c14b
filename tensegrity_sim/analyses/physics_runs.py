"""The integration study's closed-loop cases: a scenario's run under each physics setting
against the same run under the converged reference (``physics_grid.REFERENCE``).

A run case is a scenario file, one of its variants and a duration ("path": the whole run);
each setting's run is ``loop.simulate`` in this process (sequential: the CPU time per
simulated second is the run's own), its summary metrics (``runs.metrics.log_metrics``) and its
deviation from the reference run tick by tick (the same control rate: the same ticks). A
setting the scenario refuses (a step beyond the integrator's stable range) is a row with the
message.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from controllers.errors import ConfigError
from tensegrity_sim.analyses.physics_grid import REFERENCE, PhysicsPoint
from tensegrity_sim.config.scenario import Scenario, load_scenario
from tensegrity_sim.runs.loop import simulate
from tensegrity_sim.runs.metrics import log_metrics

__all__ = ["RUN_CASES", "RunCase", "run_case", "scenario_of"]

ROOT = Path(__file__).resolve().parents[2]
METRICS = ("mean_radius_error_mm", "max_radius_error_mm", "mean_angle_error_deg",
           "max_angle_error_deg", "min_cable_tension_N", "saturation_any_fraction")  # fmt: skip


class RunCase(NamedTuple):
    """A closed-loop case of the study.

    Attributes:
        file: The scenario file (relative to the repository).
        variants: Its ``[[compare.variant]]`` names run under each setting.
        duration: Simulated time of the grid's runs [s], or None: the whole run.
        doc: What the case is, for the tables.
    """

    file: str
    variants: tuple[str, ...]
    duration: float | None
    doc: str


RUN_CASES = {
    "fig3": RunCase("scenarios/paper_fig3.toml", ("k0", "k1e6"), None,
                    "the paper's Fig. 3 runs (5 mm/s, 120 s)"),
    "fast": RunCase("scenarios/fast_50mms.toml", ("eq14",), None,
                    "the paper's path at 50 mm/s, Eq. 14 at 250 Hz (cables go slack)"),
    "gravity": RunCase("scenarios/gravity_payload_025.toml", ("aware_model",), 10.0,
                       "under gravity with 0.25 kg at O_m, the gravity-aware law (10 s)"),
    "tissue": RunCase("scenarios/gravity_tissue.toml", ("aware_model",), 10.0,
                      "under gravity, the tool in tissue (500 N/m), gravity-aware (10 s)"),
}  # fmt: skip
"""The closed-loop cases by name."""


def scenario_of(case: RunCase, variant: str, point: PhysicsPoint,
                duration: float | None) -> Scenario:  # fmt: skip
    """The case's scenario, variant and setting (ConfigError when it refuses the setting)."""
    base = load_scenario(ROOT / case.file)
    sets = dict(next(v.set for v in base.variants if v.name == variant))
    if duration is not None:
        sets["sim.duration"] = duration
    return base.with_overrides(sets | point.overrides())


def _one(sc: Scenario) -> tuple[dict[str, Any], np.ndarray | None]:
    """Run a scenario: (its row figures, its true poses [m, m, rad] per tick or None)."""
    t0 = time.process_time()
    log = simulate(sc, progress=False)
    cpu = time.process_time() - t0
    row: dict[str, Any] = {
        "status": log.status,
        "failure": log.error or "",
        "cpu_s_per_simulated_s": cpu / max(sc.duration, 1e-9),
        "loop_s_per_simulated_s": log.wall_time / max(sc.duration, 1e-9),
    }
    if not len(log.data):
        return row, None
    m = log_metrics(sc, log)
    row |= {k: m[k] for k in METRICS}
    return row, log.group("pose")


def _deviation(pose: np.ndarray, ref: np.ndarray) -> dict[str, float]:
    """The largest and mean deviation of O_m [mm] and phi [deg] from the reference run's."""
    n = min(len(pose), len(ref))
    d = np.hypot(*(pose[:n, :2] - ref[:n, :2]).T) * 1e3
    a = np.degrees(np.abs(pose[:n, 2] - ref[:n, 2]))
    return {"deviation_max_mm": float(d.max()), "deviation_mean_mm": float(d.mean()),
            "deviation_angle_max_deg": float(a.max())}  # fmt: skip


def run_case(name: str, points: Sequence[PhysicsPoint], *, full: bool = False,
             reference: PhysicsPoint = REFERENCE) -> list[dict[str, Any]]:  # fmt: skip
    """Each setting's runs of a case against the reference's, per variant.

    Args:
        name: A key of ``RUN_CASES``.
        points: The settings.
        full: Whole runs even where the case shortens the grid's (the finalists).
        reference: The converged setting the runs are compared with (run first).

    Returns:
        Per setting and variant: the setting, ``variant``, ``duration``, the run's status and
        ``METRICS``, ``relative`` (each metric's relative change from the reference run's),
        the deviation from the reference run and the CPU time per simulated second.
    """
    case = RUN_CASES[name]
    duration = None if full else case.duration
    rows = []
    for variant in case.variants:
        ref_row, ref_pose = _one(scenario_of(case, variant, reference, duration))
        for pt in [reference, *points]:
            try:
                sc = scenario_of(case, variant, pt, duration)
            except ConfigError as e:
                rows.append({**pt.as_dict(), "variant": variant, "status": "refused",
                             "failure": str(e)})  # fmt: skip
                continue
            row, pose = (ref_row, ref_pose) if pt == reference else _one(sc)
            if pose is not None and ref_pose is not None:
                row = row | _deviation(pose, ref_pose) | {"relative": {
                    k: (row[k] - ref_row[k]) / abs(ref_row[k]) if ref_row.get(k) else None
                    for k in METRICS if k in row}}  # fmt: skip
            rows.append({**pt.as_dict(), "variant": variant, "duration": sc.duration, **row})
    return rows
