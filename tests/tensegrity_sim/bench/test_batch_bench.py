"""``bench --batch``: mujoco.batch steps the plant as a loop over MjData does, bit for bit."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from tensegrity_sim.cli import main
from tensegrity_sim.config.scenario import load_scenario

PAPER = Path(__file__).resolve().parents[3] / "scenarios" / "paper_fig3.toml"
pytestmark = pytest.mark.skipif(importlib.util.find_spec("mujoco.batch") is None,
                                reason="mujoco.batch needs MuJoCo >= 3.17")  # fmt: skip


def test_the_batch_gives_the_loops_states_in_every_round():
    """Three simulations, two rounds: the batch's states equal the loop's, with and without
    the law, and every timing and the pool comparison are positive."""
    from tensegrity_sim.bench.batch import bench_batch

    b = bench_batch(load_scenario(PAPER), 3, ticks=20, threads=2, repeat=2)
    assert b.identical
    assert min(b.loop, b.batch, b.batch_law, b.loop_law) > 0.0 and b.pool_gain > 0.0
    assert b.steps_per_s(b.loop) == pytest.approx(3 * 20 * b.substeps / b.loop)


def test_the_command_prints_the_pool_comparison(capsys):
    """``bench --batch 2 --repeat 1`` prints the four rates and the comparison with a pool."""
    assert main(["bench", str(PAPER), "--batch", "2", "--repeat", "1"]) == 0
    out = capsys.readouterr().out
    assert "states bit-identical: yes" in out and "processes each looping" in out
