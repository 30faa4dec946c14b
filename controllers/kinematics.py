"""The paper's kinematics under its public name: ``controllers.kinematics.forward`` and
``jacobian`` (the implementation is ``controllers.model.kinematics``)."""

from controllers.model.kinematics import *  # noqa: F403
from controllers.model.kinematics import __all__  # noqa: F401
