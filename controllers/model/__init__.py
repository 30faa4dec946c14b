"""The analytic model, numpy only: ``params`` (Table 1, ``Params``), ``tomlio`` and ``checks``
(reading and validating values), ``kinematics`` (Eqs. 1-12), ``statics`` (Eq. 4, tensions),
``coordinates`` (the mechanism's 12 generalised coordinates: points, frames, tendons),
``dynamics`` (small motions) and ``linear`` (its state-space model), ``inertia`` (the mass
distribution), ``loads`` (gravity and tool loads), ``potential`` (the loaded potential),
``equilibrium`` (the loaded equilibrium), ``quadrature`` (trapezoid weights) and ``linalg``
(closed-form J+, null vector)."""
