"""Property-based robustness: whatever the scenario file, parameter file, override or command
line, the outcome is success or the package error (``TensegrityError``; exit 2), never another
exception, never an internal error.

Profiles (tests/conftest.py): 200 examples per property in CI, 10 000 with ``--slow``. The
command-line property stops each command where it would start working (simulating, mapping,
rendering): reaching that point is the success; validation must have caught everything else.
"""

from __future__ import annotations

import contextlib
import copy
import math
from pathlib import Path
from typing import Any

import pytest
import tomli_w
from hypothesis import event, example, given
from hypothesis import strategies as st

from controllers.errors import TensegrityError
from controllers.model import tomlio
from controllers.model.params import Params, load_params, params_to_toml
from tensegrity_sim import cli
from tensegrity_sim.config.scenario import Scenario, load_scenario, parse_override

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "scenarios" / "paper_fig3.toml"
# The paper's set-up on a 20 mm arc (a short path keeps the reachability check cheap).
SHORT_PATH = [{"name": "A", "R0": 0.235, "phi": 0.0}, {"name": "B", "R0": 0.235, "phi": -0.08}]


def _base() -> dict[str, Any]:
    s = load_scenario(PAPER, {"path.waypoint": SHORT_PATH, "sim.duration": 0.01})
    return s.to_dict()


BASE = _base()


def _leaf_keys(d: dict, prefix: str = "") -> list[str]:
    out = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        out += _leaf_keys(v, key + ".") if isinstance(v, dict) and v else [key]
    return out


KEYS = [*_leaf_keys(BASE), "robot.bogus", "sim.extra", "bogus", "controller.k.x", "path",
        "path.waypoint", "compare.variant", "published.k0.x", "rcm"]  # fmt: skip

# --- values: TOML's types, with the edge cases a user (or a typo) produces --------------
EDGE_NUMBERS = [0, -1, 1, 2, 3, 0.0, -0.0, 1e-300, 1e-9, 1e9, 1e308, -1e308, 2**63 - 1,
                -(2**63), math.inf, -math.inf, math.nan, 0.1, 0.235, 0.5, 250.0, 5e-4]  # fmt: skip
# fmt: off
scalars = st.one_of(
    st.sampled_from(EDGE_NUMBERS),
    st.integers(-(2**63), 2**63 - 1),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.text(max_size=12),
    st.sampled_from(["path", "paper", "normal", "si", "pinv", "sns", "pose", "joint", "given",
                     "optimal", "spring_energy", "..", "a/b", ""]),
)
# fmt: on
toml_values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5),
        st.dictionaries(st.text(min_size=1, max_size=8), inner, max_size=4),
    ),
    max_leaves=10,
)


def _set(d: dict, key: str, value: Any) -> None:
    """Set a dotted key, replacing whatever non-table stands on the way."""
    parts = key.split(".")
    for p in parts[:-1]:
        if not isinstance(d.get(p), dict):
            d[p] = {}
        d = d[p]
    d[parts[-1]] = value


def _load_or_package_error(path: Path, overrides: dict | None = None) -> Scenario | None:
    try:
        s = load_scenario(path, overrides)
    except TensegrityError as e:
        event(f"package error: {type(e).__name__}")
        return None
    event("loaded")
    return s


def _get(d: dict, key: str) -> Any:
    for p in key.split("."):
        d = d.get(p) if isinstance(d, dict) else None
    return d


def _near(v: Any) -> st.SearchStrategy:
    """Values near a valid one: itself, scaled, negated, as a string, in a list."""
    if isinstance(v, bool) or not isinstance(v, int | float):
        return st.sampled_from([v, str(v), [v]])
    return st.sampled_from([v, v * 0.5, v * 2, v * 10, v * 1e6, -v, v + 1e-3, str(v), [v]])


@st.composite
def edit(draw) -> tuple[str, Any]:
    """A key and a value: near its valid value half the time, anything otherwise."""
    key = draw(st.sampled_from(KEYS))
    if _get(BASE, key) is not None and draw(st.booleans()):
        return key, draw(_near(copy.deepcopy(_get(BASE, key))))  # (a copy: BASE stays as is)
    return key, draw(toml_values)


@given(edits=st.lists(edit(), min_size=1, max_size=4))
@example(edits=[("rcm.point", [[], 0])])  # found by the --slow run: a ragged array
@example(edits=[("sim.duration", math.inf)])
@example(edits=[("description", "tab\t, NUL \x00 and bell \x07")])  # written to scenario.toml
def test_scenario_files_load_or_fail_with_the_package_error(tmp_path, edits):
    """A scenario file with 1 to 4 keys set to anything: a Scenario or a ConfigError. A loaded
    scenario writes a scenario.toml that loads back to the same scenario (same hash)."""
    d = copy.deepcopy(BASE)
    for key, value in edits:
        _set(d, key, value)
    path = tmp_path / "scenario.toml"
    path.write_text(tomlio.dumps(d), encoding="utf-8")
    s = _load_or_package_error(path)
    if s is None:
        return
    assert math.isfinite(s.duration) and s.duration > 0
    again = tmp_path / "again.toml"
    again.write_text(s.to_toml(), encoding="utf-8")
    assert load_scenario(again).hash() == s.hash()


