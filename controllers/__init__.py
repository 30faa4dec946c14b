"""The controllers' world: the analytic model, secondary costs and redundancy resolution.

Numpy only; this package never imports MuJoCo (a test proves it).
"""

from controllers import kinematics, statics
from controllers.kinematics import forward, jacobian

__all__ = ["forward", "jacobian", "kinematics", "statics"]
