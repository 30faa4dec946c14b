"""Offscreen videos of runs and comparisons (tensegrity_sim.render), rendered headless.

The GL backend is chosen when mujoco is first imported: CI sets MUJOCO_GL=egl; the default
below only helps when this file is run on its own.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import imageio.v3 as iio
import mujoco
import numpy as np
import pytest

from controllers.errors import TensegrityError
from tensegrity_sim import render
from tensegrity_sim.cli.render import add_parser as add_render_parser
from tensegrity_sim.config.scenario import load_scenario
from tensegrity_sim.render import gl, overlays, panels
from tensegrity_sim.render import job as render_job
from tensegrity_sim.runs.loop import COLUMNS, simulate
from tensegrity_sim.runs.results import write_run

SCENARIO = Path(__file__).resolve().parents[3] / "scenarios" / "paper_fig3.toml"
# A run where the mechanism visibly moves: 2 s along the path at 20 mm/s.
MOVING = {"sim.duration": 2.0, "path.speed": 0.02}
SIZE = (320, 240)
FPS = 10.0


def _run(folder: Path, overrides: dict) -> Path:
    scenario = load_scenario(SCENARIO, overrides)
    write_run(folder, scenario, simulate(scenario, progress=False))
    return folder


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished 2 s run folder in which the platform moves."""
    return _run(tmp_path_factory.mktemp("render") / "run", MOVING)


@pytest.fixture(scope="module")
def video(run_dir: Path) -> np.ndarray:
    """The run rendered at 320x240, 10 fps, real time: frames (n, h, w, 3)."""
    out = render.render_run(run_dir, run_dir / "v.mp4", fps=FPS, size=SIZE, progress=False)
    return iio.imread(out)