@given(data=st.binary(max_size=200))
def test_any_bytes_as_a_scenario_or_parameter_file_is_the_package_error_or_valid(tmp_path, data):
    """Arbitrary bytes (binary, truncated UTF-8, NUL bytes) never raise another exception."""
    path = tmp_path / "junk.toml"
    path.write_bytes(data)
    _load_or_package_error(path)
    with contextlib.suppress(TensegrityError):
        load_params(path)


PARAM_KEYS = [*Params().to_dict(), "bogus"]


@given(
    table=st.dictionaries(st.sampled_from(PARAM_KEYS), toml_values, max_size=5),
    wrap=st.sampled_from(["params", "top", "params-scalar", "extra"]),
)
@example(table={"L": 1e308}, wrap="params")  # found by the --slow run: L**2 overflowed
def test_parameter_files_load_or_fail_with_the_package_error(tmp_path, table, wrap):
    """A parameter file ([params] table, top-level keys, `params = <scalar>`, extra tables):
    Params or a ConfigError; loaded Params write a file that loads back equal."""
    d = {"params": table} if wrap == "params" else dict(table)
    if wrap == "params-scalar":
        d = {"params": table.get("L", 5)}
    elif wrap == "extra":
        d = {"params": table, "other": {"x": 1}}
    path = tmp_path / "params.toml"
    path.write_text(tomlio.dumps(d), encoding="utf-8")
    try:
        p = load_params(path)
    except TensegrityError:
        return
    path.write_text(params_to_toml(p), encoding="utf-8")
    assert load_params(path) == p


def _literal(v: Any) -> str:
    """A scalar as a TOML literal, as a user types it after ``--set key=``."""
    return tomli_w.dumps({"v": v}).removeprefix("v = ").rstrip("\n")


override_text = st.one_of(
    st.builds(lambda k, v: f"{k}={_literal(v)}", st.sampled_from(KEYS), scalars),
    st.builds(lambda k, v: f"{k}={v}", st.sampled_from(KEYS), st.text(max_size=15)),
    st.text(max_size=25),
)


@given(sets=st.lists(override_text, min_size=1, max_size=3))
def test_overrides_apply_or_fail_with_the_package_error(short_scenario, sets):
    """`--set` items of any text: the scenario with them, or a ConfigError."""
    try:
        over = dict(parse_override(s) for s in sets)
    except TensegrityError:
        return
    s = _load_or_package_error(short_scenario, over)
    if s is not None:
        assert math.isfinite(s.duration) and s.duration > 0


# --- the command line ----------------------------------------------------------------------
WORK = (
    "tensegrity_sim.runs.loop.simulate",
    "tensegrity_sim.runs.batch.run_points",
    "tensegrity_sim.analyses.validate.validate",
    "tensegrity_sim.analyses.validate_dynamics.validate_dynamics",
    "tensegrity_sim.analyses.validate_gravity.validate_gravity",
    "tensegrity_sim.analyses.compliance.compliance_map",
    "tensegrity_sim.bench.loop.bench_closed_loop",
    "tensegrity_sim.bench.sweep.bench_throughput",
    "tensegrity_sim.analyses.workspace.workspace_map",
    "tensegrity_sim.plant.mjcf.write_models",
    "tensegrity_sim.analyses.study.study",
    "tensegrity_sim.analyses.physics_study.run_cases",
    "tensegrity_sim.analyses.physics_report.write_report",
)
"""Where each command starts working (simulating, mapping, writing models)."""


class _Reached(BaseException):
    """The command got past its checks to where it starts working (not caught by main)."""


