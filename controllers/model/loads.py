"""External loads on the manipulator beyond the paper's kinematic model: gravity and the tool's.

One value type, ``Load``, read by both sides: the MJCF generator writes gravity, the tool load
and the tissue spring from it (``tensegrity_sim.plant.mjcf``), and the analytic equilibrium
(``controllers.model.equilibrium``) adds their potentials. The payload's mass is not here but in the
mass table (``controllers.model.inertia.MassModel.payload``), with every other mass.

* gravity: a uniform field in the plane of the mechanism, any direction (``gravity_vector``);
* a constant force and torque on the platform at O_m (world axes; the torque counter-clockwise);
* "tissue": the tool passes through an incision at the RCM point, and the tissue resists its
  sideways motion there. A linear spring-damper pulls the tool's axis (the platform normal
  through O_m, the MJCF's ``tool``) towards the anchor, perpendicular to the axis: potential
  k/2 d^2 with d the distance of the anchor from the axis. Along the axis the tool slides
  freely (no force), so the spring is slack whenever the tool's axis passes through the RCM.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from controllers.errors import ConfigError

__all__ = ["GRAVITY", "Load", "gravity_vector"]

GRAVITY = 9.81  # standard gravity [m/s^2], the plant's since the first version


def gravity_vector(direction: float = -math.pi / 2) -> tuple[float, float]:
    """Gravity [m/s^2] in the paper's plane, pointing at angle ``direction`` [rad] from +x.

    The default -pi/2 is the paper's -y (the robot stands upright); 0 lays it on its side.
    """
    g = (GRAVITY * math.cos(direction), GRAVITY * math.sin(direction))
    return tuple(0.0 if abs(c) < 1e-12 else c for c in g)  # exact zeros for axis directions


def _finite(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


@dataclass(frozen=True)
class Load:
    """Gravity and the loads at the tool (SI, paper's plane).

    Attributes:
        gravity: Acceleration of gravity [m/s^2], shape (2,); (0, 0) is the paper's plant.
        force: Constant force on the platform at O_m [N], world axes, shape (2,).
        torque: Constant torque on the platform [N m], counter-clockwise positive.
        tissue_stiffness: Stiffness of the tissue spring at the incision [N/m] (0: none).
        tissue_damping: Its damping [N s/m] (on the rate of the distance, plant only).
        anchor: The incision point the tissue holds [m], shape (2,) (the RCM point).
    """

    gravity: tuple[float, float] = (0.0, 0.0)
    force: tuple[float, float] = (0.0, 0.0)
    torque: float = 0.0
    tissue_stiffness: float = 0.0
    tissue_damping: float = 0.0
    anchor: tuple[float, float] = (0.0, 0.5)

    def __post_init__(self) -> None:
        for k in ("gravity", "force", "anchor"):
            v = getattr(self, k)
            if not (isinstance(v, tuple) and len(v) == 2 and all(map(_finite, v))):
                raise ConfigError(f"load {k} = {v!r}: allowed a pair of finite numbers")
        if not _finite(self.torque):
            raise ConfigError(f"load torque = {self.torque!r}: allowed a finite number [N m]")
        for k in ("tissue_stiffness", "tissue_damping"):
            v = getattr(self, k)
            if not (_finite(v) and v >= 0):
                raise ConfigError(f"load {k} = {v!r}: allowed a finite number >= 0")

    @property
    def has_gravity(self) -> bool:
        """Whether gravity acts."""
        return any(self.gravity)

    @property
    def has_tool_load(self) -> bool:
        """Whether a constant force or torque acts at O_m."""
        return any(self.force) or bool(self.torque)

    @property
    def has_tissue(self) -> bool:
        """Whether the tissue spring acts."""
        return self.tissue_stiffness > 0 or self.tissue_damping > 0

    def is_none(self) -> bool:
        """No gravity, no tool load, no tissue: the paper's plant."""
        return not (self.has_gravity or self.has_tool_load or self.has_tissue)
