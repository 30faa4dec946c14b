"""The architecture's rules (import-linter's contracts) and its extension points, as documented."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from controllers.errors import ConfigError

ROOT = Path(__file__).resolve().parents[1]


def test_the_import_contracts_hold():
    """Every contract of .importlinter is kept: the layers of both packages, controllers standing
    alone, and no import cycle between the modules of any package (lazy imports included)."""
    lint = Path(sys.executable).with_name("lint-imports")
    done = subprocess.run([str(lint), "--no-cache", "--config", str(ROOT / ".importlinter")],
                          cwd=ROOT, capture_output=True, text=True)  # fmt: skip
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-2000:]
    assert "broken" in done.stdout and " 0 broken" in done.stdout


# --- the extension points of docs/architecture.md, exercised as written there ------------


def test_a_scenario_extends_another_with_only_what_differs(tmp_path):
    """A scenario file that extends the paper's holds one key and resolves to it plus that key."""
    from tensegrity_sim.config.scenario import load_scenario

    root = Path(__file__).resolve().parents[1] / "scenarios"
    f = tmp_path / "fast.toml"
    f.write_text(f'extends = "{root / "paper_fig3.toml"}"\nname = "fast"\n[path]\nspeed = 0.02\n')
    s, base = load_scenario(f), load_scenario(root / "paper_fig3.toml")
    assert s.path.speed == 0.02
    back = s.with_overrides({"name": base.name, "path.speed": base.path.speed})
    assert back.to_dict() == base.to_dict() and back.hash() == base.hash()


def test_a_figure_is_one_registered_function(tmp_path):
    """A function registered with register_figure is written by every comparison, from the
    run folders alone, beside the built-in figures."""
    import matplotlib.pyplot as plt

    from tensegrity_sim.config.scenario import load_scenario
    from tensegrity_sim.runs import plots
    from tensegrity_sim.runs.loop import simulate
    from tensegrity_sim.runs.results import write_run

    root = Path(__file__).resolve().parents[1] / "scenarios"
    for name, k in (("k0", 0.0), ("k1e6", 1e6)):
        s = load_scenario(root / "paper_fig3.toml", {"sim.duration": 0.1, "controller.k": k})
        write_run(tmp_path / name, s, simulate(s, progress=False))
    seen: list[list[str]] = []

    def h_against_time(runs):
        seen.append([r.name for r in runs])
        fig, ax = plt.subplots()
        for r in runs:
            ax.plot(r.ts["t"], r.ts["h"], label=r.name, **r.style)
        return fig

    plots.register_figure("h_against_time", h_against_time)
    try:
        files = plots.compare_figures(tmp_path, ["k0", "k1e6"])
    finally:
        plots._FIGURES.pop("h_against_time")
    assert seen == [["k0", "k1e6"]]
    assert {f.name for f in files} >= {"h_against_time.png", "h_against_time.svg",
                                       "fig3_paths.png", "fig3_errors.png"}  # fmt: skip
    assert (tmp_path / "h_against_time.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ConfigError, match="already registered"):
        plots.register_figure("fig3_paths", h_against_time)


def test_a_qp_law_is_limit_classes_and_a_lazily_imported_solver():
    """Only controllers/laws/qp.py names the QP solver, inside a function: importing the
    package imports no solver (docs/architecture.md, "a QP law")."""
    names = [p for p in (ROOT / "controllers").rglob("*.py") if "daqp" in p.read_text()]
    assert [p.relative_to(ROOT).as_posix() for p in names] == ["controllers/laws/qp.py"]
    src = (ROOT / "controllers" / "laws" / "qp.py").read_text()
    assert "\nimport daqp" not in src and "        import daqp" in src
    code = "import sys, controllers, tensegrity_sim.runs.loop; print('daqp' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert out.stdout.strip() == "False", out.stderr