@pytest.fixture(scope="module")
def compare_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A compare folder: k0 (1 s) and k1e6 (0.6 s), listed as [k1e6, k0] in summary.json."""
    d = tmp_path_factory.mktemp("compare")
    _run(d / "k0", {"sim.duration": 1.0, "path.speed": 0.02, "controller.k": 0.0})
    _run(d / "k1e6", {"sim.duration": 0.6, "path.speed": 0.02})
    (d / "summary.json").write_text(json.dumps({"variants": ["k1e6", "k0"]}), encoding="utf-8")
    return d


def _expected_frames(run: Path, fps: float, speed: float = 1.0) -> int:
    t_end = float(np.load(run / "states.npy", allow_pickle=False)[-1, 0])
    return math.floor(t_end * fps / speed + 1e-9) + 1


def test_mp4_is_h264_with_expected_frames_and_size(run_dir: Path, video: np.ndarray) -> None:
    """The MP4 is H.264/yuv420p at the asked fps with one frame per 1/fps of simulated time."""
    meta = iio.immeta(run_dir / "v.mp4", plugin="FFMPEG")
    assert meta["codec"] == "h264"
    assert str(meta["pix_fmt"]).startswith("yuv420p")
    assert meta["fps"] == pytest.approx(FPS)
    assert video.shape == (_expected_frames(run_dir, FPS), SIZE[1], SIZE[0], 3)


def test_frames_are_not_blank(video: np.ndarray) -> None:
    """Every frame has contrast and many colours (not a blank or single-colour image)."""
    for frame in video:
        assert frame.std() > 20.0
        assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 200


def test_frames_change_over_time(video: np.ndarray) -> None:
    """The mechanism moves between the first and last frame, and the caption's time changes."""
    first, last = video[0].astype(float), video[-1].astype(float)
    h, w = SIZE[1], SIZE[0]
    scene = (slice(h // 3, h), slice(w // 4, 3 * w // 4))  # below the caption
    assert np.abs(first[scene] - last[scene]).mean() > 1.0
    caption = (slice(0, h // 6), slice(0, w // 2))
    assert np.abs(video[1].astype(float)[caption] - first[caption]).max() > 50


def _replay_poses(folder: Path) -> tuple[np.ndarray, np.ndarray]:
    """Poses [x, y, phi] of every states.npy row put into the replay model, and the logged ones."""
    scenario = load_scenario(folder / "scenario.toml")
    m = render.replay_model(scenario)
    d = mujoco.MjData(m)
    om, plat = m.site("om").id, m.body("platform").id
    poses = []
    for row in np.load(folder / "states.npy", allow_pickle=False):
        render.set_replay_state(m, d, row)
        R = d.xmat[plat]  # as Plant.pose(): O_m's x, z and the platform's angle
        poses.append([d.site_xpos[om, 0], d.site_xpos[om, 2], math.atan2(R[6], R[0])])
    col = [COLUMNS.index(c) for c in ("x", "y", "phi")]
    logged = np.loadtxt(folder / "timeseries.csv", delimiter=",", skiprows=1)[:, col]
    return np.array(poses), logged


def test_replay_reproduces_logged_pose_same_tick(run_dir: Path) -> None:
    """Replaying states.npy row i gives the pose logged at row i, x, y, phi to 1e-9."""
    replay, logged = _replay_poses(run_dir)
    assert np.abs(replay - logged).max() < 1e-9


def test_gif_default_path_frames_and_size(run_dir: Path) -> None:
    """gif=True writes <run>/video.gif with the expected frame count and size."""
    out = render.render_run(run_dir, gif=True, fps=5, size=(160, 120), progress=False)
    assert out == run_dir / "video.gif"
    frames = iio.imread(out, index=None)
    assert frames.shape[:3] == (_expected_frames(run_dir, 5), 120, 160)
    assert frames[0][..., :3].std() > 20.0


def test_compare_order_from_summary_then_sorted(compare_dir: Path, tmp_path: Path) -> None:
    """Variants follow summary.json's list; without it, the sorted folders with a summary."""
    assert [n for n, _ in render.compare_runs(compare_dir)] == ["k1e6", "k0"]
    (tmp_path / "b").mkdir()
    (tmp_path / "a").mkdir()
    (tmp_path / "c").mkdir()  # no summary.json: not a run
    for n in ("b", "a"):
        (tmp_path / n / "summary.json").write_text("{}", encoding="utf-8")
    assert [n for n, _ in render.compare_runs(tmp_path)] == ["a", "b"]


def test_compare_renders_runs_side_by_side(compare_dir: Path) -> None:
    """A comparison is one panel per variant side by side, as long as the longest run."""
    out = render.render_compare(compare_dir, fps=FPS, size=SIZE, progress=False)
    assert out == compare_dir / "compare.mp4"
    frames = iio.imread(out)
    assert frames.shape == (_expected_frames(compare_dir / "k0", FPS), SIZE[1], 2 * SIZE[0], 3)
    left, right = frames[-1, :, : SIZE[0]], frames[-1, :, SIZE[0] :]
    assert left.std() > 20.0 and right.std() > 20.0
    assert np.abs(left.astype(float) - right.astype(float)).mean() > 1.0  # different runs


def test_slack_cable_drawn_grey_and_thin(run_dir: Path) -> None:
    """A cable whose logged pull is below 1e-6 N gets the slack colour and a thinner line."""
    (p,) = panels.make_panels([(None, run_dir)], SIZE, "front", False)  # no GL: styles on the model
    p.run.series["tension_c1"][:] = 0.0
    overlays.style_cables(p, 0)
    c1, c2 = p.cables
    assert np.allclose(p.model.tendon_rgba[c1], overlays.SLACK_RGBA)
    assert p.model.tendon_width[c1] < p.cable_width[0]
    assert np.allclose(p.model.tendon_rgba[c2], p.cable_rgba[1])  # taut: model colour


def test_unknown_camera_lists_the_cameras(run_dir: Path) -> None:
    """An unknown camera name fails before rendering, listing the model's cameras."""
    with pytest.raises(render.RenderError, match=r"'top'.*front, close"):
        render.render_run(run_dir, run_dir / "x.mp4", camera="top", progress=False)


def test_bad_sizes_and_inputs_fail_clearly(run_dir: Path, tmp_path: Path) -> None:
    """Bad size strings, oversize or odd MP4 sizes and missing folders raise TensegrityError."""
    assert render.parse_size("640x360") == (640, 360)
    with pytest.raises(TensegrityError, match="WIDTHxHEIGHT"):
        render.parse_size("640x")
    with pytest.raises(TensegrityError, match="1920x1080"):
        render.render_run(run_dir, run_dir / "x.mp4", size=(2560, 1440), progress=False)
    with pytest.raises(TensegrityError, match="even"):
        render.render_run(run_dir, run_dir / "x.mp4", size=(321, 240), progress=False)
    with pytest.raises(TensegrityError, match="no such run folder"):
        render.render_run(tmp_path / "nothing", progress=False)
    with pytest.raises(TensegrityError, match=r"missing .*states\.npy"):
        render.render_run(tmp_path, progress=False)


def test_cli_render_run_and_compare(run_dir: Path, compare_dir: Path, tmp_path: Path) -> None:
    """`render RUN --out F` and `render --compare DIR` write their videos and return 0."""
    ap = argparse.ArgumentParser()
    add_render_parser(ap.add_subparsers(dest="command"))
    out = tmp_path / "cli.mp4"
    args = ap.parse_args(["render", str(run_dir), "--out", str(out), "--fps", "4",
                          "--size", "160x120", "--quiet"])  # fmt: skip
    assert args.func(args) == 0
    assert iio.imread(out).shape == (_expected_frames(run_dir, 4), 120, 160, 3)
    args = ap.parse_args(["render", "--compare", str(compare_dir), "--fps", "2", "--size",
                          "160x120", "--gif", "--quiet"])  # fmt: skip
    assert args.func(args) == 0
    assert (compare_dir / "compare.gif").is_file()
    args = ap.parse_args(["render", str(run_dir), "--size", "big"])
    with pytest.raises(TensegrityError, match="WIDTHxHEIGHT"):
        args.func(args)


def test_render_scenario_runs_then_renders(tmp_path: Path) -> None:
    """render_scenario simulates into a run folder next to the video, then renders it."""
    out = tmp_path / "clip.mp4"
    got = render.render_scenario(SCENARIO, out, fps=4, size=(160, 120), progress=False,
                                 overrides={"sim.duration": 0.5})  # fmt: skip
    assert got == out
    assert (tmp_path / "paper_fig3" / "summary.json").is_file()
    assert iio.imread(out).shape == (_expected_frames(tmp_path / "paper_fig3", 4), 120, 160, 3)


def test_no_gl_backend_says_what_to_install(run_dir: Path, monkeypatch) -> None:
    """When neither this process nor a subprocess can render, the error names the packages."""
    monkeypatch.setattr(gl, "_in_process", (False, "no display"))
    monkeypatch.setattr(gl, "_probe_backend", lambda backend: (False, "not installed"))
    with pytest.raises(render.RenderError) as e:
        render.render_run(run_dir, run_dir / "x.mp4", size=SIZE, progress=False)
    for word in ("libegl1", "libgl1-mesa-dri", "libosmesa6", "MUJOCO_GL=osmesa"):
        assert word in str(e.value)


def test_gl_fallback_renders_in_a_subprocess(run_dir: Path, tmp_path: Path, monkeypatch) -> None:
    """If this process cannot render (e.g. glfw without a display), a subprocess with EGL does."""
    monkeypatch.setattr(gl, "_in_process", (False, "GLFW: no DISPLAY"))
    monkeypatch.setattr(gl, "_backend", lambda: "glfw")
    out = render.render_run(run_dir, tmp_path / "sub.mp4", fps=2, size=(160, 120), progress=False)
    assert iio.imread(out).shape == (_expected_frames(run_dir, 2), 120, 160, 3)
    job = render_job.RenderJob(runs=((None, run_dir),), out=tmp_path / "bad.mp4", fps=2,
                               size=(160, 120), speed=1.0, camera="top")  # fmt: skip
    with pytest.raises(render.RenderError, match="front, close"):  # the worker's own error
        gl.run_in_subprocess(job, "egl")


def test_a_job_crosses_to_a_worker_as_plain_data(run_dir: Path, tmp_path: Path) -> None:
    """Every field of a job comes back equal from its JSON (the worker subprocess's input)."""
    job = render_job.RenderJob(
        runs=((None, run_dir), ("b", tmp_path)), out=tmp_path / "v.gif", fps=10.0,
        size=(160, 120), speed=None, camera="fit", progress=True, gif=True, shadows=True,
        workers=None, stride=(1, 3), frame_fd=7, error_file=tmp_path / "e.txt",
    )  # fmt: skip
    assert render_job.RenderJob.from_data(json.loads(json.dumps(job.to_data()))) == job
    with pytest.raises(AttributeError):  # frozen
        job.fps = 30.0  # type: ignore[misc]


def test_many_panels_are_laid_out_in_a_grid() -> None:
    """Up to 3 runs sit in one row; more fill a near-square grid with separators."""
    assert [render_job.grid_shape(n) for n in (1, 2, 3, 4, 5, 6, 7)] == [
        (1, 1), (1, 2), (1, 3), (2, 2), (2, 3), (2, 3), (3, 3),
    ]  # fmt: skip
    imgs = [np.full((20, 30, 3), 255, dtype=np.uint8) for _ in range(5)]
    frame = render_job.side_by_side(imgs)
    assert frame.shape == (40, 90, 3)
    assert (frame[25:35, 65:85] == 200).all()  # the empty sixth cell


def test_parallel_frames_equal_one_process(run_dir: Path, tmp_path: Path) -> None:
    """Two rendering processes give the same video, frame for frame, as one."""
    one = render.render_run(run_dir, tmp_path / "one.mp4", fps=FPS, size=SIZE, progress=False,
                            workers=1)  # fmt: skip
    two = render.render_run(run_dir, tmp_path / "two.mp4", fps=FPS, size=SIZE, progress=False,
                            workers=2)  # fmt: skip
    a, b = iio.imread(one), iio.imread(two)
    assert a.shape == b.shape == (_expected_frames(run_dir, FPS), SIZE[1], SIZE[0], 3)
    assert np.array_equal(a, b)
    gif = render.render_run(run_dir, tmp_path / "two.gif", fps=5, size=(160, 120),
                            progress=False, workers=2)  # fmt: skip
    assert iio.imread(gif, index=None).shape[:3] == (_expected_frames(run_dir, 5), 120, 160)


def test_a_failing_worker_fails_the_video(run_dir: Path, tmp_path: Path) -> None:
    """A rendering process that dies reports its error; no partial video is left."""
    from tensegrity_sim.render import parallel

    out = tmp_path / "bad.mp4"
    job = render_job.RenderJob(runs=((None, run_dir),), out=out, fps=FPS, size=SIZE, speed=1.0,
                               workers=2)  # fmt: skip
    ps = render_job.check_job(job)
    plan = render_job.frame_plan(job, ps)
    env = dict(os.environ, MUJOCO_GL="no-such-backend")  # mujoco refuses to import
    with pytest.raises(render.RenderError, match="MUJOCO_GL"):
        parallel.render_parallel(job, ps, plan, 2, env)
    assert list(tmp_path.iterdir()) == []


def test_default_speed_and_worker_count() -> None:
    """Default speed: the run in about 20 s, whole, >= 1; workers: cores, >= 60 frames each."""
    from tensegrity_sim.render import parallel

    assert render.auto_speed(120.29) == 6.0  # the paper run: a 20 s video
    assert render.auto_speed(2.0) == 1.0  # never slow motion
    assert render.auto_speed(35.0) == 2.0
    cores = parallel.available_cores()
    assert parallel.worker_count(50, None) == 1
    assert parallel.worker_count(602, None) == min(cores, 10)
    assert parallel.worker_count(602, 3) == 3
    assert parallel.worker_count(2, 8) == 2  # never more processes than frames
