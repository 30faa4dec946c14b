"""The architecture's rules, checked on the real import graph (grimp, import-linter's engine)."""

from __future__ import annotations

from pathlib import Path

import grimp
import pytest

from controllers.errors import ConfigError

PACKAGES = ("tensegrity_sim", "controllers")


@pytest.fixture(scope="module")
def graph() -> grimp.ImportGraph:
    return grimp.build_graph(*PACKAGES, include_external_packages=True, cache_dir=None)


def _cycles(graph: grimp.ImportGraph) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    mods = sorted(m for m in graph.modules if m.split(".")[0] in PACKAGES)
    succ = {
        m: sorted(n for n in graph.find_modules_directly_imported_by(m) if n in set(mods))
        for m in mods
    }
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = 0
    for root in mods:
        if root in index:
            continue
        work = [(root, iter(succ[root]))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(succ[w])))
                    break
                if w in on:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def test_no_import_cycles(graph):
    """No module of either package reaches itself through imports (lazy imports included)."""
    assert _cycles(graph) == []


def test_controllers_stand_alone(graph):
    """The analytic side imports nothing of the plant's side and nothing that imports MuJoCo."""
    for m in sorted(graph.modules):
        if m.split(".")[0] != "controllers":
            continue
        bad = {
            n
            for n in graph.find_modules_directly_imported_by(m)
            if n.split(".")[0] in ("tensegrity_sim", "mujoco", "dm_control", "dm_env")
        }
        assert not bad, f"{m} imports {sorted(bad)}"


# --- the extension points of docs/architecture.md, exercised as written there ------------


def test_a_scenario_extends_another_with_only_what_differs(tmp_path):
    """A scenario file that extends the paper's holds one key and resolves to it plus that key."""
    from tensegrity_sim.scenario import load_scenario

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

    from tensegrity_sim import plots
    from tensegrity_sim.loop import simulate
    from tensegrity_sim.results import write_run
    from tensegrity_sim.scenario import load_scenario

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