@pytest.fixture
def short_scenario(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("scenario") / "short.toml"
    path.write_text(tomlio.dumps(BASE), encoding="utf-8")
    return path


@pytest.fixture
def stopped_at_work(monkeypatch, tmp_path_factory):
    """Each command raises _Reached where it would start working; the cwd is a scratch folder
    (default outputs go there). Yields that folder."""

    def reached(*_a, **_k):
        raise _Reached

    def dispatch(job):  # the render job's own checks (no GL) run, then stop
        from tensegrity_sim.render.job import check_job

        check_job(job)
        raise _Reached

    for target in WORK:
        monkeypatch.setattr(target, reached)
    monkeypatch.setattr("tensegrity_sim.render.api.dispatch", dispatch)
    scratch = tmp_path_factory.mktemp("cwd")
    monkeypatch.chdir(scratch)
    (scratch / "afile").write_text("x")
    (scratch / "binary.toml").write_bytes(b"\xff\x00garbage")
    (scratch / "folder").mkdir()
    return scratch


# fmt: off
NUMBERS = ["0", "1", "2", "-3", "3", "100", "1e3", "nan", "inf", "-inf", "0.5", "-0.5", "abc",
           "", "99999999999999999999", "1.5", "1920x1080", "16x16", "7x7"]  # fmt: skip
PATHS = ["{short}", "afile", "folder", "nope.toml", "binary.toml", "afile/sub", "out", "v.mp4",
         "v.gif", "folder/v.mp4", "v.avi"]  # fmt: skip
PHYSICS = ["legacy", "standard", "precise", "quasistatic", "nope", ""]
OPTIONS = {
    "model": {"--params": PATHS, "--out": PATHS},
    "validate": {
        "--samples": NUMBERS,
        "--seed": NUMBERS,
        "--params": PATHS,
        "--quiet": None,
        "--dynamics": None,
        "--out": PATHS,
        "--gravity": None,
        "--payload": NUMBERS,
        "--gravity-direction": NUMBERS,
        "--force": "pair",
        "--torque": NUMBERS,
        "--tissue": "pair",
        "--physics": PHYSICS,
    },
    "compliance": {
        "--set": None,
        "--out": PATHS,
        "--n-R0": NUMBERS,
        "--n-phi": NUMBERS,
        "--R0-range": "pair",
        "--phi-range": "pair",
        "--quiet": None,
    },
    "run": {"--set": None, "--out": PATHS, "--quiet": None, "--physics": PHYSICS},
    "compare": {
        "--set": None,
        "--out": PATHS,
        "--jobs": NUMBERS,
        "--quiet": None,
        "--physics": PHYSICS,
    },
    "sweep": {
        "--set": None,
        "--out": PATHS,
        "--jobs": NUMBERS,
        "--grid": None,
        "--backend": ["local", "dask", "spark"],
        "--metric": ["mean_radius_error_mm", "min_cable_tension_N", "status", "nope"],
        "--x": ["controller.k", "path.speed", "nope"],
        "--scheduler": ["tcp://127.0.0.1:9", "nope", "127.0.0.1:9"],
    },
    "bench": {
        "--set": None,
        "--repeat": NUMBERS,
        "--points": NUMBERS,
        "--jobs": NUMBERS,
        "--throughput": None,
        "--physics": PHYSICS,
    },
    "render": {
        "--set": None,
        "--out": PATHS,
        "--fps": NUMBERS,
        "--size": NUMBERS,
        "--speed": NUMBERS,
        "--camera": ["front", "close", "fit", "nope"],
        "--gif": None,
        "--compare": PATHS,
        "--quiet": None,
    },
    "workspace": {
        "--set": None,
        "--out": PATHS,
        "--n-R0": NUMBERS,
        "--n-phi": NUMBERS,
        "--n-a": NUMBERS,
        "--R0-range": "pair",
        "--phi-range": "pair",
        "--no-compare": None,
    },
    "study": {"--out": PATHS, "--only": ["paper/eq13", "nope"], "--jobs": NUMBERS},
    "physics-study": {"--out": PATHS, "--only": ["modes", "fig3", "nope"], "--report": None},
}
# fmt: on
POSITIONAL = {"run", "compare", "sweep", "bench", "workspace", "render", "compliance"}


@st.composite
def argument_lists(draw, short: str) -> list[str]:
    """A command and 0 to 4 of its options (or a stray one) with values from edge-case pools."""
    command = draw(st.sampled_from(sorted(OPTIONS)))
    argv = [command]
    if command in POSITIONAL and draw(st.integers(0, 5)):  # mostly the scenario, sometimes not
        argv.append(short if draw(st.integers(0, 3)) else draw(st.sampled_from(PATHS)))
    opts = OPTIONS[command]
    for _ in range(draw(st.integers(0, 4))):
        name = draw(st.sampled_from([*opts, "--bogus"]))
        pool = opts.get(name, NUMBERS)
        if pool is None and name in ("--set", "--grid"):
            value = draw(override_text)
            argv += [name, value if name == "--set" else value.replace("=", "=1,", 1)]
        elif pool is None:
            argv.append(name)
        elif pool == "pair":
            argv += [name, draw(st.sampled_from(NUMBERS)), draw(st.sampled_from(NUMBERS))]
        else:
            argv += [name, draw(st.sampled_from(pool)).replace("{short}", short)]
    if command == "sweep" and "--grid" not in argv and draw(st.booleans()):
        argv += ["--grid", "controller.k=0,1"]
    return argv


@given(data=st.data())
def test_command_lines_succeed_or_fail_with_the_package_error(
    data, short_scenario, stopped_at_work, capsys
):
    """Any argument list: the command reaches its work, or exits 2 with one line on stderr."""
    argv = data.draw(argument_lists(str(short_scenario)))
    try:
        code = cli.main(argv)
    except _Reached:
        event(f"{argv[0]}: reached its work")
        return
    except SystemExit as e:  # only --help may exit through argparse
        raise AssertionError(f"SystemExit({e.code}) for {argv}") from None
    err = capsys.readouterr().err.strip()
    event(f"{argv[0]}: exit {code}")
    assert code == 2, (argv, code, err)
    assert err.startswith("error: ") and "\n" not in err, (argv, err)
