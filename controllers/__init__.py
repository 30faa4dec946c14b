"""The controllers' world: the analytic model, secondary costs and redundancy resolution.

Numpy only; this package never imports MuJoCo (a test proves it).
"""

from controllers import costs, ik, kinematics, redundancy, statics, units
from controllers.costs import (
    COSTS,
    DistanceToLimitsCost,
    JointLimitCost,
    SpringEnergyCost,
    make_cost,
)
from controllers.ik import self_motion_optimum
from controllers.kinematics import forward, jacobian
from controllers.redundancy import (
    CONTROLLERS,
    Controller,
    GradientProjectionController,
    PseudoInverseController,
    make_controller,
    null_vector,
    pinv_3x4,
)

__all__ = [
    "CONTROLLERS",
    "COSTS",
    "Controller",
    "DistanceToLimitsCost",
    "GradientProjectionController",
    "JointLimitCost",
    "PseudoInverseController",
    "SpringEnergyCost",
    "costs",
    "forward",
    "ik",
    "jacobian",
    "kinematics",
    "make_controller",
    "make_cost",
    "null_vector",
    "pinv_3x4",
    "redundancy",
    "self_motion_optimum",
    "statics",
    "units",
]
