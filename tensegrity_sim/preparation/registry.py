"""Plant-side hooks of control laws: work a law needs done on the scenario before the run.

A law in ``controllers`` is numpy only and sees nothing of the scenario but its settings. When
it needs more (``global_plan``: a plan computed offline over the whole path by
``tensegrity_sim.preparation.global_plan``), the plant side registers a *preparation* for the law's
name::

    register_preparation("global_plan", plan_scenario)

``prepare(scenario)`` runs it (None for laws without one). Its result is handed to the loop:

* ``controller_settings()``: extra keyword arguments of the law's controller (the plan arrays);
* ``initial_q()``: the run's starting configuration [m], shape (4,), or None for the
  scenario's ``initial`` rule;
* ``summary()``: plain data for the run's ``summary.json`` (key ``plan``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from controllers.errors import ConfigError

if TYPE_CHECKING:
    from tensegrity_sim.config.scenario import Scenario

__all__ = ["Preparation", "prepare", "register_preparation"]


class Preparation(Protocol):
    """What a law's preparation gives the loop."""

    def controller_settings(self) -> dict[str, Any]:
        """Extra keyword arguments of the controller (SI)."""
        ...

    def initial_q(self) -> np.ndarray | None:
        """Starting configuration [m], shape (4,), or None for the scenario's rule."""
        ...

    def summary(self) -> dict[str, Any]:
        """Plain data for summary.json."""
        ...


_PREPARATIONS: dict[str, Callable[[Scenario], Preparation]] = {}


def register_preparation(law: str, fn: Callable[[Scenario], Preparation]) -> None:
    """Run ``fn(scenario)`` before every run of ``law`` (idempotent for the same function).

    Raises:
        ConfigError: another function is registered for the law.
    """
    if _PREPARATIONS.get(law, fn) is not fn:
        raise ConfigError(f"law {law!r} already has a preparation ({_PREPARATIONS[law]!r})")
    _PREPARATIONS[law] = fn


def prepare(scenario: Scenario) -> Preparation | None:
    """The preparation of the scenario's law (e.g. the plan of ``global_plan``), or None."""
    fn = _PREPARATIONS.get(scenario.controller.law)
    return None if fn is None else fn(scenario)
