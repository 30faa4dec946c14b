"""The architecture's rules, checked on the real import graph (grimp, import-linter's engine)."""

from __future__ import annotations

import grimp
import pytest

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
