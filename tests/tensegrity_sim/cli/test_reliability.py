"""Malformed inputs, options and outputs: one line, the package error, before any simulation.

Each case of ``CASES`` is a row of docs/reliability.md: a command line a user may type, the
exit code it must give and words its one-line message must hold (file, key or option, the
value, what is allowed). Nothing may simulate: ``loop.simulate`` and ``batch.run_points`` are
replaced by functions that fail the test if reached.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tensegrity_sim import cli
from tensegrity_sim.cli import validate as validate_cli

ROOT = Path(__file__).resolve().parents[3]
PAPER = str(ROOT / "scenarios" / "paper_fig3.toml")
TISSUE = str(ROOT / "scenarios" / "gravity_tissue.toml")
TINY = ["--set", "sim.duration=0.01", "--quiet"]
ESCAPE = "/".join(["..", "..", "escape"])  # a name that would write two folders up


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> Path:
    """A real run folder of a tiny run (the template of the damaged ones)."""
    out = tmp_path_factory.mktemp("run") / "run"
    assert cli.main(["run", PAPER, "--out", str(out), *TINY]) == 0
    return out


@pytest.fixture
def files(tmp_path, run_folder) -> dict[str, str]:
    """Malformed input files and folders, by name."""
    f = {}

    def put(name: str, data: bytes) -> None:
        (tmp_path / name).write_bytes(data)
        f[name.removesuffix(".toml")] = str(tmp_path / name)

    put("binary.toml", b"\xff\xfe\x00\x01\x80garbage")
    put("latin1.toml", 'name = "caf\xe9"\n'.encode("latin-1"))
    put("nul.toml", b'name = "a"\x00\n')
    put("deep.toml", b"a = " + b"[" * 5000)
    put("empty.toml", b"")
    put("params5.toml", b"params = 5\n")
    put("afile", b"x")
    (tmp_path / "folder.toml").mkdir()
    f["folder"] = str(tmp_path / "folder.toml")
    (tmp_path / "video.mp4").mkdir()
    f["mp4_folder"] = str(tmp_path / "video.mp4")
    f["under_file"] = str(tmp_path / "afile" / "sub")
    for name, damage in {
        "header_only": lambda d: (d / "timeseries.csv").write_text(
            (d / "timeseries.csv").read_text().splitlines()[0] + "\n"
        ),
        "bad_csv": lambda d: (d / "timeseries.csv").write_text("t,x\n1,a\n"),
        "garbage_npy": lambda d: (d / "states.npy").write_bytes(b"\x00garbage" * 40),
        "truncated_npy": lambda d: (d / "states.npy").write_bytes(
            (d / "states.npy").read_bytes()[:100]
        ),
        "no_states": lambda d: (d / "states.npy").unlink(),
    }.items():
        d = tmp_path / name
        shutil.copytree(run_folder, d)
        damage(d)
        f[name] = str(d)
    return f


# (id, argv with {placeholders} from `files`, words the message must contain)
# fmt: off
CASES = [
    # --- input files
    ("scenario-binary", ["run", "{binary}"], ["binary.toml", "not UTF-8", "0xff"]),
    ("scenario-latin1", ["run", "{latin1}"], ["latin1.toml", "not UTF-8"]),
    ("scenario-nul-byte", ["run", "{nul}"], ["nul.toml", "not valid TOML"]),
    ("scenario-nested", ["run", "{deep}"], ["deep.toml", "not valid TOML"]),
    ("scenario-missing", ["run", "nope.toml"], ["nope.toml", "no such scenario file"]),
    ("scenario-folder", ["run", "{folder}"], ["folder.toml", "no such scenario file"]),
    ("params-folder", ["validate", "--params", "{folder}"], ["folder.toml", "is a folder"]),
    ("params-binary", ["validate", "--params", "{binary}"], ["binary.toml", "not UTF-8"]),
    ("params-missing", ["model", "--params", "nope.toml"], ["nope.toml", "no such parameter"]),
    ("params-scalar", ["validate", "--params", "{params5}"],
     ["params5.toml", "params = 5", "a [params] table"]),
    ("params-nan", ["run", PAPER, "--set", "robot.rho_b_min=nan"], ["robot.rho_b_min = nan"]),
    ("duration-inf", ["run", PAPER, "--set", "sim.duration=inf"], ["sim.duration = inf"]),
    ("duration-nan", ["run", PAPER, "--set", "sim.duration=nan"], ["sim.duration = nan"]),
    ("integrator-unknown", ["run", PAPER, "--set", "physics.integrator='rk5'"],
     ["paper_fig3.toml", "physics.integrator = 'rk5'", "'discrete'"]),
    ("solver-unknown", ["compare", PAPER, "--set", "physics.solver='lu'"],
     ["physics.solver = 'lu'", "'newton'"]),
    ("iterations-0", ["run", PAPER, "--set", "physics.iterations=0"],
     ["physics.iterations = 0", "[1, 10000]"]),
    ("step-beyond-stable", ["run", PAPER, "--set", "physics.integrator='rk4'", "--set",
     "sim.timestep=0.002"], ["sim.timestep = 0.002", "<= 0.0008 s", "'rk4'"]),
    ("physics-unknown", ["sweep", PAPER, "--grid", "controller.k=0", "--physics", "fastest"],
     ["--physics = 'fastest'", "'standard'"]),
    ("validate-physics-unknown", ["validate", "--dynamics", "--physics", "fastest"],
     ["--physics = 'fastest'", "'legacy'"]),
    ("physics-study-unknown-case", ["physics-study", "--only", "nope"],
     ["--only nope", "no such case", "modes"]),
    # --- run folders (render reads them)
    ("run-header-only-csv", ["render", "{header_only}"], ["timeseries.csv", "no rows"]),
    ("run-bad-csv", ["render", "{bad_csv}"], ["timeseries.csv", "line 2", "numbers"]),
    ("run-garbage-npy", ["render", "{garbage_npy}"], ["states.npy", "not a .npy file"]),
    ("run-truncated-npy", ["render", "{truncated_npy}"], ["states.npy", "not a readable"]),
    ("run-no-states", ["render", "{no_states}"], ["missing states.npy"]),
    # --- names that would write outside the output folder
    ("name-dotdot", ["run", PAPER, "--set", f"name='{ESCAPE}'"], ["name", ESCAPE]),
    ("name-slash", ["run", PAPER, "--set", "name='a/b'"], ["name = 'a/b'", "folder name"]),
    ("variant-dotdot", ["compare", PAPER, "--set", "compare.variant=[{name='..'}]"],
     ["compare.variant[0].name", "'..'"]),
    # --- tension and drives
    ("min-pull-negative", ["run", PAPER, "--set", "tension.min_pull=-1"],
     ["tension.min_pull = -1", "a finite value >= 0 N"]),
    ("min-pull-nan", ["run", PAPER, "--set", "tension.min_pull=nan"], ["tension.min_pull = nan"]),
    ("min-pull-infeasible", ["run", PAPER, "--set", "tension.min_pull=4.6"],
     ["tension.min_pull = 4.6", "path segment 'A' -> 'B'", "R0 = 235.00 mm", "best 4.59 N"]),
    ("min-pull-inf", ["run", PAPER, "--set", "tension.min_pull=inf"],
     ["tension.min_pull = inf", "a finite value >= 0 N"]),
    ("min-pull-infeasible-loaded", ["run", TISSUE, "--set", "tension.min_pull=4"],
     ["tension.min_pull = 4", "(the loaded model)", "path segment 'A' -> 'B'", "best 3.66 N"]),
    ("max-pull-below-min", ["run", PAPER, "--set", "tension.min_pull=2", "--set",
     "tension.max_pull=1"], ["tension.max_pull = 1", "> tension.min_pull = 2 N"]),
    ("barrier-gain-0", ["run", PAPER, "--set", "controller.law=tension_qp", "--set",
     "controller.barrier_gain=0"], ["controller.barrier_gain = 0", "(0, 1]"]),
    ("barrier-gain-above-1", ["run", PAPER, "--set", "controller.law=tension_qp", "--set",
     "controller.barrier_gain=1.5"], ["controller.barrier_gain = 1.5", "(0, 1]"]),
    ("drive-unknown", ["run", PAPER, "--set", "drive.model=cubic"],
     ["drive.model = 'cubic'", "'hold', 'ramp'"]),
    ("drive-velocity-0", ["run", PAPER, "--set", "drive.velocity_limit=0"],
     ["drive.velocity_limit = 0", "> 0 m/s"]),
    ("drive-force-negative", ["run", PAPER, "--set", "drive.cable_force_limit=-5"],
     ["drive.cable_force_limit = -5", "> 0 N"]),
    ("drive-bar-force-0", ["run", PAPER, "--set", "drive.bar_force_limit=0"],
     ["drive.bar_force_limit = 0", "> 0 N"]),
    ("drive-velocity-negative", ["run", PAPER, "--set", "drive.velocity_limit=-0.01"],
     ["drive.velocity_limit = -0.01", "> 0 m/s"]),
    ("blend-negative", ["run", PAPER, "--set", "reference.blend=-0.1"],
     ["reference.blend = -0.1", "[0, 10] s"]),
    ("blend-beyond-segment", ["run", PAPER, "--set", "reference.blend=8"],
     ["reference.blend = 8.0", "0 <= blend <= 7 s", "shortest segment"]),
    ("blend-with-step", ["run", PAPER, "--set", "reference.kind='step'", "--set",
     "reference.R0_amplitude=0.005", "--set", "reference.blend=0.1"],
     ["reference.blend = 0.1", "kind = 'step'", "kind = 'path'"]),
    ("waypoints-coincide", ["run", PAPER, "--set", "path.waypoint=[{R0=0.235,phi=0},"
     "{R0=0.235,phi=0}]"], ["paper_fig3.toml", "coincide"]),
    # --- options out of range or malformed
    ("jobs-0", ["compare", PAPER, "--jobs", "0"], ["--jobs", "'0'", "[1, 256]"]),
    ("jobs-negative", ["sweep", PAPER, "--grid", "controller.k=0", "--jobs", "-3"],
     ["--jobs", "'-3'"]),
    ("jobs-text", ["compare", PAPER, "--jobs", "many"], ["--jobs", "'many'"]),
    ("samples-0", ["validate", "--samples", "0"], ["--samples", "'0'", "[1, 100000]"]),
    ("payload-nan", ["validate", "--gravity", "--payload", "nan"], ["--payload", "'nan'"]),
    ("compliance-range", ["compliance", PAPER, "--phi-range", "10", "-10"],
     ["--phi-range 10 -10", "MIN < MAX"]),
    ("compliance-out-is-a-file", ["compliance", PAPER, "--out", "{afile}"],
     ["--out", "existing file"]),
    ("dynamics-out-is-a-folder", ["validate", "--dynamics", "--out", "{folder}"],
     ["--out", "existing folder"]),
    ("seed-negative", ["validate", "--seed", "-1"], ["--seed", "'-1'"]),
    ("repeat-0", ["bench", PAPER, "--repeat", "0"], ["--repeat", "'0'"]),
    ("points-negative", ["bench", PAPER, "--throughput", "--points", "-1"], ["--points", "'-1'"]),
    ("metric-unknown", ["sweep", PAPER, "--grid", "controller.k=0", "--metric", "nope"],
     ["--metric nope", "mean_radius_error_mm"]),
    ("x-not-swept", ["sweep", PAPER, "--grid", "controller.k=0", "--x", "path.speed"],
     ["--x path.speed", "controller.k"]),
    ("grid-too-large", ["sweep", PAPER, "--grid", "controller.k=" + ",".join(["0"] * 101),
     "--grid", "controller.p1=" + ",".join(["1"] * 101)], ["10201 points", "10000"]),
    ("grid-no-equals", ["sweep", PAPER, "--grid", "controller.k"], ["--grid", "KEY=V1,V2"]),
    ("scheduler-without-dask", ["sweep", PAPER, "--grid", "controller.k=0", "--scheduler",
     "tcp://127.0.0.1:8786"], ["--scheduler", "--backend dask"]),
    ("scheduler-malformed", ["sweep", PAPER, "--grid", "controller.k=0", "--backend", "dask",
     "--scheduler", "not an address"], ["--scheduler", "tcp://HOST:PORT"]),
    ("scheduler-unreachable", ["sweep", PAPER, "--grid", "controller.k=0", "--backend",
     "dask", "--scheduler", "tcp://127.0.0.1:9"], ["--scheduler", "no Dask scheduler answers"]),
    ("R0-range-nan", ["workspace", PAPER, "--R0-range", "nan", "100"], ["--R0-range", "'nan'"]),
    ("phi-range-inf", ["workspace", PAPER, "--phi-range", "-inf", "10"], ["--phi-range"]),
    ("phi-range-reversed", ["workspace", PAPER, "--phi-range", "10", "-10"],
     ["--phi-range 10 -10", "MIN < MAX"]),
    ("n-a-too-small", ["workspace", PAPER, "--n-a", "2"], ["--n-a", "'2'"]),
    ("workspace-row-too-large", ["workspace", PAPER, "--n-phi", "10000", "--n-a", "100000"],
     ["--n-phi 10000 x --n-a 100000"]),
    ("render-fps-nan", ["render", "{header_only}", "--fps", "nan"], ["--fps", "'nan'"]),
    ("render-size", ["render", "{header_only}", "--size", "big"], ["--size 'big'"]),
    ("unknown-option", ["run", PAPER, "--bogus"], ["unrecognized arguments: --bogus"]),
    ("missing-scenario", ["run"], ["required: SCENARIO"]),
    ("unknown-command", ["frobnicate"], ["invalid choice: 'frobnicate'"]),
    ("set-no-equals", ["run", PAPER, "--set", "controller.k"], ["--set", "section.key=value"]),
    ("set-unknown-key", ["run", PAPER, "--set", "controller.kk=1"], ["controller.kk: unknown key"]),
    # --- outputs, checked before any simulation
    ("run-out-is-a-file", ["run", PAPER, "--out", "{afile}"], ["--out", "afile", "existing file"]),
    ("run-out-under-a-file", ["run", PAPER, "--out", "{under_file}"], ["--out", "cannot write"]),
    ("compare-out-is-a-file", ["compare", PAPER, "--out", "{afile}"], ["--out", "existing file"]),
    ("sweep-out-is-a-file", ["sweep", PAPER, "--grid", "controller.k=0", "--out", "{afile}"],
     ["--out", "existing file"]),
    ("workspace-out-is-a-file", ["workspace", PAPER, "--out", "{afile}"], ["existing file"]),
    ("model-out-is-a-file", ["model", "--out", "{afile}"], ["--out", "existing file"]),
    ("study-out-is-a-file", ["study", "--out", "{afile}"], ["--out", "existing file"]),
    ("render-out-is-a-folder", ["render", PAPER, "--out", "{mp4_folder}"],
     ["--out", "existing folder"]),
    ("render-out-under-a-file", ["render", PAPER, "--out", "{under_file}.mp4"],
     ["--out", "cannot write"]),
    ("render-out-suffix", ["render", PAPER, "--out", "video.avi"], [".mp4", ".gif"]),
]
# fmt: on


SLOW_CASES = {"min-pull-infeasible-loaded"}  # the loaded T_min check of a whole path: ~30 s


@pytest.mark.parametrize(
    ("argv", "words"),
    [pytest.param(*c[1:], id=c[0], marks=[pytest.mark.slow] if c[0] in SLOW_CASES else [])
     for c in CASES],
)  # fmt: skip
def test_bad_input_is_one_line_package_error_before_any_simulation(
    argv, words, files, no_simulation, capsys, tmp_path, monkeypatch
):
    """Exit 2 and one line on stderr naming what is wrong, with nothing simulated."""
    monkeypatch.chdir(tmp_path)  # default outputs (results/...) land in the test's folder
    for name, path in files.items():
        argv = [a.replace("{" + name + "}", path) for a in argv]
    code = cli.main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert err.startswith("error: ") and "\n" not in err and "Traceback" not in err
    for w in words:
        assert w in err, (w, err)


def test_an_internal_error_is_one_line_and_its_trace_is_written(monkeypatch, capsys, tmp_path):
    """A bug (any exception that is not the package error) prints one line naming the file
    that holds the full trace, and exits 70."""
    import tempfile

    def boom(args):
        raise RuntimeError("a bug\nover two lines")

    monkeypatch.setattr(validate_cli, "run", boom)
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.delenv("TENSEGRITY_SIM_TRACEBACK", raising=False)
    assert cli.main(["validate", "--samples", "1"]) == cli.EXIT_INTERNAL
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("internal error") and "a bug over two lines" in err
    trace = Path(err.rsplit("full trace in ", 1)[1])
    assert trace.parent == tmp_path
    text = trace.read_text()
    assert "command: " in text and "validate --samples 1" in text
    assert "Traceback" in text and "RuntimeError: a bug" in text


def test_sigterm_inside_a_command_is_an_interruption(monkeypatch, capsys):
    """SIGTERM while a command runs stops it as Ctrl-C does: exit 143, one line."""
    import signal

    def wait_for_term(args):
        os.kill(os.getpid(), signal.SIGTERM)
        raise AssertionError("the signal did not interrupt")

    before = signal.getsignal(signal.SIGTERM)
    monkeypatch.setattr(validate_cli, "run", wait_for_term)
    assert cli.main(["validate"]) == 128 + signal.SIGTERM
    assert capsys.readouterr().err.strip() == "interrupted (SIGTERM)"
    assert signal.getsignal(signal.SIGTERM) is before  # restored after the command


def test_sweep_over_text_valued_keys_plots_them_as_categories(tmp_path):
    """A swept law name and a swept gain vector: the sweep runs and plots (categorical axis)."""
    out = tmp_path / "sweep"
    argv = [
        "sweep",
        PAPER,
        "--grid",
        "controller.law=pinv,sns",
        "--grid",
        "controller.P=[2.0, 2.0, 0.1],[1.0, 1.0, 0.1]",
        "--jobs",
        "1",
        "--out",
        str(out),
        *TINY,
    ]
    assert cli.main(argv) == 0
    assert (out / "sweep_mean_radius_error_mm.png").stat().st_size > 1000
    rows = (out / "sweep.csv").read_text().splitlines()
    assert len(rows) == 5 and rows[1].startswith("p0000,pinv,")


def test_a_full_disk_is_one_line_naming_the_file(monkeypatch, capsys, tmp_path):
    """The system refusing a write (ENOSPC) is not a bug: one line with the file, exit 74."""
    import errno

    def full(src, dst):
        raise OSError(errno.ENOSPC, "No space left on device", str(dst))

    monkeypatch.setattr("tensegrity_sim.io.store.os.replace", full)
    assert cli.main(["model", "--out", str(tmp_path / "models")]) == cli.EXIT_OS
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "No space left on device" in err and "tensegrity.xml" in err
    assert not list((tmp_path / "models").iterdir())  # no half-written file left behind


@pytest.mark.parametrize("unbuffered", [False, True], ids=["plain-env", "PYTHONUNBUFFERED"])
def test_a_closed_stdout_ends_quietly(tmp_path, unbuffered):
    """`tensegrity-sim ... | head`: the reader leaves, the command ends with 141, no trace.

    The command runs in an explicit minimal environment (a newcomer's plain shell): with
    stdout buffered the write fails only at the final flush, which an inherited
    PYTHONUNBUFFERED=1 would hide."""
    env = {"HOME": os.environ.get("HOME", str(tmp_path)), "PATH": os.environ.get("PATH", "")}
    if unbuffered:
        env["PYTHONUNBUFFERED"] = "1"
    r, w = os.pipe()
    os.close(r)  # the reader is gone before the first line
    proc = subprocess.run([sys.executable, "-m", "tensegrity_sim", "model", "--out",
                           str(tmp_path / "m")], cwd=ROOT, env=env, stdout=w,
                          stderr=subprocess.PIPE, text=True, timeout=120)  # fmt: skip
    os.close(w)
    assert proc.returncode == 141 and proc.stderr == "", proc.stderr
    assert (tmp_path / "m" / "scene.xml").is_file()  # the command did its work first
