"""The loaded equilibrium tracked tick by tick: what the loaded-model laws share.

``LoadedTracker.update(q)`` is the loaded equilibrium (``controllers.model.equilibrium``) at
the measured lengths, warm-started from the previous tick's passive coordinates, with chord
steps on a Hessian renewed every ``HESSIAN_EVERY`` ticks (or after a tick that needed more than
three Newton iterations). Where the loaded model has no equilibrium at the measured lengths
(a slack cable: outside the model) it returns None and counts a fallback. Laws
``gravity_aware`` (Eq. 14 on the loaded model) and ``tension_qp`` with ``model = "loaded"``
use it. Numpy only.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from controllers.errors import TensegrityError
from controllers.model.equilibrium import LoadedEquilibrium, equilibrium_loaded
from controllers.model.inertia import MassModel
from controllers.model.loads import Load
from controllers.model.params import Params

__all__ = ["HESSIAN_EVERY", "LoadedTracker"]

# Ticks between fresh Hessians: in between, chord steps with the last one (the pose is exact
# to the gradient tolerance either way; the Jacobian lags by at most this many ticks).
HESSIAN_EVERY = 25


class LoadedTracker:
    """The loaded equilibrium at each tick's measured lengths (module docstring).

    Args:
        params: Robot parameters.
        load: Gravity and tool loads (``Load()``: the free model up to round-off).
        mass: Mass table figures, the payload included.

    Attributes:
        ticks: Calls of ``update``.
        fallback: Calls that found no equilibrium.
    """

    __slots__ = ("_h", "_load", "_mass", "_params", "_z", "fallback", "ticks")

    def __init__(self, params: Params, load: Load | None = None,
                 mass: MassModel | None = None) -> None:  # fmt: skip
        self._params, self._load, self._mass = params, load or Load(), mass
        self._z = self._h = None
        self.ticks = self.fallback = 0

    def update(self, q: Sequence[float]) -> LoadedEquilibrium | None:
        """The loaded equilibrium at actuator lengths q [m] (4 floats), or None (counted)."""
        self.ticks += 1
        try:
            eq = equilibrium_loaded(np.asarray(q, dtype=float), self._params, self._load,
                                    self._mass, self._z, hessian=self._h)  # fmt: skip
        except TensegrityError:
            self.fallback += 1
            self._z = self._h = None
            return None
        if self.ticks % HESSIAN_EVERY == 0 or eq.iterations > 3:
            self._h = None  # the next tick computes a fresh one
        else:
            self._h = eq.hessian
        self._z = eq.z
        return eq
