"""A gravity-aware Eq. 14: the feedback pose and Jacobian from the loaded equilibrium.

A plug-in law (docs/plugins.md): ``plugins = ["controllers.laws.gravity_aware:register"]`` in a
scenario registers it (``scenarios/gravity_study.toml`` does). Law ``gravity_aware``: the
gradient projection law of ``controllers.laws.redundancy`` (same keys, same gains, same null-space
term) whose model is ``controllers.model.equilibrium`` instead of Eqs. 5-12: with joint feedback the
pose fed back is ``forward_loaded(measured q)`` and the Jacobian ``jacobian_loaded`` (implicit-
function theorem); with pose feedback the measured pose is kept and only the Jacobian changes.
The load and the masses are the scenario's: the plant side hands them over
(``tensegrity_sim.preparation.loaded``, a law preparation). The equilibrium is tracked tick by
tick by ``controllers.laws.loaded.LoadedTracker`` (warm starts, chord steps on a Hessian renewed
every ``HESSIAN_EVERY`` ticks). Where the loaded model has no equilibrium at the measured
lengths (a slack cable: outside the model) a tick falls back to Eqs. 5-12, counted in
``report()``.

For any stack of crosses the law is ``StackGravityAwareController`` (the ``stack_variant``):
Eq. 14 of ``redundancy.StackGradientProjectionController`` (any null-space dimension 2N - 3)
with the stack's loaded pose and 3 x 2N loaded Jacobian; a fallback tick uses the stack's
gravity-free model.
"""

from __future__ import annotations

from dataclasses import dataclass

from controllers.laws.base import Floats
from controllers.laws.loaded import HESSIAN_EVERY, LoadedTracker
from controllers.laws.redundancy import (
    GradientProjectionController,
    GradientProjectionSettings,
    _OnAStack,
)
from controllers.laws.registry import register_law
from controllers.model.equilibrium import jacobian_from
from controllers.model.inertia import MassModel
from controllers.model.loads import Load
from controllers.model.params import Params
from controllers.model.stack import Stack

__all__ = [
    "HESSIAN_EVERY",
    "GravityAwareController",
    "GravityAwareSettings",
    "StackGravityAwareController",
    "register",
]


class GravityAwareController(GradientProjectionController):
    """Eq. 14 on the loaded model (see the module docstring).

    Args:
        params: Robot parameters.
        settings: ``GravityAwareSettings``, the keys of ``gradient_projection`` (None: its
            defaults).
        load: Gravity and tool loads (``Load()``: the law is Eq. 14 up to round-off).
        mass: Mass table figures, the payload included.
        model_pose: Feed back ``forward_loaded(q)`` (joint feedback) instead of the given x.
    """

    __slots__ = ("_j", "_model_pose", "_tracker")

    def __init__(
        self,
        params: Params,
        settings: GravityAwareSettings | None = None,
        load: Load | None = None,
        mass: MassModel | None = None,
        model_pose: bool = True,
    ) -> None:
        super().__init__(params, settings)
        self._tracker = LoadedTracker(params, load, mass)
        self._model_pose = bool(model_pose)
        self._j: tuple[float, ...] = ()

    def velocity_list(
        self, q: Floats, x: Floats, x_ref: Floats, xdot_ref: Floats | None = None
    ) -> list[float]:
        """Eq. 14 with x = forward_loaded(q) (when model_pose) and J = jacobian_loaded(q), on
        Python floats (arguments and result in ``Controller.velocity_list``)."""
        eq = self._tracker.update(q)
        if eq is None:
            # no loaded equilibrium at the measured lengths (e.g. a cable went slack, which
            # the model's fixed lengths cannot describe): this tick uses Eqs. 5-12
            self._j = ()
            return super().velocity_list(q, x, x_ref, xdot_ref)
        self._j = tuple(jacobian_from(eq, self._params).ravel().tolist())
        fb = eq.pose.tolist() if self._model_pose else x
        return super().velocity_list(q, fb, x_ref, xdot_ref)

    def jacobian_flat(self, q: Floats) -> tuple[float, ...]:
        """The loaded Jacobian of this tick's q, row-major as 12 floats (Eqs. 8-12 on a
        fallback tick)."""
        return self._j or super().jacobian_flat(q)

    def report(self) -> dict[str, int]:
        """Ticks run, and ticks on which the loaded model had no equilibrium (Eqs. 5-12 used)."""
        return {"ticks": self._tracker.ticks, "model_fallback_ticks": self._tracker.fallback}


class StackGravityAwareController(_OnAStack, GravityAwareController):
    """Eq. 14 on a stack's loaded model (module docstring); arguments as
    ``GravityAwareController``'s, for a ``Stack``."""

    __slots__ = ("_rows",)

    def __init__(self, params: Stack, settings: GravityAwareSettings | None = None,
                 load: Load | None = None, mass: MassModel | None = None,
                 model_pose: bool = True) -> None:  # fmt: skip
        GravityAwareController.__init__(self, params, settings, load, mass, model_pose)
        self._stack_speed_limit()
        self._rows: list[list[float]] | None = None

    def velocity_list(
        self, q: Floats, x: Floats, x_ref: Floats, xdot_ref: Floats | None = None
    ) -> list[float]:
        """Eq. 14 on the stack's 2N actuators with x = forward_loaded(q) (when model_pose)
        and J = jacobian_loaded(q) (arguments in ``Controller.velocity_list``)."""
        eq = self._tracker.update(q)
        if eq is None:  # no loaded equilibrium at q: the gravity-free model this tick
            self._rows = None
            return _OnAStack.velocity_list(self, q, x, x_ref, xdot_ref)
        self._rows = jacobian_from(eq, self._params).tolist()
        fb = eq.pose.tolist() if self._model_pose else x
        return _OnAStack.velocity_list(self, q, fb, x_ref, xdot_ref)

    def _stack_rows(self, q: Floats) -> list[list[float]]:
        """This tick's loaded Jacobian rows (the free model's on a fallback tick)."""
        return self._rows if self._rows is not None else super()._stack_rows(q)


GravityAwareController.stack_variant = StackGravityAwareController


@dataclass(frozen=True)
class GravityAwareSettings(GradientProjectionSettings):
    """The keys of ``gradient_projection`` (a variant switches ``law`` alone)."""

    def label(self) -> str:
        """E.g. "Eq. 14 on the loaded model, h_a, k = 1e+06"."""
        return f"Eq. 14 on the loaded model, {self.cost_settings.label()}, k = {self.k:g}"

    def caption(self) -> str:
        """The law in words and k in the scenario's units."""
        return f"gradient projection (Eq. 14), gravity-aware model,  {self.k_text()}"

    def paper_curve(self) -> str | None:
        """Not one of the paper's curves."""
        return None


def register() -> None:
    """Register law ``gravity_aware`` (idempotent): a scenario's
    ``plugins = ["controllers.laws.gravity_aware:register"]`` calls it, in every worker too."""
    register_law("gravity_aware", GravityAwareController, GravityAwareSettings)
