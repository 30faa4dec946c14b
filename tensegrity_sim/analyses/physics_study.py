"""The integration study (docs/integration.md): MuJoCo's integrators x steps x solver settings
on this plant, against a converged reference, case by case.

Cases (``CASES``): ``modes`` (slow modes against the continuous dynamics), ``stability``
(over the paper path's configurations), ``cost`` (bare ``mj_step`` per simulated second),
``solver`` (the solver settings one at a time: modes at q, statics, cost), ``statics``
(``validate``, ``validate --gravity``), and the closed-loop cases ``fig3``, ``fast``,
``gravity``, ``tissue`` (``physics_runs``), run on the integrator x step grid, shortened where
the case says, and ``finalists`` (the named settings' full runs of every closed-loop case).
Each case writes ``DIR/<case>.json`` (rows of plain data: the setting and its figures); the
tables (``physics.md``) and the Pareto figures (``pareto-<case>.png``: error against CPU cost)
are written from whatever case files the folder holds (``physics_report``).

Command: ``tensegrity-sim physics-study [--out DIR] [--only CASE ...]``; every case runs in
this process, one setting after another (their CPU times are comparable).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from controllers.errors import ConfigError
from tensegrity_sim.analyses import physics_cases as pc
from tensegrity_sim.analyses import physics_runs as pr
from tensegrity_sim.analyses.physics_grid import (
    CHECK,
    FINALISTS,
    GRID,
    REFERENCE,
    SOLVER_GRID,
    PhysicsPoint,
)
from tensegrity_sim.io.store import atomic_write_text

__all__ = ["CASES", "path_configurations", "run_cases"]

CONFIGURATIONS_PER_RUN = 12  # stability: configurations taken from each Fig. 3 run


def path_configurations(n: int = CONFIGURATIONS_PER_RUN) -> np.ndarray:
    """Configurations of the paper's path [m], shape (<= 2 n, 4): the measured lengths at n
    evenly spaced ticks of each Fig. 3 run (k = 0 and k = 1e6) under the plant before the
    study, those the plant can be assembled in (k = 0 presses bars onto their limits)."""
    from controllers.model.kinematics import admissibility
    from tensegrity_sim.runs.loop import simulate

    case = pr.RUN_CASES["fig3"]
    legacy = PhysicsPoint("implicitfast", 5e-4)
    out = []
    for variant in case.variants:
        sc = pr.scenario_of(case, variant, legacy, None)
        q = simulate(sc, progress=False).group("q")
        q = q[np.linspace(0, len(q) - 1, n).round().astype(int)]
        out += [x for x in q if not admissibility(x, sc.params)]
    return np.array(out)


def _solver(points: Sequence[PhysicsPoint]) -> list[dict[str, Any]]:
    modes = {r["label"]: r for r in pc.modes_case(points, samples=0)}
    statics = {r["label"]: r for r in pc.statics_case(points, samples=10, gravity_samples=5)}
    cost = {r["label"]: r for r in pc.cost_case(points)}
    return [modes[p.label] | statics[p.label] | cost[p.label] for p in points]


def _runs(name: str) -> Callable[[], list[dict[str, Any]]]:
    return lambda: pr.run_case(name, [CHECK, *GRID])


def _finalists() -> list[dict[str, Any]]:
    rows = []
    for name in pr.RUN_CASES:
        rows += [r | {"case": name} for r in pr.run_case(name, [CHECK, *FINALISTS], full=True)]
    return rows


CASES: dict[str, Callable[[], list[dict[str, Any]]]] = {
    "modes": lambda: pc.modes_case([REFERENCE, CHECK, *GRID, *FINALISTS]),
    "stability": lambda: pc.stability_case(GRID, path_configurations()),
    "cost": lambda: pc.cost_case([*GRID, *FINALISTS]),
    "solver": lambda: _solver(SOLVER_GRID),
    "statics": lambda: pc.statics_case([*GRID, *FINALISTS]),
    "statics_sources": pc.statics_sources_case,
    **{name: _runs(name) for name in pr.RUN_CASES},
    "finalists": _finalists,
}
"""The study's cases by name, in the order they run."""


def run_cases(out: str | Path, only: Sequence[str] | None = None,
              on_case: Callable[[str, float], None] | None = None) -> list[str]:  # fmt: skip
    """Run the cases (all, or ``only``) into ``out/<case>.json``, then write the report.

    Args:
        out: The study folder (created).
        only: Case names; None: every case.
        on_case: Called with (case, wall time [s]) after each case.

    Returns:
        The cases run.

    Raises:
        ConfigError: for a name that is no case, listing the cases.
    """
    names = list(CASES) if only is None else list(only)
    unknown = [n for n in names if n not in CASES]
    if unknown:
        raise ConfigError(f"--only {unknown[0]}: no such case; cases: {', '.join(CASES)}")
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    for name in names:
        t0 = time.perf_counter()
        rows = CASES[name]()
        atomic_write_text(folder / f"{name}.json", json.dumps(rows, indent=1) + "\n")
        if on_case is not None:
            on_case(name, time.perf_counter() - t0)
    from tensegrity_sim.analyses.physics_report import write_report

    write_report(folder)
    return names
