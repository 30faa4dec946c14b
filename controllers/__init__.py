"""The controllers' world: the analytic model, secondary costs and redundancy resolution.

Numpy only; this package never imports MuJoCo (a test proves it). Laws and costs are
plug-ins: each registers itself in ``controllers.laws.registry`` when its module is imported; the
built-in ones are imported here (``costs``, ``redundancy``, ``limits``, ``planned``,
``shape_lag``, ``tension_qp`` and ``stack_tension_qp``, its variant for any stack).
"""

from controllers.laws import (
    costs,
    ik,
    limits,
    planned,
    pull_balance,
    redundancy,
    registry,
    shape_lag,
    stack_tension_qp,
    tension_qp,
    units,
)
from controllers.laws.base import Controller
from controllers.laws.costs import (
    DistanceToLimitsCost,
    JointLimitCost,
    SpringEnergyCost,
)
from controllers.laws.ik import self_motion_optimum
from controllers.laws.redundancy import GradientProjectionController, PseudoInverseController
from controllers.laws.registry import (
    CONTROLLERS,
    COSTS,
    make_controller,
    make_cost,
    register_cost,
    register_law,
)
from controllers.model import kinematics, statics
from controllers.model.kinematics import forward, jacobian
from controllers.model.linalg import null_vector, pinv_3x4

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
    "pull_balance",
    "redundancy",
    "register_cost",
    "register_law",
    "registry",
    "self_motion_optimum",
    "shape_lag",
    "stack_tension_qp",
    "statics",
    "tension_qp",
    "units",
]
