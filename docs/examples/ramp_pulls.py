"""The least cable pull after 1 s as the plant reports it, and with a trial correction.

docs/integration.md, "Pulls under ramp drives": the paper's path with ``tension_qp`` at
T_min = 4 N on ramp drives (25 s), and Eq. 14 at k = 0 on hold drives (the whole path), each
under the legacy and standard physics and a converged RK4. The correction tried is the servo
force one step on along the actuator's motion, F + biasprm[1] h v (= F - kp h v).

Run from the repository root: ``python docs/examples/ramp_pulls.py`` (about a minute).
"""

from __future__ import annotations

import numpy as np

from tensegrity_sim.config import physics
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.plant.tick import ClosedLoop
from tensegrity_sim.preparation.registry import prepare
from tensegrity_sim.runs.loop import build_controller, initial_configuration

PAPER = "scenarios/paper_fig3.toml"
RAMP = {"controller.law": "tension_qp", "tension.min_pull": 4.0, "drive.model": "ramp",
        "sim.duration": 25.0}  # fmt: skip
HOLD = {"controller.k": 0.0}


def least_pulls(overrides: dict) -> tuple[float, float]:
    """The least cable pull after 1 s [N]: as reported, and with the trial correction."""
    s = load_scenario(PAPER, overrides)
    loop, plan = ClosedLoop(s), prepare(s)
    loop.reset(initial_configuration(s, plan))
    law = build_controller(s, plan)
    m, d = loop.plant.model, loop.plant.data
    cables = list(loop.plant.ids.actuator[2:4])
    reported = corrected = np.inf
    for _ in range(loop.ticks):
        obs = loop.observe()
        law.set_time(obs.reading.t)
        loop.step(law.velocity_list(obs.reading.q, obs.feedback, obs.ref.x, obs.ref.xdot))
        if obs.reading.t >= 1.0:
            f = d.actuator_force[cables]
            fc = f + m.actuator_biasprm[cables, 1] * m.opt.timestep * d.actuator_velocity[cables]
            reported, corrected = min(reported, -f.max()), min(corrected, -fc.max())
    return float(reported), float(corrected)


def main() -> None:
    rk4 = {"physics.integrator": "rk4", "sim.timestep": 0.000125,
           "physics.closure_timeconst": 0.0005}  # fmt: skip
    print("drives  physics   least pull after 1 s [N]: reported, corrected")
    for drives, over in (("ramp", RAMP), ("hold", HOLD)):
        for name, ph in (("legacy", physics.named("legacy")),
                         ("standard", physics.named("standard")), ("rk4", rk4)):  # fmt: skip
            reported, corrected = least_pulls({**ph, **over})
            print(f"{drives:6}  {name:8}  {reported:.5f}  {corrected:.5f}")


if __name__ == "__main__":
    main()
