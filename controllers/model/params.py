"""Robot parameters (the paper's Table 1) as a frozen value, with TOML I/O and validation.

Import-light on purpose: the controllers' side uses it, and it must not pull in MuJoCo.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from controllers.errors import ConfigError
from controllers.model import checks
from controllers.model.tomlio import read_toml

__all__ = ["Params", "load_params", "params_from_mapping", "params_to_toml"]


@dataclass(frozen=True)
class Params:
    """Parameters of the manipulator, SI units; defaults are Table 1 of the paper.

    Attributes:
        L: Length of the cable-actuated cross's two fixed bars [m].
        K: Stiffness of each (equivalent) spring [N/m] (Table 1: 0.25 N/mm).
        l0b: Free length of the bar-actuated cross's springs [m].
        delta_eb: Maximal elongation of the bar-actuated cross's springs [m].
        l0c: Free length of the cable-actuated cross's springs [m].
        delta_ec: Maximal elongation of the cable-actuated cross's springs [m].
        lp: Half thickness of the intermediate component [m] (O_c = O_b + (0, 2 lp)).
        mb: Mass of each bar [kg].
        mp: Mass of the intermediate component and of the end-effector platform [kg].
        rho_b_min: Lower stroke limit of the actuated bars [m].
        rho_b_max: Upper stroke limit of the actuated bars [m].
        rho_c_min: Lower stroke limit of the actuated cables [m].
        rho_c_max: Upper stroke limit of the actuated cables [m].
        damping: Dampers parallel to the springs and in the prismatic joints [N·s/m].
    """

    L: float = 0.200
    K: float = 250.0
    l0b: float = 0.140
    delta_eb: float = 0.140
    l0c: float = 0.100
    delta_ec: float = 0.100
    lp: float = 0.020
    mb: float = 0.25
    mp: float = 0.25
    rho_b_min: float = 0.200
    rho_b_max: float = 0.500
    rho_c_min: float = 0.020
    rho_c_max: float = 0.170
    damping: float = 20.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v, unit = getattr(self, f.name), _UNITS[f.name]
            key = f"params.{f.name}"
            # dampers may be off; every length, stiffness and mass is > 0
            v = (
                checks.nonnegative(v, key, unit=unit)
                if f.name == "damping"
                else (checks.positive(v, key, unit=unit))
            )
            object.__setattr__(self, f.name, v)
        _validate(self)

    @property
    def q_min(self) -> tuple[float, float, float, float]:
        """Lower actuator limits [m], order [rho_b1, rho_b2, rho_c1, rho_c2]."""
        return (self.rho_b_min, self.rho_b_min, self.rho_c_min, self.rho_c_min)

    @property
    def q_max(self) -> tuple[float, float, float, float]:
        """Upper actuator limits [m], order [rho_b1, rho_b2, rho_c1, rho_c2]."""
        return (self.rho_b_max, self.rho_b_max, self.rho_c_max, self.rho_c_max)

    def replace(self, **changes: float) -> Params:
        """Return a copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, float]:
        """Fields as a plain dict, SI units."""
        return dataclasses.asdict(self)


_UNITS = {"L": "m", "K": "N/m", "l0b": "m", "delta_eb": "m", "l0c": "m", "delta_ec": "m",
          "lp": "m", "mb": "kg", "mp": "kg", "rho_b_min": "m", "rho_b_max": "m",
          "rho_c_min": "m", "rho_c_max": "m", "damping": "N s/m"}  # fmt: skip


def _fail(key: str, value: float, allowed: str) -> ConfigError:
    return checks.fail(f"params.{key}", value, allowed)


def _leg(h: float, a: float) -> float:
    """sqrt(max(h^2 - a^2, 0)) for h > 0, without overflow for huge values (h^2 would)."""
    r = a / h
    return h * math.sqrt(max((1.0 - r) * (1.0 + r), 0.0))


