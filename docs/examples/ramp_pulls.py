"""The cable pulls the plant reports, against a converged reference, under ramp and hold drives.

docs/integration.md, "Pulls under ramp drives": the paper's path with ``tension_qp`` at
T_min = 4 N on ramp drives (25 s), and Eq. 14 at k = 0 on hold drives (the whole path), under
the legacy, standard and precise physics and RK4 at 0.125 ms (the reference). Each run is
done twice, with either report of the plant (``Plant.report_applied``): the servo force of
the state at the tick's start (``actuator_force``) and the force the tick's first step
applied (``tensegrity_sim.plant.readings.AppliedForces``, exact only under ``discrete``).
It prints the least pull after 1 s and the largest tick-wise gap to the reference [N], as
the run logs them (``tension_c1/c2``).

Run from the repository root: ``python docs/examples/ramp_pulls.py`` (about three minutes).
"""

from __future__ import annotations

import numpy as np

from tensegrity_sim.config import physics
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.plant.readings import AppliedForces
from tensegrity_sim.plant.runlog import COLUMNS
from tensegrity_sim.runs.loop import simulate

PAPER = "scenarios/paper_fig3.toml"
RAMP = {"controller.law": "tension_qp", "tension.min_pull": 4.0, "drive.model": "ramp",
        "sim.duration": 25.0}  # fmt: skip
HOLD = {"controller.k": 0.0}
RK4 = {"physics.integrator": "rk4", "sim.timestep": 0.000125, "physics.closure_timeconst": 0.0005}


def pulls(overrides: dict, applied: bool) -> tuple[np.ndarray, np.ndarray]:
    """Tick times [s] and the logged cable pulls [N], shape (ticks, 2), with either report."""
    chosen = AppliedForces.wanted
    AppliedForces.wanted = staticmethod(lambda m, drive: applied)  # Plant.report_applied
    try:
        data = simulate(load_scenario(PAPER, overrides), progress=False).data
    finally:
        AppliedForces.wanted = chosen
    cables = [COLUMNS.index("tension_c1"), COLUMNS.index("tension_c2")]
    return data[:, COLUMNS.index("t")], data[:, cables]


def main() -> None:
    print("drives  physics   report         least pull after 1 s [N]  max |T - T_ref| [N]")
    for drives, over in (("ramp", RAMP), ("hold", HOLD)):
        t, ref = pulls({**RK4, **over}, applied=False)
        late = t >= 1.0
        print(f"{drives:6}  rk4       reference      {ref[late].min():.5f}")
        for name, ph in (("legacy", physics.named("legacy")), ("standard", {}),
                         ("precise", physics.named("precise"))):  # fmt: skip
            # AppliedForces is the discrete step's: legacy (implicitfast) has the state's only
            for applied in (False,) if name == "legacy" else (False, True):
                _, p = pulls({**ph, **over}, applied)
                report = "applied" if applied else "start of step"
                gap = np.abs(p[late] - ref[late]).max()
                print(f"{drives:6}  {name:8}  {report:13}  {p[late].min():.5f}  {gap:.5f}")


if __name__ == "__main__":
    main()
