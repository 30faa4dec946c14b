"""The repository stands alone: no tracked file points at documents or paths outside it."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# Paths up and out of the repository, machine-specific folders, and the working documents the
# project was started from (their content belongs in docs/ or in the text itself).
FORBIDDEN = re.compile(r"\.\./|/work/|/tmp/|shared/|NOTES\.md|DESIGN\.md|\bNOTES §|design card")
SKIP_DIRS = {".git", "results", "__pycache__", ".pytest_cache", ".ruff_cache", ".hypothesis",
             ".venv", "build", "dist"}  # fmt: skip


def _repository_files() -> list[Path]:
    """Tracked files (git ls-files), or every file but caches and results without git."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                             check=True, timeout=30).stdout  # fmt: skip
        return [ROOT / p for p in out.decode().split("\0") if p]
    except (OSError, subprocess.SubprocessError):
        return [p for p in ROOT.rglob("*") if p.is_file()
                and not SKIP_DIRS & set(p.relative_to(ROOT).parts)
                and not p.parent.name.endswith(".egg-info")]  # fmt: skip


def _text(path: Path) -> str | None:
    data = path.read_bytes()
    if b"\0" in data[:8192]:
        return None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None


def test_no_file_points_outside_the_repository():
    """Code, docstrings, scenario files, the generated MJCF and the docs name only files of
    this repository (or state the fact themselves)."""
    files = [p for p in _repository_files() if p.is_file() and p != Path(__file__).resolve()]
    texts = {p: t for p in files if (t := _text(p)) is not None}
    assert any(p.suffix == ".md" for p in texts) and any(p.suffix == ".xml" for p in texts)
    hits = [
        f"{p.relative_to(ROOT)}:{i}: {line.strip()[:120]}"
        for p, t in texts.items()
        for i, line in enumerate(t.splitlines(), 1)
        if FORBIDDEN.search(line)
    ]
    assert not hits, "references outside the repository:\n" + "\n".join(hits)


def test_the_scan_finds_what_it_forbids():
    """The pattern catches each kind of outside reference (and leaves in-repo ones alone)."""
    for bad in ("see ../shared/paper", "/work/main/x", "--out /tmp/x", "NOTES.md §2",
                "DESIGN.md", "NOTES §2", "the design card"):  # fmt: skip
        assert FORBIDDEN.search(bad), bad
    for ok in ("docs/paper-notes.md (h)", "scenarios/fig3_setup.toml", "Notes on the paper"):
        assert not FORBIDDEN.search(ok), ok
