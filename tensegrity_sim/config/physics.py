"""The ``[physics]`` section: MuJoCo's integrator and constraint solver, and the named settings.

The physics step itself is ``sim.timestep``; this section says how MuJoCo integrates it
(``tensegrity_sim.plant.mjcf.ModelOptions`` writes it into the model). Its defaults are the
plant as it was before the section existed (``implicitfast``, Newton, MuJoCo's iterations and
tolerance, the loop closures' time constant 2 x the step), and a key is written to a resolved
scenario only when it differs from its default: a file that does not name the section, every
run folder written before, keeps its hash and its numbers.

``NAMED`` holds the settings chosen by the study of docs/integration.md (``tensegrity-sim
physics-study``) as dotted-key overrides, step included: ``--physics NAME`` on the commands
that run the plant, or the same keys in a scenario. ``STABLE_STEP`` is the largest step at
which each integrator keeps Table 1's robot stable over the paper path's configurations (the
study's stability table); a longer step is refused before anything runs.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

from controllers.laws.settings import Setting, setting
from controllers.model import checks
from tensegrity_sim.config.section import Section

__all__ = [
    "INTEGRATORS",
    "JACOBIANS",
    "NAMED",
    "SOLVERS",
    "STABLE_STEP",
    "PhysicsSettings",
    "named",
]

INTEGRATORS = ("euler", "implicitfast", "implicit", "rk4", "discrete")
"""MuJoCo's integrators (``mjtIntegrator``), as named in MJCF."""
SOLVERS = ("newton", "cg", "pgs")
"""MuJoCo's constraint solvers (``mjtSolver``)."""
JACOBIANS = ("auto", "dense", "sparse")
"""MuJoCo's constraint Jacobian layouts (``mjtJacobian``)."""

STABLE_STEP = {
    "euler": 0.5e-3,
    "implicitfast": 2e-3,
    "implicit": 2e-3,
    "rk4": 0.8e-3,
    "discrete": 4e-3,
}
"""Largest physics step [s] among 4 ms / n (n = 1, 2, ...) at which each integrator keeps
Table 1's robot stable at every configuration of the paper's path, the closures' time constant
2 x the step (docs/integration.md, "Stability"; ``physics_study --only stability``), and its
closed-loop runs on the path (RK4 at 1 ms is stable at rest, spectral radius 0.9974, but maps a
servo mode into the slow band and its Fig. 3 runs leave the path by 27 mm)."""


@dataclass(frozen=True)
class PhysicsSettings(Section):
    """How MuJoCo integrates a physics step (its length is ``sim.timestep``).

    Attributes:
        integrator: MuJoCo's integrator: ``euler`` (semi-implicit, implicit in joint damping
            only), ``implicitfast`` / ``implicit`` (implicit in velocity: damping), ``rk4``
            (explicit, fourth order), ``discrete`` (implicit in position too: joint, tendon
            and actuator stiffness and damping).
        solver: The constraint solver (the two loop closures): ``newton``, ``cg``, ``pgs``.
        iterations: The solver's largest number of iterations.
        tolerance: The solver's tolerance (relative improvement; 0 runs every iteration).
        jacobian: The constraint Jacobian's layout: ``auto``, ``dense``, ``sparse``.
        closure_timeconst: The loop closures' time constant (solref) [s]; 0: twice the step
            (MuJoCo's stiffest for implicitfast).
    """

    section: ClassVar[str] = "physics"
    omit_default: ClassVar[bool] = True

    integrator: str = setting(
        "implicitfast", Setting.choice(INTEGRATORS, doc="MuJoCo's integrator"), omit_default=True
    )
    solver: str = setting(
        "newton", Setting.choice(SOLVERS, doc="constraint solver"), omit_default=True
    )
    iterations: int = setting(
        100, Setting.integer(lo=1, hi=10_000, doc="solver iterations"), omit_default=True
    )
    tolerance: float = setting(
        1e-8,
        Setting.number(lo=0.0, hi=1e-2, doc="solver tolerance (0: every iteration)"),
        omit_default=True,
    )
    jacobian: str = setting(
        "auto", Setting.choice(JACOBIANS, doc="constraint Jacobian layout"), omit_default=True
    )
    closure_timeconst: float = setting(
        0.0,
        Setting.number(lo=0.0, hi=0.1, unit="s", doc="loop closures' solref (0: 2 steps)"),
        omit_default=True,
    )

    def check(self, sections: Mapping[str, Section], where: str) -> None:
        """The step is within the integrator's stable range (``STABLE_STEP``)."""
        dt = sections["sim"].timestep
        largest = STABLE_STEP[self.integrator]
        if dt > largest * (1 + 1e-9):
            allowed = (
                f"a step <= {largest:g} s, the largest at which integrator "
                f"{self.integrator!r} keeps the robot stable (docs/integration.md)"
            )
            raise checks.fail("sim.timestep", dt, allowed, where)


_CLOSURE = 5e-4  # [s]: statics 0.27 um, +7 % per step (docs/integration.md, "Statics")


def _setting(timestep: float, **keys: Any) -> dict[str, Any]:
    """A complete named setting: the step and every ``[physics]`` key (defaults unless given)."""
    full = {k: keys.get(k, v) for k, v in PhysicsSettings().values().items()}
    return {"sim.timestep": timestep, **{f"physics.{k}": v for k, v in full.items()}}


NAMED: dict[str, dict[str, Any]] = {
    "legacy": _setting(5e-4),
    "standard": _setting(1e-3, integrator="discrete", closure_timeconst=_CLOSURE),
    "precise": _setting(2.5e-4, integrator="discrete", closure_timeconst=_CLOSURE),
    "quasistatic": _setting(4e-3, integrator="discrete", closure_timeconst=_CLOSURE),
}
"""The named physics settings (docs/integration.md), each the step and every ``[physics]``
key: ``legacy`` the plant before the study (implicitfast at 0.5 ms: slow modes 2.0 % off the
continuous dynamics at q = (300, 260, 100, 70) mm, 3.9 % at worst; statics 2 um);
``standard`` the study's choice (discrete at 1 ms, stiff closures: modes 2.0 %, 2.1 % at
worst, statics 0.3 um, 0.69 x the CPU of legacy per simulated second); ``precise`` slow
modes within 1 % (0.5 %); ``quasistatic`` the cheapest stable setting, for runs as slow as
the paper's (modes 7.5 %: not for dynamics; control periods a multiple of 4 ms)."""


def named(name: str, where: str = "--physics") -> dict[str, Any]:
    """The dotted-key overrides of a named physics setting.

    Raises:
        ConfigError: for a name that is none of ``NAMED``, listing them.
    """
    if name not in NAMED:
        raise checks.fail(where, name, "one of " + ", ".join(repr(n) for n in NAMED), "")
    return dict(NAMED[name])
