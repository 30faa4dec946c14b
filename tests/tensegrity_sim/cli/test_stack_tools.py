"""The tools of a run on a stack of crosses: run (indexed columns), sweep over a stage's key,
render of all stages, workspace, compliance and both environments (sizes follow N); short runs."""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest

import tensegrity_sim.envs as envs
from tensegrity_sim import cli
from tensegrity_sim.config.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[3]
SHORT = ["--set", "sim.duration=0.4", "--set", "path.speed=0.02"]


@pytest.fixture(scope="module")
def scenario(tmp_path_factory) -> Path:
    """The paper's task run by the tapering three-stage stack (6 actuators, 3 cable crosses)."""
    f = tmp_path_factory.mktemp("s") / "tapered3.toml"
    setup, robot = ROOT / "scenarios" / "fig3_setup.toml", ROOT / "scenarios" / "robots"
    f.write_text(f'extends = "{setup}"\n[robot]\nfile = "{robot / "tapered3.toml"}"\n')
    return f


@pytest.fixture(scope="module")
def run_dir(scenario, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("r") / "run"
    assert cli.main(["run", str(scenario), "--out", str(out), "--quiet", *SHORT]) == 0
    return out


def test_run_writes_the_stacks_indexed_columns(run_dir):
    """A stack's run folder has a column per actuator and spring of every stage."""
    header = next(csv.reader((run_dir / "timeseries.csv").open()))
    for name in ("stage1_cable_1", "stage3_cable_2"):
        assert any(name in h for h in header), (name, header)
    s = json.loads((run_dir / "summary.json").read_text())
    assert np.isfinite(s["mean_radius_error_mm"])
    from tensegrity_sim.runs.tables import flat_metrics, summary_markdown

    row = flat_metrics(s)  # the pulls' rows per cable of the stack, by its names
    assert all(f"time_below_min_pull_stage{k}_cable_{i}_s" in row for k in (1, 2, 3)
               for i in (1, 2))  # fmt: skip
    md = summary_markdown({"scenario": "s", "variants": ["t3"], "runs": {"t3": s}})
    assert "min pull stage3_cable_2 after 1 s [N]" in md and "min pull c1" not in md


def test_render_replays_every_stage(run_dir, tmp_path):
    """render of the stack's run folder writes a video (a small GIF)."""
    out = tmp_path / "v.gif"
    argv = ["render", str(run_dir), "--out", str(out), "--gif", "--size", "160x120", "--fps", "5",
            "--jobs", "1", "--quiet"]  # fmt: skip
    assert cli.main(argv) == 0 and out.stat().st_size > 0


def test_sweep_varies_one_stage(scenario, tmp_path):
    """sweep --grid robot.stage.2.K: one row per value, each run finished."""
    out = tmp_path / "sw"
    argv = ["sweep", str(scenario), "--grid", "robot.stage.2.K=200,300", "--jobs", "1",
            "--out", str(out), "--quiet", *SHORT]  # fmt: skip
    assert cli.main(argv) == 0
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert [float(r["robot.stage.2.K"]) for r in rows] == [200.0, 300.0]


def test_workspace_and_compliance_maps(scenario, tmp_path):
    """workspace and compliance on a coarse grid about the RCM: maps written, A reachable."""
    w = tmp_path / "ws"
    assert cli.main(["workspace", str(scenario), "--n-R0", "2", "--n-phi", "2", "--R0-range",
                     "220", "235", "--phi-range", "-5", "0", "--no-compare", "--no-tension",
                     "--out", str(w)]) == 0  # fmt: skip
    m = json.loads((w / "workspace.json").read_text())["maps"][0]
    assert np.array(m["reachable"]).any()
    c = tmp_path / "c"
    assert cli.main(["compliance", str(scenario), "--n-R0", "2", "--n-phi", "2", "--out", str(c),
                     "--quiet"]) == 0  # fmt: skip
    assert (c / "compliance.json").exists()


def test_workspace_samples_a_stacks_tension_region(tmp_path, capsys):
    """workspace on a stack maps the sampled tension-feasible region: the best least pull
    found and the sampled share per pose, on the map and along the path (a 20 mm path)."""
    f = tmp_path / "short.toml"
    robot = ROOT / "scenarios" / "robots" / "tapered3.toml"
    f.write_text(f'extends = "{ROOT / "scenarios" / "fig3_setup.toml"}"\n[robot]\nfile = '
                 f'"{robot}"\n[tension]\nmin_pull = 3.0\n[[path.waypoint]]\nname = "A"\n'
                 'R0 = 0.235\nphi = 0.0\n[[path.waypoint]]\nname = "B"\nR0 = 0.215\n'
                 'phi = 0.0\n')  # fmt: skip
    w = tmp_path / "ws"
    assert cli.main(["workspace", str(f), "--n-R0", "2", "--n-phi", "2", "--R0-range", "220",
                     "235", "--phi-range", "-5", "0", "--tension-grid", "2", "2", "--no-compare",
                     "--out", str(w)]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "sampled: 256 seeded draws a pose" in out and "share of the sampled" in out
    t = json.loads((w / "workspace.json").read_text())["tension"]
    best = np.array(t["map"]["best_min_pull_N"], dtype=float)
    assert best.shape == (2, 2) and (best > 3.0).all()
    share = np.array(t["map"]["share_feasible"], dtype=float)
    assert ((share > 0) & (share <= 1)).all() and t["map"]["sampled"]["draws_per_pose"] == 256
    assert len(t["path"]["best_min_pull_N"]) == len(t["path"]["share_feasible"]) == 2
    assert (w / "tension.png").stat().st_size > 0


def test_environments_follow_n(scenario):
    """Both environments of a three-stage stack: 6 actions, the 6 lengths observed first, the
    scenario's controller as a policy finishes the episode, and a frame of the live viewer's
    scene (``render_mode="rgb_array"``)."""
    sc = load_scenario(scenario, {"sim.duration": 0.2})
    env = envs.make_dm_env(sc)
    assert env.action_spec().shape == (6,) and env.observation_spec()["q"].shape == (6,)
    policy = envs.ControllerPolicy(sc, env.physics.core.plan)
    ts = env.reset()
    while not ts.last():
        ts = env.step(policy(ts.observation, {"t": env.physics.core.loop.plant.time}))
    assert env.physics.core.episode_log().status == "ok"
    import gymnasium as gym

    g = gym.make(envs.ENV_ID, scenario=sc, render_mode="rgb_array", render_size=(160, 120))
    obs, _ = g.reset(seed=0)
    assert g.action_space.shape == (6,) and obs.shape == g.observation_space.shape
    g.step(np.zeros(6))
    frame = g.render()  # the live viewer's scene (LiveScene: every stage, its cables' pulls)
    assert frame.shape == (120, 160, 3) and frame.std() > 0
    g.close()
