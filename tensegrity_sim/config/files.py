"""Scenario files as data: ``extends`` chains merged, dotted-key overrides applied.

Plain dictionaries in and out (no Scenario): ``tensegrity_sim.config.scenario`` validates the
result. Tables merge key by key; every other value, arrays of tables included, replaces the base's.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from controllers.errors import ConfigError
from controllers.model import tomlio

__all__ = ["apply_overrides", "merge_tables", "parse_override", "resolve_extends"]


def parse_override(text: str) -> tuple[str, Any]:
    """``"section.key=value"`` -> (dotted key, TOML value; bare words are strings)."""
    if "=" not in text:
        raise ConfigError(f"--set {text!r}: expected section.key=value, e.g. controller.k=0")
    key, raw = (s.strip() for s in text.split("=", 1))
    try:
        value = tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        value = raw
    return key, value


def apply_overrides(data: Mapping[str, Any], overrides: Mapping[str, Any], where: str) -> dict:
    """Deep copy of data with dotted keys set (unknown sections/keys are caught by validation)."""
    out = copy.deepcopy(dict(data))
    for key, value in overrides.items():
        parts = key.split(".")
        node = out
        for p in parts[:-1]:
            nxt = node.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise ConfigError(f"{where}: override {key}: {p} is not a table")
            node = nxt
        node[parts[-1]] = value
    return out


def merge_tables(base: Mapping[str, Any], top: Mapping[str, Any]) -> dict[str, Any]:
    """``top`` merged into ``base``: tables merge key by key, anything else replaces."""
    out = copy.deepcopy(dict(base))
    for k, v in top.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = merge_tables(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def resolve_extends(
    path: Path, chain: tuple[Path, ...] = ()
) -> tuple[dict[str, Any], tuple[Path, ...]]:
    """The file's data with its ``extends`` chain resolved (no ``extends`` key left).

    Args:
        path: The scenario file.
        chain: The files that extend this one, outermost first (for cycles and messages).

    Returns:
        The merged data, and every file of the chain (this one first, the last base last).
    """
    chain = (*chain, path)
    data = tomlio.read_toml(path, "scenario")
    base = data.pop("extends", None)
    if base is None:
        return data, chain
    if not isinstance(base, str) or not base:
        raise ConfigError(f"{path}: extends = {base!r}: allowed the name of a scenario file "
                          "(a path relative to this file)")  # fmt: skip
    base_path = path.parent / base
    names = " -> ".join(str(p) for p in (*chain, base_path))
    if base_path.resolve() in [p.resolve() for p in chain]:
        raise ConfigError(f"{path}: extends = {base!r}: the files extend each other in a "
                          f"cycle: {names}")  # fmt: skip
    if not base_path.is_file():
        raise ConfigError(f"{path}: extends = {base!r}: no such scenario file {base_path} "
                          f"(chain: {names})")  # fmt: skip
    base_data, files = resolve_extends(base_path, chain)
    return merge_tables(base_data, data), files
