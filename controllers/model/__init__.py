"""The analytic model, numpy only: ``params`` (Table 1, ``Params``), ``tomlio`` and ``checks``
(reading and validating values), ``crosses`` (one cross: Eqs. 1-2, 6-10), ``kinematics``
(Eqs. 1-12), ``statics`` (Eq. 4, tensions), ``stack``, ``stack_checks``, ``robotfile`` and
``stack_names`` (any stack of crosses: its description, checks, robot files and names),
``stack_kinematics``, ``stack_statics``, ``stack_inertia`` and ``stack_coordinates`` (its model),
``robots`` (either robot's model by one name),
``coordinates`` (the mechanism's 12 generalised coordinates: points, frames, tendons),
``dynamics`` (small motions) and ``linear`` (its state-space model), ``inertia`` (the mass
distribution), ``loads`` (gravity and tool loads), ``potential`` (the loaded potential),
``equilibrium`` (the loaded equilibrium), ``quadrature`` (trapezoid weights) and ``linalg``
(closed-form J+, null vector)."""
