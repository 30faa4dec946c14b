"""The command-line layer (tensegrity_sim.cli) and the module boundaries it relies on."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

from tensegrity_sim import cli
from tensegrity_sim.cli import study as study_cli

PKG = Path(__file__).resolve().parents[3] / "tensegrity_sim"
COMMANDS = (
    "model",
    "validate",
    "run",
    "compare",
    "sweep",
    "bench",
    "render",
    "workspace",
    "study",
    "physics-study",
)


def _imports(path: Path) -> set[str]:
    """Every module a file imports (top level and inside functions)."""
    out: set[str] = set()
    for n in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(n, ast.Import):
            out |= {a.name for a in n.names}
        elif isinstance(n, ast.ImportFrom) and n.module:
            out |= {n.module} | {f"{n.module}.{a.name}" for a in n.names}
    return out


def test_help_lists_every_subcommand_in_order(capsys) -> None:
    """`--help` lists the sub-commands in their order and exits 0."""
    with pytest.raises(SystemExit) as e:
        cli.main(["--help"])
    assert e.value.code == 0
    text = capsys.readouterr().out
    where = [text.index(f"\n    {c}") for c in COMMANDS]
    assert where == sorted(where)


def test_study_subcommand_defaults() -> None:
    """`study` keeps the old driver's options: --out results/redundancy-study, --only names."""
    args = cli.build_parser().parse_args(["study", "--only", "paper/eq13", "normal/eq13"])
    assert args.func is study_cli.run
    assert args.out == "results/redundancy-study"
    assert args.only == ["paper/eq13", "normal/eq13"]


def test_no_command_line_code_outside_cli() -> None:
    """argparse is imported only under tensegrity_sim/cli/."""
    outside = [
        str(f.relative_to(PKG))
        for f in PKG.rglob("*.py")
        if "cli" not in f.relative_to(PKG).parts and "argparse" in _imports(f)
    ]
    assert outside == []


def test_reachability_and_workspace_stay_below_scenario_plan_and_matplotlib() -> None:
    """The pieces scenario.py and plan.py use import neither of them; the analysis is numpy."""
    reach = _imports(PKG / "config" / "reachability.py")
    assert not {"tensegrity_sim.config.scenario", "tensegrity_sim.preparation.global_plan"} & reach
    ws = _imports(PKG / "analyses" / "workspace.py")
    assert not {"tensegrity_sim.config.scenario", "tensegrity_sim.preparation.global_plan"} & ws
    assert not any(m.startswith("matplotlib") for m in reach | ws)
    assert "tensegrity_sim.analyses.workspace" not in _imports(
        PKG / "preparation" / "global_plan.py"
    )
    assert "tensegrity_sim.analyses.workspace" not in _imports(PKG / "config" / "scenario.py")
