"""The settings the integration study compares (docs/integration.md): integrator x step, and
the solver settings at two steps.

A ``PhysicsPoint`` is one physics setting: an integrator, a step and any other ``[physics]``
keys; it gives the plant's ``ModelOptions`` and the scenario overrides that run it. The steps
are the control period of the paper's scenarios (4 ms, 250 Hz) divided by a whole number.
"""

from __future__ import annotations

import dataclasses
from typing import Any, NamedTuple

from tensegrity_sim.config.physics import INTEGRATORS, NAMED, PhysicsSettings
from tensegrity_sim.plant.mjcf import ModelOptions

__all__ = [
    "CHECK",
    "FINALISTS",
    "GRID",
    "REFERENCE",
    "SOLVER_GRID",
    "STEPS",
    "PhysicsPoint",
    "grid",
]

PERIOD = 4e-3  # [s]: the paper scenario's control period (250 Hz)
STEPS = tuple(PERIOD / n for n in (1, 2, 3, 4, 5, 8, 10, 16, 32))
"""The steps compared [s]: 4 ms / n, 4 ms down to 0.125 ms."""


class PhysicsPoint(NamedTuple):
    """One physics setting.

    Attributes:
        integrator: MuJoCo's integrator (``physics.INTEGRATORS``).
        timestep: The physics step [s].
        extra: Other ``[physics]`` keys and values, e.g. (("solver", "pgs"),).
        name: A name for tables (a named setting's), or "".
    """

    integrator: str
    timestep: float
    extra: tuple[tuple[str, Any], ...] = ()
    name: str = ""

    @property
    def label(self) -> str:
        """E.g. ``discrete 1 ms`` or ``discrete 1 ms, solver = pgs``."""
        head = f"{self.integrator} {self.timestep * 1e3:.4g} ms"
        return ", ".join([head, *(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                                  for k, v in self.extra)])  # fmt: skip

    def options(self, **kw: Any) -> ModelOptions:
        """The plant's options (gravity, servo gains... from ``kw``)."""
        return ModelOptions(timestep=self.timestep, integrator=self.integrator,
                            **dict(self.extra), **kw)  # fmt: skip

    def overrides(self) -> dict[str, Any]:
        """The scenario overrides (dotted keys) that run this setting: the step and every
        ``[physics]`` key (its default unless the setting says otherwise)."""
        keys = PhysicsSettings().values() | {"integrator": self.integrator, **dict(self.extra)}
        return {"sim.timestep": self.timestep, **{f"physics.{k}": v for k, v in keys.items()}}

    def as_dict(self) -> dict[str, Any]:
        """Plain data for the study's JSON."""
        return {"integrator": self.integrator, "timestep": self.timestep,
                "extra": dict(self.extra), "name": self.name, "label": self.label}  # fmt: skip


def named_point(name: str) -> PhysicsPoint:
    """A named setting of ``physics.NAMED`` as a point."""
    sets = NAMED[name]
    keys = {k.removeprefix("physics."): v for k, v in sets.items() if k.startswith("physics.")}
    extra = tuple((k, v) for k, v in keys.items()
                  if k != "integrator" and v != PhysicsSettings.default(k))  # fmt: skip
    return PhysicsPoint(sets["physics.integrator"], sets["sim.timestep"], extra, name)


def grid(integrators: tuple[str, ...] = INTEGRATORS,
         steps: tuple[float, ...] = STEPS) -> list[PhysicsPoint]:  # fmt: skip
    """Every integrator at every step (the closures' time constant 2 x the step)."""
    return [PhysicsPoint(i, dt) for i in integrators for dt in steps]


GRID = grid()
"""The integrator x step grid."""
REFERENCE = PhysicsPoint("rk4", PERIOD / 64, name="reference")
"""The converged reference: RK4 at 0.0625 ms (fourth order; checked against ``CHECK``)."""
CHECK = PhysicsPoint("discrete", PERIOD / 64, name="check")
"""A second, first-order method at the reference's step: the reference is converged where the
two agree."""
FINALISTS = tuple(named_point(n) for n in NAMED)
"""The named settings (``physics.NAMED``), for the full runs."""


def _solver_variants(base: PhysicsPoint) -> list[PhysicsPoint]:
    """The solver settings one at a time beside their defaults, at one integrator and step."""
    d = PhysicsSettings()
    variants: list[tuple[str, Any]] = [
        ("solver", "cg"), ("solver", "pgs"),
        ("iterations", 1), ("iterations", 3),
        ("tolerance", 0.0), ("tolerance", 1e-6), ("tolerance", 1e-10),
        ("jacobian", "dense"), ("jacobian", "sparse"),
        ("closure_timeconst", 4e-3), ("closure_timeconst", 1e-3), ("closure_timeconst", 2e-4),
        ("closure_timeconst", 5e-5),
    ]  # fmt: skip
    assert all(dataclasses.replace(d, **{k: v}) != d for k, v in variants)
    return [base, *(base._replace(extra=((k, v),)) for k, v in variants)]


SOLVER_GRID = _solver_variants(PhysicsPoint("implicitfast", 5e-4)) + _solver_variants(
    PhysicsPoint("discrete", 1e-3)
)
"""The solver table's settings: implicitfast at 0.5 ms (the plant before the study) and
discrete at 1 ms, each with one solver key changed at a time."""
