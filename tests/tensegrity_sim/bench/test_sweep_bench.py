"""``bench --throughput``: the issue's sweep command against today's physics alone."""

from __future__ import annotations

from pathlib import Path

from tensegrity_sim.bench.sweep import bench_throughput, legacy_physics, sweep_command
from tensegrity_sim.cli import main
from tensegrity_sim.config.scenario import load_scenario

PAPER = Path(__file__).resolve().parents[3] / "scenarios" / "paper_fig3.toml"


def test_the_sweep_command_is_the_issues(tmp_path):
    """M values of controller.k from 0 to k_max, the runs D s long, the user's options kept."""
    cmd = sweep_command(str(PAPER), ["--set", "seed=3"], 5, 2, 10.0, 1e6, tmp_path)
    grid = cmd[cmd.index("--grid") + 1]
    assert grid == "controller.k=0.0,250000.0,500000.0,750000.0,1000000.0"
    assert cmd[cmd.index("sweep") :][:2] == ["sweep", str(PAPER)]
    assert cmd[cmd.index("--grid") + 2 : cmd.index("--grid") + 4] == ["--set", "seed=3"]
    assert "sim.duration=10.0" in cmd and cmd[cmd.index("--jobs") + 1] == "2"


def test_the_physics_alone_steps_the_legacy_plant():
    """The baseline takes its own time and CPU for runs x steps of the old plant."""
    wall, cpu = legacy_physics(load_scenario(PAPER), runs=2, steps=100)
    assert wall > 0.0 and cpu > 0.0


def test_a_round_times_both(tmp_path):
    """One short round: the sweep command ran (its wall covers its CPU's share), the physics
    alone too; the ratios are theirs."""
    s = load_scenario(PAPER)
    t = bench_throughput(s, str(PAPER), [], str(tmp_path), points=2, jobs=1, duration=0.1,
                         repeat=1)  # fmt: skip
    (r,) = t.rounds
    assert t.legacy_steps == 200
    assert r.sweep_wall > 0.0 and r.sweep_cpu > 0.0 and r.physics_wall > 0.0
    assert t.ratio == r.sweep_wall / r.physics_wall
    assert t.ratio_cpu == r.sweep_cpu / r.physics_cpu
    assert not (tmp_path / "sweep").exists()  # each round's folders removed


def test_bad_duration_is_refused(capsys):
    """--duration out of range: one line naming it, exit 2."""
    assert main(["bench", str(PAPER), "--throughput", "--duration", "0"]) == 2
    assert "--duration" in capsys.readouterr().err
