"""The controllers' world: the analytic model, secondary costs and redundancy resolution.

Numpy only; this package never imports MuJoCo (a test proves it). Laws and costs are
plug-ins: each registers itself in ``controllers.registry`` when its module is imported; the
built-in ones are imported here (``costs``, ``redundancy``, ``limits``, ``planned``,
``shape_lag``).
"""

from controllers import (
    costs,
    ik,
    kinematics,
    limits,
    planned,
    redundancy,
    registry,
    shape_lag,
    statics,
    units,
)
from controllers.base import Controller
from controllers.costs import (
    DistanceToLimitsCost,
    JointLimitCost,
    SpringEnergyCost,
)
from controllers.ik import self_motion_optimum
from controllers.kinematics import forward, jacobian
from controllers.linalg import null_vector, pinv_3x4
from controllers.redundancy import GradientProjectionController, PseudoInverseController
from controllers.registry import (
    CONTROLLERS,
    COSTS,
    make_controller,
    make_cost,
    register_cost,
    register_law,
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
    "limits",
    "make_controller",
    "make_cost",
    "null_vector",
    "pinv_3x4",
    "planned",
    "redundancy",
    "register_cost",
    "register_law",
    "registry",
    "self_motion_optimum",
    "shape_lag",
    "statics",
    "units",
]
