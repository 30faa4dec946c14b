"""The checks of a stack's description: per stage, per component, and for the whole stack.

Each error is one ``ConfigError`` naming the stage (1-based, bottom-up) and the key, e.g.
``stage.2.rho_max = 0.19 is out of range: allowed <= sqrt(L^2 - l0^2) = 0.173205 m (...)``;
a robot file's reader prefixes its path, a scenario ``robot.``. The relations between a
stage's values are the paper's (``controllers.model.params``), stage by stage: over the whole
stroke box the springs never go below their free length (they would go slack), and some
configuration of the box has them within their range. Whether the stack can span the
three-coordinate task is not a check of the description (such a stack can still be validated
and viewed): ``controllers.model.stack_kinematics.task_rank`` tells. Numpy only; operates on
``controllers.model.stack``'s values without importing it (no import cycle).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from controllers.errors import ConfigError
from controllers.model import checks

__all__ = ["ACTUATIONS", "MAX_STAGES", "validated"]

ACTUATIONS = ("bars", "cables")
MAX_STAGES = 6
_UNITS = {"K": "N/m", "l0": "m", "delta": "m", "damping": "N s/m", "rho_min": "m",
          "rho_max": "m", "bar_mass": "kg", "rail_half_width": "m", "L": "m"}  # fmt: skip


def _leg(h: float, a: float) -> float:
    """sqrt(max(h^2 - a^2, 0)) for h > 0, without overflow for huge values."""
    r = a / h
    return h * math.sqrt(max((1.0 - r) * (1.0 + r), 0.0))


def _numbers(stage: Any, key: str) -> dict[str, float]:
    """The stage's numbers, each finite and of the right sign (damping may be 0)."""
    out = {}
    for name, unit in _UNITS.items():
        v = getattr(stage, name)
        if name == "L" and stage.actuation == "bars":
            if v is not None:
                raise ConfigError(f"{key}.L = {v!r}: a bar stage has no fixed bars (its bars "
                                  "are the actuators); L belongs to cable stages")  # fmt: skip
            continue
        if name == "L" and v is None:
            raise checks.missing(f"{key}.L", "the fixed bars' length > 0 m (cable stages)")
        check = checks.nonnegative if name == "damping" else checks.positive
        out[name] = check(v, f"{key}.{name}", unit=unit)
    return out


def _bar_stage(v: dict[str, float], key: str) -> None:
    """Bars: the rhombus side s = |rho| / 2 (Eq. 1) is shortest at the box's lower corner."""
    lo = math.sqrt(2.0) * v["l0"]
    if v["rho_min"] < lo - 1e-12:
        raise checks.fail(f"{key}.rho_min", v["rho_min"], f">= sqrt(2)*l0 = {lo:.6g} m (the "
                          "springs must not go below l0 over the stroke)")  # fmt: skip
    hi = math.sqrt(2.0) * (v["l0"] + v["delta"])
    if v["rho_min"] > hi:
        raise checks.fail(f"{key}.rho_min", v["rho_min"], f"<= sqrt(2)*(l0 + delta) = {hi:.6g} m "
                          "(no admissible configuration: the springs would exceed l0 + delta "
                          "everywhere)")  # fmt: skip


def _cable_stage(v: dict[str, float], key: str) -> None:
    """Cables: a = sqrt(L^2 - rho_1 rho_2) (Eq. 2) is shortest at the box's upper corner."""
    L, l0 = v["L"], v["l0"]
    if l0 >= L:
        allowed = (f"> l0 = {l0:g} m (bars of this length cannot cross: the springs between "
                   "their ends would stay below their free length)")  # fmt: skip
        raise checks.fail(f"{key}.L", L, allowed)
    hi = _leg(L, l0)
    if v["rho_max"] > hi + 1e-12:
        raise checks.fail(f"{key}.rho_max", v["rho_max"], f"<= sqrt(L^2 - l0^2) = {hi:.6g} m "
                          "(the springs must not go below l0)")  # fmt: skip
    lo = _leg(L, l0 + v["delta"])
    if v["rho_max"] < lo - 1e-12:
        raise checks.fail(f"{key}.rho_max", v["rho_max"], f">= sqrt(L^2 - (l0 + delta)^2) = "
                          f"{lo:.6g} m (no admissible configuration: the springs would exceed "
                          "l0 + delta everywhere)")  # fmt: skip


def _stage(stage: Any, k: int) -> Any:
    key = f"stage.{k}"
    checks.choice(stage.actuation, f"{key}.actuation", ACTUATIONS)
    v = _numbers(stage, key)
    if v["rho_min"] >= v["rho_max"]:
        raise checks.fail(f"{key}.rho_min", v["rho_min"], f"< rho_max = {v['rho_max']:g} m")
    (_cable_stage if stage.actuation == "cables" else _bar_stage)(v, key)
    # the nodes slide up to half the longest admissible spring from the rail centre
    side = v["l0"] + v["delta"]
    need = 0.5 * (min(side, v["L"]) if "L" in v else min(side, v["rho_max"] / math.sqrt(2.0)))
    if v["rail_half_width"] < need:
        raise checks.fail(f"{key}.rail_half_width", v["rail_half_width"], f">= {need:.6g} m "
                          "(half the stage's longest admissible spring: its nodes slide that "
                          "far from the rail centre)")  # fmt: skip
    return dataclasses.replace(stage, **v)


def validated(stages: Any, intermediates: Any, platform: Any) -> tuple[tuple, tuple, Any]:
    """The stack's stages, components and platform, checked and normalised (floats).

    Raises:
        ConfigError: naming the stage or component (1-based, bottom-up), the key, the value
            and the allowed range.
    """
    stages, intermediates = tuple(stages), tuple(intermediates)
    n = len(stages)
    if not 1 <= n <= MAX_STAGES:
        raise ConfigError(f"stage: {n} [[stage]] tables; allowed 1 to {MAX_STAGES} stages")
    if len(intermediates) != n - 1:
        raise ConfigError(f"intermediate: {len(intermediates)} components for {n} stages; "
                          f"allowed {n - 1} (one between two stages)")  # fmt: skip
    out_stages = tuple(_stage(s, k) for k, s in enumerate(stages, start=1))
    out_mids = tuple(
        dataclasses.replace(c, mass=checks.positive(c.mass, f"intermediate.{k}.mass", unit="kg"),
                            lp=checks.positive(c.lp, f"intermediate.{k}.lp", unit="m"))
        for k, c in enumerate(intermediates, start=1)
    )  # fmt: skip
    plat = dataclasses.replace(
        platform,
        mass=checks.positive(platform.mass, "platform.mass", unit="kg"),
        half_thickness=checks.positive(platform.half_thickness, "platform.half_thickness",
                                       unit="m"),
    )  # fmt: skip
    return out_stages, out_mids, plat
