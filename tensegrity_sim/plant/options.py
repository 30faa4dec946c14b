"""The generated model's numerical settings: ``ModelOptions`` (the physics, not the robot).

Re-exported by ``tensegrity_sim.plant.mjcf``, whose generator reads them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from controllers.model.dynamics import ServoGains
from tensegrity_sim.config import physics
from tensegrity_sim.config.physics import PhysicsSettings
from tensegrity_sim.config.sections import SimSettings

__all__ = ["ModelOptions"]


@dataclass(frozen=True)
class ModelOptions:
    """Numerical settings of the generated model (the physics, not the robot).

    Attributes:
        timestep: Physics time step [s].
        gravity: Whether gravity (-9.81 m/s^2 along the paper's -y) acts; off in the paper.
        kp_bar: Stiffness of the bar position servos [N/m].
        kp_cable: Stiffness of the cable length servos [N/m].
        cable_force_max: Largest pulling force of a cable servo [N].
        bar_force_max: Largest force of a bar servo, either way [N].
        kv_bar: Velocity gain of the bar position servos [N s/m].
        kv_cable: Velocity gain of the cable length servos [N s/m].
        drive: ``"hold"``: position servos whose set-point (ctrl) is held between control
            ticks; ``"ramp"``: the same servos with the set-point in an integrator activation
            (act, ``dyntype="integrator"`` as MuJoCo's ``intvelocity``) that moves at the rate
            ctrl every physics step, clamped to the stroke (``actrange``).
        integrator: MuJoCo's integrator (``tensegrity_sim.config.physics.INTEGRATORS``).
        solver: The constraint solver (``physics.SOLVERS``).
        iterations: The solver's largest number of iterations.
        tolerance: The solver's tolerance.
        jacobian: The constraint Jacobian's layout (``physics.JACOBIANS``).
        closure_timeconst: The loop closures' solref time constant [s]; 0: 2 x timestep.

    The physics settings' defaults are ``PhysicsSettings()``'s (the plant before the
    integration study, docs/integration.md); the servo gains' defaults are
    ``controllers.model.dynamics.ServoGains()``, which the analytic dynamics model uses too;
    the bodies' masses are ``controllers.model.inertia``'s.
    """

    timestep: float = 5e-4
    gravity: bool = False
    kp_bar: float = ServoGains.kp_bar
    kp_cable: float = ServoGains.kp_cable
    cable_force_max: float = 200.0
    bar_force_max: float = 200.0
    kv_bar: float = ServoGains.kv_bar
    kv_cable: float = ServoGains.kv_cable
    drive: str = "hold"
    integrator: str = PhysicsSettings.default("integrator")
    solver: str = PhysicsSettings.default("solver")
    iterations: int = PhysicsSettings.default("iterations")
    tolerance: float = PhysicsSettings.default("tolerance")
    jacobian: str = PhysicsSettings.default("jacobian")
    closure_timeconst: float = PhysicsSettings.default("closure_timeconst")

    @classmethod
    def of(cls, sim: SimSettings, physics: PhysicsSettings, **kw: Any) -> ModelOptions:
        """The options of a scenario's ``[sim]`` (step, gravity) and ``[physics]`` sections."""
        return cls(timestep=sim.timestep, gravity=sim.gravity, **physics.values(), **kw)

    @classmethod
    def named(cls, name: str, **kw: Any) -> ModelOptions:
        """The options of a named physics setting (``tensegrity_sim.config.physics.NAMED``).

        Raises:
            ConfigError: for an unknown name, listing the names.
        """
        sets = physics.named(name)
        keys = {k.removeprefix("physics."): v for k, v in sets.items() if k != "sim.timestep"}
        return cls(timestep=sets["sim.timestep"], **keys, **kw)

    @property
    def closure_solref(self) -> float:
        """The loop closures' time constant [s]: ``closure_timeconst``, or 2 x timestep."""
        return self.closure_timeconst or 2 * self.timestep