def _validate(p: Params) -> None:
    """Relations between the fields (each is a finite number of the right sign already):
    raise ConfigError naming key, value and the allowed range for a non-physical set.

    One policy for both crosses: over the whole stroke box the springs must never go below
    their free length (they would go slack), and some configuration of the box must have
    them within their range; the corner where they are longest may exceed l0 + delta, which is
    then a configuration-level limit (``kinematics.admissibility``, like the joint limits).
    """
    if p.rho_b_min >= p.rho_b_max:
        raise _fail("rho_b_min", p.rho_b_min, f"< rho_b_max = {p.rho_b_max} m")
    if p.rho_c_min >= p.rho_c_max:
        raise _fail("rho_c_min", p.rho_c_min, f"< rho_c_max = {p.rho_c_max} m")
    # Bar cross: side s = |q_b| / 2 (Eq. 1) is shortest at the box's lower corner and longest
    # at its upper corner (Table 1's upper corner exceeds l0b + delta_eb).
    rb_lo = 2.0 * p.l0b / math.sqrt(2.0)
    if p.rho_b_min < rb_lo - 1e-12:
        raise _fail(
            "rho_b_min",
            p.rho_b_min,
            f">= sqrt(2)*l0b = {rb_lo:.6g} m (bar-cross springs must not go below l0b)",
        )
    rb_hi = 2.0 * (p.l0b + p.delta_eb) / math.sqrt(2.0)
    if p.rho_b_min > rb_hi:
        raise _fail(
            "rho_b_min",
            p.rho_b_min,
            f"<= sqrt(2)*(l0b + delta_eb) = {rb_hi:.6g} m (no admissible bar configuration)",
        )
    # Cable cross: a = sqrt(L^2 - rho_c1 rho_c2) (Eq. 2) is shortest at the box's upper corner
    # (it must exist there and stay >= l0c; the cross closes: rho_c1 + rho_c2 < 2L) and longest
    # at its lower corner, which may exceed l0c + delta_ec.
    rc_hi = _leg(p.L, p.l0c)
    if p.rho_c_max > rc_hi + 1e-12:
        raise _fail(
            "rho_c_max",
            p.rho_c_max,
            f"<= sqrt(L^2 - l0c^2) = {rc_hi:.6g} m (cable-cross springs must not go below l0c)",
        )
    rc_lo = _leg(p.L, p.l0c + p.delta_ec)
    if p.rho_c_max < rc_lo - 1e-12:
        raise _fail(
            "rho_c_max",
            p.rho_c_max,
            f">= sqrt(L^2 - (l0c + delta_ec)^2) = {rc_lo:.6g} m (no admissible cable "
            "configuration: the springs would exceed l0c + delta_ec everywhere)",
        )


def params_from_mapping(data: Mapping[str, Any], where: str = "") -> Params:
    """Build Params from a mapping (e.g. a TOML table), rejecting unknown keys.

    Args:
        data: Keys are Params field names, values in SI units.
        where: Prefix for error messages, e.g. ``"robot.toml: "``.
    """
    names = [f.name for f in dataclasses.fields(Params)]
    for k in data:
        if k not in names:
            raise ConfigError(f"{where}{checks.unknown_key(f'params.{k}', names)}")
    try:
        return Params(**dict(data))
    except ConfigError as e:
        raise ConfigError(f"{where}{e}") from None


def load_params(path: str | Path) -> Params:
    """Read Params from a TOML file: a ``[params]`` table, or top-level keys.

    Raises:
        ConfigError: naming the file, key, value and allowed range.
    """
    path = Path(path)
    data = read_toml(path, "parameter")
    if "params" in data and not isinstance(data["params"], dict):
        raise checks.type_error("params", data["params"], "a [params] table of Params fields",
                                str(path))  # fmt: skip
    table = data.get("params", data)
    if "params" in data and len(data) > 1:
        extra = ", ".join(k for k in data if k != "params")
        raise ConfigError(f"{path}: unknown top-level key(s) {extra}; only [params] is allowed")
    return params_from_mapping(table, where=f"{path}: ")


def params_to_toml(p: Params) -> str:
    """Serialise Params as a ``[params]`` TOML table (exact float round trip)."""
    lines = ["[params]"]
    lines += [f"{k} = {v!r}" for k, v in p.to_dict().items()]
    return "\n".join(lines) + "\n"
