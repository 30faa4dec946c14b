"""``bench --tick``'s replay: bare physics under the ticks' logged commands is the run's physics."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tensegrity_sim.bench.tick import _replay
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.plant.runlog import group
from tensegrity_sim.plant.tick import ClosedLoop
from tensegrity_sim.runs.loop import build_controller, initial_configuration

SCENARIOS = Path(__file__).resolve().parents[3] / "scenarios"


@pytest.mark.parametrize("drive", ["hold", "ramp"])
def test_the_replay_reproduces_the_closed_loops_state(drive):
    """Replaying the logged set-points (and ramp rates) from the same start gives the loop's
    state bit for bit: the replay's extra physics cost is the run's motion, nothing else."""
    s = load_scenario(SCENARIOS / "paper_fig3.toml", {"drive.model": drive, "sim.duration": 0.4})
    loop, law = ClosedLoop(s, log=True), build_controller(s)
    q0 = initial_configuration(s)
    loop.reset(q0)
    for _ in range(loop.ticks):
        o = loop.observe()
        law.set_time(o.reading.t)
        loop.step(law.velocity_list(o.reading.q, o.feedback, o.ref.x, o.ref.xdot))
    after = loop.plant.get_state()
    D = loop.log.data()
    commands = list(zip(group(D, "cmd").tolist(), group(D, "qdot").tolist(), strict=True))
    loop.reset(q0)
    assert _replay(loop.plant, commands, loop.substeps) > 0.0
    assert np.array_equal(loop.plant.get_state(), after)
